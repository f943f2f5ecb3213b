"""Success and position RMS against a steady mean wind of 0-8 m/s (RESULTS.md, "Wind sweep"), one
and two opposing lost, 100 seeded episodes per cell (seed 4200).

The in-flight tasks (`MidFlightOne-v0`, `MidFlightTwo-v0`: the failure at 1-4 s, hidden, mocap
sensors, the vehicle spread) with a steady wind along x (the heading is random, so the wind's
direction in the body frame is too) acting through the rotor drag of the field preset
(`linear_drag` 0.2 N s/m); flown by the `RecoveryController`, the `IndiController`, the shipped
network, the shipped field network (the task's `-Field-v0` policy), the robust network (the
task's `kind="robust"` policy) and any `--policy NAME=PATH`. The paper's LQR, which must be told the lost set before the
flight, flies `LoseOne-v0` / `LoseTwo-v0` (lost from the start, from a hover) in the same wind.
Success: within `--radius` m (default 0.5; 1.0 for the hold the issue asks of INDI) of the setpoint
over the last 2 s, judged on the true state. The highest wind each holds: the largest speed up to
which every cell is at least 95 %.

    python training/experiments/wind_sweep.py [--speeds 0,1,2,3,4,5,6,7,8] [--cases one,two]
        [--episodes 100] [--radius 0.5] [--policy NAME=PATH] [--json OUT]
"""

from __future__ import annotations

import argparse
import json

import gymnasium as gym

import propfail
from propfail import baselines
from propfail.envs.scenario import Scenario
from propfail.envs.success import SuccessRule
from propfail.training.evaluation import evaluate_policy

TASK = {"one": "propfail/MidFlightOne-v0", "two": "propfail/MidFlightTwo-v0"}
FROM_START = {"one": "propfail/LoseOne-v0", "two": "propfail/LoseTwo-v0"}
DRAG = 0.2


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", default="0,1,2,3,4,5,6,7,8")
    ap.add_argument("--cases", default="one,two")
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=4200)
    ap.add_argument("--radius", type=float, default=0.5)
    ap.add_argument("--controllers", default="LQR,RecoveryController,INDI,network,field network,robust network")
    ap.add_argument("--policy", action="append", default=[], help="NAME=PATH of a policy folder for the case's task")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    rule = SuccessRule(radius=args.radius)
    extra = dict(p.split("=", 1) for p in args.policy)
    names = [c for c in args.controllers.split(",") if c] + list(extra)
    out: dict[str, dict[str, list[dict[str, float | None]]]] = {}
    for case in args.cases.split(","):
        out[case] = {n: [] for n in names}
        for speed in (float(s) for s in args.speeds.split(",")):
            wind = {"wind": {"mean": (speed, 0.0, 0.0)}, "linear_drag": DRAG}
            cells = []
            for name in names:
                env_id = FROM_START[case] if name == "LQR" else TASK[case]
                sc = Scenario(f"{case} {speed} m/s", env_id, wind, rule=rule, in_flight=True)
                env = gym.make(env_id, **wind)
                if name == "LQR":
                    policy = baselines.LqrPolicy.for_env(env)
                elif name == "RecoveryController":
                    policy = baselines.RecoveryController.for_env(env)
                elif name == "INDI":
                    policy = baselines.IndiController.for_env(env)
                elif name == "network":
                    policy = propfail.load_policy(TASK[case])
                elif name == "field network":
                    policy = propfail.load_policy(TASK[case].replace("-v0", "-Field-v0"))
                elif name == "robust network":
                    policy = propfail.load_policy(TASK[case], kind="robust")
                else:
                    policy = propfail.load_policy(TASK[case], path=extra[name])
                s = evaluate_policy(sc, policy, args.episodes, args.seed)
                cell = {"speed": speed, "success": s["success_rate"], "rms_m": s["rms_after_recovery_median_m"]}
                out[case][name].append(cell)
                cells.append(f"{name} {s['success_rate'] * 100:5.1f} %")
            print(f"{case} {speed:4.1f} m/s  " + "  ".join(cells), flush=True)
    for case, per in out.items():
        for name, cells in per.items():
            held = 0.0
            for c in cells:
                if c["success"] < 0.95:
                    break
                held = c["speed"]
            print(f"{case}: {name} holds (>= 95 %) up to {held:g} m/s" if cells and cells[0]["success"] >= 0.95
                  else f"{case}: {name} below 95 % already at {cells[0]['speed']:g} m/s")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"episodes": args.episodes, "seed": args.seed, "radius": args.radius, "linear_drag": DRAG, "sweep": out}, f,
                      indent=1)


if __name__ == "__main__":
    main()
