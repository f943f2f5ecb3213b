"""The outer loop of the DAgger teacher for `MidFlightTwo-v0` (RESULTS.md section 7):
the `RecoveryController`'s healthy `omega_n` and its recovery `integral_gain`, against the
evaluation's "RMS after" (position RMS from the recovery on; for two lost the whole episode).

Selection on seeds 5000 + i (never the evaluation's); the chosen setting and the defaults are then
reported on the evaluation's seeds 2026 + i. The controller here flies with its own detector; the
DAgger teacher (`PrivilegedRecovery`, told the truth) gives the same RMS to three digits.

    python training/experiments/recovery_teacher_tuning.py [--episodes 50] [--task MidFlightTwo-v0]
"""

from __future__ import annotations

import argparse
import itertools
import json

import gymnasium as gym

import propfail  # noqa: F401  (registers the envs)
from propfail.baselines import RecoveryController
from propfail.training import evaluation as ev

GRID = {"omega_n": (1.5, 2.0, 2.5, 3.0, 4.0), "integral_gain": (0.1, 0.25, 0.5, 1.0)}
DEFAULTS = {"omega_n": 3.0, "integral_gain": 0.25}


def rms(task: str, options: dict[str, float], episodes: int, seed: int) -> dict[str, float]:
    """Success rate and median RMS after (m) of the RecoveryController with `options`."""
    sc = ev.scenario(task)
    env = gym.make(sc.env_id, **sc.env_kwargs)
    policy = RecoveryController.for_env(env, **options)
    env.close()
    s = ev.summarise_in_flight(ev.in_flight_metrics(sc, ev.run_scenario(sc, policy, episodes, seed)))
    return {"success": s["success_rate"], "rms_after_median_m": round(s["rms_after_recovery_median_m"], 4)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--task", default="MidFlightTwo-v0")
    args = ap.parse_args()
    rows = []
    for wn, ki in itertools.product(GRID["omega_n"], GRID["integral_gain"]):
        opts = {"omega_n": wn, "integral_gain": ki}
        r = rms(args.task, opts, args.episodes, 5000)
        rows.append((opts, r))
        print(json.dumps({**opts, **r}), flush=True)
    best = min((r for r in rows if r[1]["success"] == 1.0), key=lambda r: r[1]["rms_after_median_m"])[0]
    print(f"selected (seeds 5000 + i): {best}")
    for name, opts in (("defaults", DEFAULTS), ("selected", best)):
        print(f"{name} on the evaluation seeds (2026 + i, 100 episodes): {opts} {rms(args.task, opts, 100, 2026)}")


if __name__ == "__main__":
    main()
