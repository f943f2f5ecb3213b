"""Baseline vs learned: the LQR controller and each shipped policy on the same fixed, seeded,
randomised scenarios per task. The project's main job (`make evaluate`).

    python training/evaluate.py [--episodes 100] [--seed 2026] [--out results/evaluation]
                                [--tasks LoseOne-v0 LoseTwo-v0 LoseThree-v0 ...] [--policy ID=PATH]
                                [--env-kwargs '{"physics_dt": 0.0005}']

For every scenario, all episodes run in one native vector env (env i seeded with seed + i), so
both controllers see identical start states and vehicles. Metrics per episode
(`propfail.training.metrics`):
- success: not terminated, and holding at the end: within 0.5 m of the setpoint over the last
  2 s, or with three lost the descent arrested (|v_z| < 0.5 m/s and |v_xy| < 1 m/s over the
  last 2 s, at most 100 m lost);
- max altitude loss (m): start height minus lowest height;
- time to recover (s): from when on the episode stays "holding" (position error below the
  radius, or for three lost |v_z| < 0.5 m/s);
- position RMS after recovery (m); mean total thrust (N).
Writes `<out>/metrics.json`, `<out>/episodes.csv`, a table on stdout, trajectory plots and a bar
chart.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os

from propfail.training.evaluation import SCENARIOS, evaluate, markdown_table, write_results


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--out", default="results/evaluation")
    ap.add_argument("--tasks", nargs="*", default=None, help="scenario names (default: all)")
    ap.add_argument("--policy", action="append", default=[], help="ENV_ID=PATH to evaluate a run folder instead of the shipped policy")
    ap.add_argument("--no-learned", action="store_true", help="baseline only")
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--env-kwargs", default="{}", help='JSON env kwargs on top of every scenario\'s (e.g. \'{"physics_dt": 0.0005}\')')
    args = ap.parse_args(argv)
    if any("=" not in p for p in args.policy):
        ap.error("--policy: expected ENV_ID=PATH")
    overrides = dict(p.split("=", 1) for p in args.policy)
    extra = json.loads(args.env_kwargs)
    if not isinstance(extra, dict):
        ap.error("--env-kwargs: expected a JSON object")
    unknown = sorted(set(args.tasks or ()) - {s.name for s in SCENARIOS})
    if unknown:
        ap.error(f"--tasks: unknown {unknown}; known: {[s.name for s in SCENARIOS]}")
    os.makedirs(args.out, exist_ok=True)
    scenarios = [dataclasses.replace(s, env_kwargs={**s.env_kwargs, **extra})
                 for s in SCENARIOS if args.tasks is None or s.name in args.tasks]
    results, rows = evaluate(scenarios, args.episodes, args.seed, learned=None if args.no_learned else overrides,
                             plot_dir=None if args.no_plots else args.out)
    write_results(args.out, args.seed, args.episodes, results, rows)
    print()
    print(markdown_table(results))


if __name__ == "__main__":
    main()
