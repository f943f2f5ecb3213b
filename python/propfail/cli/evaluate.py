"""Baseline vs learned: the LQR controller and each shipped policy on the same fixed, seeded,
randomised scenarios per task. The project's main job (`make evaluate`).

    propfail evaluate [--episodes 100] [--seed 2026] [--out results/evaluation]
                      [--tasks LoseOne-v0 LoseTwo-v0 LoseThree-v0 ...] [--policy ID=PATH]
                      [--env-kwargs '{"physics_dt": 0.0005}'] [--no-learned] [--quiet]
    (the same: python -m propfail evaluate ..., python training/evaluate.py ...)

Per scenario: success (`propfail.envs.success`: holding within 0.5 m over the last 2 s, or with
three lost the descent arrested with at most 100 m lost), altitude loss, time to recover,
position RMS after recovery and mean thrust; the in-flight scenarios (failure at an unknown
moment, or healthy hovers) also the detection delay, missed detections, identification errors
and false alarms, judged on the true state with the `RecoveryController` as the baseline.

Writes into --out: `metrics.json` (the same seed gives the same file), `episodes.csv`,
`timings.json` (wall-clock, git-ignored) and the plots; prints the tables and, last, the folder.
The learned policies are the shipped ones (PROPFAIL_POLICIES names another folder of
`<EnvName>/` folders); one that cannot be loaded is an error (exit status 1) unless
--no-learned asks for the baseline alone. The figures and their meaning: RESULTS.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys

from ..training.evaluation import SCENARIOS, MissingPolicyError, evaluate, in_flight_table, markdown_table, write_results

__all__ = ["DEFAULT_OUT", "build_parser", "main"]

#: Where the evaluation writes by default (relative to the current folder; `results/evaluation/`
#: of the repository when run from its root, as `make evaluate` does).
DEFAULT_OUT = os.path.join("results", "evaluation")


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=prog, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=100, help="episodes per scenario (default: %(default)s)")
    ap.add_argument("--seed", type=int, default=2026, help="env i of a scenario is seeded seed + i (default: %(default)s)")
    ap.add_argument("--out", default=DEFAULT_OUT,
                    help="output folder, created if missing (default: %(default)s, relative to the current folder)")
    ap.add_argument("--tasks", nargs="*", default=None, help="scenario names (default: all)")
    ap.add_argument("--policy", action="append", default=[], help="ENV_ID=PATH to evaluate a run folder instead of the shipped policy")
    ap.add_argument("--no-learned", action="store_true", help="baseline only")
    ap.add_argument("--no-plots", action="store_true", help="no figures (no matplotlib needed)")
    ap.add_argument("--env-kwargs", default="{}", help='JSON env kwargs on top of every scenario\'s (e.g. \'{"physics_dt": 0.0005}\')')
    ap.add_argument("--quiet", "-q", action="store_true", help="no progress bars and no per-scenario lines (the table still prints)")
    return ap


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Parses `argv` (default the command line), evaluates, writes into `--out`; returns the exit
    status (1 when a learned policy that was asked for cannot be loaded)."""
    ap = build_parser(prog)
    args = ap.parse_args(argv)
    if args.episodes < 1:
        ap.error("--episodes: must be >= 1")
    if any("=" not in p for p in args.policy):
        ap.error("--policy: expected ENV_ID=PATH")
    overrides = dict(p.split("=", 1) for p in args.policy)
    try:
        extra = json.loads(args.env_kwargs)
    except json.JSONDecodeError as e:
        ap.error(f"--env-kwargs: not JSON ({e})")
    if not isinstance(extra, dict):
        ap.error("--env-kwargs: expected a JSON object")
    unknown = sorted(set(args.tasks or ()) - {s.name for s in SCENARIOS})
    if unknown:
        ap.error(f"--tasks: unknown {unknown}; known: {[s.name for s in SCENARIOS]}")
    scenarios = [dataclasses.replace(s, env_kwargs={**s.env_kwargs, **extra})
                 for s in SCENARIOS if args.tasks is None or s.name in args.tasks]
    say = (lambda _msg: None) if args.quiet else (lambda msg: print(msg, flush=True))
    os.makedirs(args.out, exist_ok=True)
    try:
        results, rows = evaluate(scenarios, args.episodes, args.seed, learned=None if args.no_learned else overrides,
                                 plot_dir=None if args.no_plots else args.out, say=say,
                                 progress=False if args.quiet else None)
    except MissingPolicyError as e:
        print(f"{ap.prog}: error: {e}", file=sys.stderr)
        return 1
    paths = write_results(args.out, args.seed, args.episodes, results, rows)
    first = any(not s.in_flight for s in scenarios)
    later = any(s.in_flight for s in scenarios)
    if first:
        print()
        print(markdown_table(results))
    if later:
        print()
        print(in_flight_table(results))
    plots = 0 if args.no_plots else len(scenarios) + int(first) + int(later)
    names = ", ".join(os.path.basename(p) for p in paths) + (f" and {plots} plots" if plots else "")
    print(f"\nwrote {names} to {os.path.abspath(args.out)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
