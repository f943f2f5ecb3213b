"""The in-flight tasks one and two lost flown in field conditions, one condition at a time and all
at once (RESULTS.md, "Field conditions"): success by the evaluation's 0.5 m rule over the last
2 s, judged on the true state, 100 seeded episodes per row.

Rows (each over the task's own keywords):

- `nominal`: the task as registered;
- `wind`: 2 m/s mean wind with 1.5 m/s gusts of 1 s correlation time, `linear_drag` 0.1;
- `thrust loss`: `thrust_loss="paper"`;
- `action delay 20 ms` / `obs delay 20 ms`: the controller built for the env (told);
- `action delay 10 ms untold`: the controller built for the task without the delay;
- `partial 0.7`: each failing propeller keeps 70 % of its thrust;
- `onboard`: `sensors="onboard"`;
- `field`: the `-Field-v0` id (every field condition at once; docs/realism.md).

Controllers: `network` (the shipped policy of the task), `network (OneOrTwo)` (the shipped one
network for both), `field network` (the shipped policy of the task's `-Field-v0` id),
`robust network` (the task's `kind="robust"` policy, trained across the single conditions),
`RecoveryController`, `INDI`, and any policy folder given with `--policy NAME=PATH`.

    python training/experiments/field_conditions.py [--episodes 100] [--seed 4100] [--cases one,two]
        [--rows nominal,wind,...] [--controllers network,RecoveryController,INDI] [--json OUT]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from typing import Any, Callable

import gymnasium as gym

import propfail
from propfail import baselines
from propfail.envs.scenario import Scenario
from propfail.training.evaluation import evaluate_policy

TASK = {"one": "propfail/MidFlightOne-v0", "two": "propfail/MidFlightTwo-v0"}
FIELD_TASK = {"one": "propfail/MidFlightOne-Field-v0", "two": "propfail/MidFlightTwo-Field-v0"}
CASE = {"one": "any-one", "two": "any-opposing-pair"}


def rows(case: str) -> dict[str, tuple[str, dict[str, Any], dict[str, Any] | None]]:
    """name -> (env id, keyword overrides, the keywords the controller is built for (None: the
    env's own, i.e. told))."""
    task = TASK[case]
    partial = {"case": CASE[case], "time": (1.0, 4.0), "effectiveness": (0.7, 0.7)}
    return {
        "nominal": (task, {}, None),
        "wind": (task, {"wind": {"mean": (2.0, 0.0, 0.0), "gust_std": 1.5, "gust_time": 1.0}, "linear_drag": 0.1}, None),
        "thrust loss": (task, {"thrust_loss": "paper"}, None),
        "action delay 20 ms": (task, {"action_delay": 0.02}, None),
        "obs delay 20 ms": (task, {"obs_delay": 0.02}, None),
        "action delay 10 ms untold": (task, {"action_delay": 0.01}, {}),
        "partial 0.7": (task, {"failures": partial}, None),
        "onboard": (task, {"sensors": "onboard"}, None),
        "field": (FIELD_TASK[case], {}, None),
    }


def controllers(case: str, extra: dict[str, str]) -> dict[str, Callable[[Any], Any]]:
    """name -> a function of the env the controller is built for."""
    task = TASK[case]
    out: dict[str, Callable[[Any], Any]] = {
        # A network reads its settings from its folder: nothing to tell it.
        "network": lambda env: propfail.load_policy(task),
        "network (OneOrTwo)": lambda env: propfail.load_policy("propfail/MidFlightOneOrTwo-v0"),
        "field network": lambda env: propfail.load_policy(FIELD_TASK[case]),
        "robust network": lambda env: propfail.load_policy(task, kind="robust"),
        "RecoveryController": baselines.RecoveryController.for_env,
        "INDI": lambda env: baselines.IndiController.for_env(env),
    }
    for name, path in extra.items():
        out[name] = lambda env, path=path: propfail.load_policy(task, path=path)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=4100)
    ap.add_argument("--cases", default="one,two")
    ap.add_argument("--rows", default=None, help="comma-separated row names (default: all)")
    ap.add_argument("--controllers", default="network,RecoveryController,INDI")
    ap.add_argument("--policy", action="append", default=[], help="NAME=PATH of a policy folder, flown as NAME")
    ap.add_argument("--json", default=None, help="write the table as JSON here")
    args = ap.parse_args()
    extra = dict(p.split("=", 1) for p in args.policy)
    names = [c for c in args.controllers.split(",") if c] + list(extra)
    table: dict[str, dict[str, dict[str, float]]] = {}
    for case in args.cases.split(","):
        make = controllers(case, extra)
        for row, (env_id, kwargs, built_for) in rows(case).items():
            if args.rows and row not in args.rows.split(","):
                continue
            sc = Scenario(f"{case}: {row}", env_id, kwargs, in_flight=True)
            env = gym.make(env_id, **kwargs)
            target = env if built_for is None else gym.make(env_id, **{**kwargs, **built_for, "action_delay": 0.0})
            cells: dict[str, dict[str, float]] = {}
            for name in names:
                t0 = time.process_time()
                policy = make[name](target)
                s = evaluate_policy(dataclasses.replace(sc), policy, args.episodes, args.seed)
                cells[name] = {"success": s["success_rate"], "rms_m": s["rms_after_recovery_median_m"],
                               "cpu_s": time.process_time() - t0}
            table[sc.name] = cells
            line = "  ".join(f"{n} {c['success'] * 100:5.1f} %" for n, c in cells.items())
            print(f"{sc.name:34s} {line}", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"episodes": args.episodes, "seed": args.seed, "table": table}, f, indent=1)


if __name__ == "__main__":
    main()
