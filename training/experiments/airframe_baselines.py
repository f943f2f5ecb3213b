"""The preset airframes (RESULTS.md, section "Bring your own airframe"): each preset's report
(`report_<name>.json`), and the RecoveryController and the IndiController, designed by `for_env`
for the airframe's vehicle (their settings as shipped, tuned on the paper's vehicle), on the
in-flight rows of the cases the report finds feasible, 100 episodes each from the evaluation
seed 2026.

    python training/experiments/airframe_baselines.py --out results/experiments/airframe

`--probe` adds what was tried on the selection seeds 777 (`probe.json`): the detector's
thresholds scaled by the hover thrust on the Crazyflie, and the two-lost cascade's settings on
the Hummingbird.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import gymnasium as gym

import propfail  # noqa: F401
from propfail._airframe import AIRFRAMES
from propfail.baselines import IndiController, RecoveryController
from propfail.envs.scenario import scenario
from propfail.envs.success import episode_metrics
from propfail.training.airframe import report
from propfail.training.evaluation import run_scenario

EPISODES, SEED = 100, 2026
ROWS = {"one": "MidFlightOne-v0", "two_opposing": "MidFlightTwo-v0"}


#: The Hummingbird's two-lost probes: RecoveryController options (its default case options otherwise).
TWO_LOST_PROBES = {
    "as shipped": {},
    "paper's axis weights (1000, 2)": {2: {"q_axis": [1000.0, 2.0]}},
    "axis weights (100, 100)": {2: {"q_axis": [100.0, 100.0]}},
    "axis weights (5, 5)": {2: {"q_axis": [5.0, 5.0]}},
    "outer loop omega_n 0.5": {2: {"q_axis": [20.0, 20.0], "omega_n": 0.5}},
    "outer loop omega_n 2": {2: {"q_axis": [20.0, 20.0], "omega_n": 2.0}},
    "rate weight 5": {2: {"q_axis": [20.0, 20.0], "q_rates": 5.0}},
    "no orbit filter": {2: {"q_axis": [20.0, 20.0], "orbit_filter": False}},
    "tilt limit 0.3 rad": {2: {"q_axis": [20.0, 20.0], "max_tilt": 0.3}},
}


def _row(name: str, row: str):
    sc = scenario(row)
    sc = dataclasses.replace(sc, env_kwargs={**sc.env_kwargs, "vehicle": str(AIRFRAMES[name])})
    return sc, gym.make(sc.env_id, **sc.env_kwargs)


def probe(out: Path) -> None:
    rows = []
    for row in ROWS.values():  # the Crazyflie, thresholds scaled by its hover thrust
        sc, env = _row("crazyflie21", row)
        v = env.unwrapped.config.vehicle
        s = (v.mass * v.gravity) / (propfail.Vehicle.paper().mass * propfail.Vehicle.paper().gravity)
        pol = RecoveryController.for_env(env, threshold=0.4 * s, threshold_recovering=0.8 * s)
        m = episode_metrics(sc.rule, run_scenario(sc, pol, EPISODES, 777))
        rows.append({"airframe": "crazyflie21", "row": row, "probe": f"thresholds x {s:.4f}", "success": float(m["success"].mean()),
                     "terminated": float(m["terminated"].mean())})
        print(rows[-1], flush=True)
    sc, env = _row("hummingbird", "MidFlightTwo-v0")
    for label, case in TWO_LOST_PROBES.items():
        options = {1: {"spin_up_rate": 15.0}, 2: {"q_axis": [20.0, 20.0]}} | case
        m = episode_metrics(sc.rule, run_scenario(sc, RecoveryController.for_env(env, case_options=options), EPISODES, 777))
        rows.append({"airframe": "hummingbird", "row": "MidFlightTwo-v0", "probe": label, "success": float(m["success"].mean()),
                     "terminated": float(m["terminated"].mean())})
        print(rows[-1], flush=True)
    (out / "probe.json").write_text(json.dumps({"seed": 777, "episodes": EPISODES, "rows": rows}, indent=1) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/experiments/airframe")
    ap.add_argument("--probe", action="store_true", help="also the probes on seeds 777 (probe.json)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in AIRFRAMES:
        (out / f"report_{name}.json").write_text(json.dumps(report(name), indent=1) + "\n")
    for name in ("crazyflie21", "hummingbird"):
        r = report(name, spin_up=False)
        for case, row in ROWS.items():
            if not r["cases"][case]["feasible"]:
                continue
            sc, env = _row(name, row)
            for cls in (RecoveryController, IndiController):
                m = episode_metrics(sc.rule, run_scenario(sc, cls.for_env(env), EPISODES, SEED))
                rows.append({"airframe": name, "row": row, "controller": cls.__name__, "success": float(m["success"].mean()),
                             "terminated": float(m["terminated"].mean()), "episodes": EPISODES, "seed": SEED})
                print(rows[-1], flush=True)
    (out / "baselines.json").write_text(json.dumps({"command": f"python training/experiments/airframe_baselines.py --out {args.out}",
                                                    "rows": rows}, indent=1) + "\n")
    lines = ["| airframe | row | controller | success | terminated |", "|---|---|---|---|---|"]
    lines += [f"| {r['airframe']} | {r['row']} | {r['controller']} | {100 * r['success']:.0f} % | {100 * r['terminated']:.0f} % |" for r in rows]
    (out / "baselines.md").write_text("\n".join(lines) + "\n")
    print(out / "baselines.md")
    if args.probe:
        probe(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
