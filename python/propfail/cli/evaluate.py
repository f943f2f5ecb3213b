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
`timings.json` (wall-clock, git-ignored) and the plots; prints a line per scenario as it ends
(episodes done of all, elapsed, an estimate of the time left: a log file reads it too; on a
terminal also a bar per policy), then the tables and, last, the folder.
The learned policies are the shipped ones (PROPFAIL_POLICIES names another folder of
`<EnvName>/` folders); one that cannot be loaded is an error (exit status 1) unless
--no-learned asks for the baseline alone. The figures and their meaning: RESULTS.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import gymnasium as gym

from .. import _arguments as arguments
from ..envs.scenario import Scenario
from ..training.evaluation import SCENARIOS, MissingPolicyError, evaluate, in_flight_table, markdown_table, write_results

__all__ = ["DEFAULT_OUT", "build_parser", "check_args", "main"]

#: Where the evaluation writes by default (relative to the current folder; `results/evaluation/`
#: of the repository when run from its root, as `make evaluate` does).
DEFAULT_OUT = os.path.join("results", "evaluation")


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    names = ", ".join(s.name for s in SCENARIOS)
    ap = arguments.OneLineParser(prog=prog, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=100,
                    help=f"episodes per scenario, flown in one batch: 1 to {arguments.MAX_NUM_ENVS:,} (default: %(default)s)")
    ap.add_argument("--seed", type=int, default=2026,
                    help="env i of a scenario is seeded seed + i; seed + episodes - 1 must stay below 2**63 (default: %(default)s)")
    ap.add_argument("--out", default=DEFAULT_OUT,
                    help="output folder, created if missing; the files move there once all is done (default: %(default)s, "
                         "relative to the current folder)")
    ap.add_argument("--tasks", nargs="+", default=None, metavar="NAME", help=f"scenario names (default: all): {names}")
    ap.add_argument("--policy", action="append", default=[], metavar="ENV_ID=PATH",
                    help="evaluate the policy or run folder PATH for ENV_ID (e.g. propfail/LoseOne-v0=runs/x) instead of the "
                         "shipped one; ENV_ID one whose learned policy the chosen scenarios fly; repeatable")
    ap.add_argument("--no-learned", action="store_true", help="baseline only")
    ap.add_argument("--no-plots", action="store_true", help="no figures (no matplotlib needed)")
    ap.add_argument("--env-kwargs", default="{}",
                    help='JSON object of env kwargs on top of every scenario\'s (e.g. \'{"physics_dt": 0.0005}\')')
    ap.add_argument("--quiet", "-q", action="store_true", help="no progress bars and no per-scenario lines (the table still prints)")
    return ap


def learned_ids(scenarios: list[Scenario]) -> list[str]:
    """The env ids whose learned policy the scenarios fly (what `--policy` may name)."""
    ids: dict[str, None] = {}
    for sc in scenarios:
        for env_id in (sc.learned_id, *sc.also_learned) if sc.in_flight else (sc.env_id,):
            ids[env_id] = None
    return list(ids)


def check_args(args: argparse.Namespace) -> tuple[list[Scenario], dict[str, str]]:
    """The scenarios and `--policy` overrides the arguments ask for; a ValueError naming the
    flag where one is wrong. Builds each scenario's env config once; writes nothing."""
    arguments.integer("--episodes", args.episodes, 1, arguments.MAX_NUM_ENVS)
    arguments.seed("--seed", args.seed, count=args.episodes)
    known = [s.name for s in SCENARIOS]
    for name in args.tasks or ():
        arguments.choice("--tasks", name, known, "scenario")
    extra = arguments.json_object("--env-kwargs", args.env_kwargs)
    scenarios = [dataclasses.replace(s, env_kwargs={**s.env_kwargs, **extra})
                 for s in SCENARIOS if args.tasks is None or s.name in args.tasks]
    if extra:
        for sc in scenarios:
            arguments.env_kwargs("--env-kwargs", gym.spec(sc.env_id).kwargs, sc.env_kwargs, where=sc.name)
    overrides: dict[str, str] = {}
    if args.policy and args.no_learned:
        raise ValueError("--policy: --no-learned evaluates the baseline alone; give one or the other")
    allowed = learned_ids(scenarios)
    for item in args.policy:
        env_id, sep, path = item.partition("=")
        if not sep or not env_id or not path:
            raise ValueError(f"--policy: expected ENV_ID=PATH, got {item!r}")
        if "/" not in env_id:
            env_id = f"propfail/{env_id}"
        if env_id not in allowed:
            raise ValueError(f"--policy: {env_id} flies none of the chosen scenarios; ENV_ID is one of: {', '.join(allowed)}")
        if env_id in overrides:
            raise ValueError(f"--policy: {env_id} is given twice")
        arguments.existing_folder("--policy", path)
        overrides[env_id] = path
    arguments.output_path("--out", args.out, folder=True)
    return scenarios, overrides


def _needs_matplotlib() -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise ImportError(f"the plots need matplotlib, which is not installed: pip install \"propfail[evaluate]\" "
                          f"(or pip install matplotlib), or pass --no-plots") from None


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Parses `argv` (default the command line), evaluates, writes into `--out`; returns the exit
    status (1 when a learned policy that was asked for cannot be loaded). Bad arguments exit 2
    (one line, argparse) before anything runs; the files are written into a temporary folder
    beside `--out` and moved there at the end, so a failed evaluation leaves nothing."""
    ap = build_parser(prog)
    args = ap.parse_args(argv)
    try:
        scenarios, overrides = check_args(args)
    except ValueError as e:
        ap.error(str(e))
    if not args.no_plots:
        _needs_matplotlib()
    say = (lambda _msg: None) if args.quiet else (lambda msg: print(msg, flush=True))
    try:
        with arguments.staged_folder(args.out) as stage:
            results, rows = evaluate(scenarios, args.episodes, args.seed, learned=None if args.no_learned else overrides,
                                     plot_dir=None if args.no_plots else str(stage), say=say,
                                     progress=False if args.quiet else None)
            paths = [os.path.join(args.out, os.path.basename(p))
                     for p in write_results(str(stage), args.seed, args.episodes, results, rows)]
    except MissingPolicyError as e:  # (raised before anything is flown)
        print(f"{ap.prog}: error: {arguments.one_line(e)}", file=sys.stderr)
        return 1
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
    sys.exit(arguments.guarded(main, "python -m propfail.cli.evaluate"))
