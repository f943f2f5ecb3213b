"""Chooses the hand-over of a residual policy to the plain LQR (inference only) on a seed other
than the evaluation seed: LoseOne-v0, 100 episodes, three (min_yaw_rate, min_up, max_speed)
settings (hold 0.5 s). One line per setting: the setting, success rate, altitude loss median
and max (m), RMS after recovery (m), time to recover (s).

    python training/experiments/handover_sweep.py python/propfail/policies/shipped/LoseOne-v0 777 [--episodes 100]
"""

from __future__ import annotations

import argparse

import propfail
from propfail.training.evaluation import evaluate_handovers, scenario

#: (min_yaw_rate rad/s, min_up, max_speed m/s)
SETTINGS = ((15, 0.85, 3.0), (18, 0.9, 2.0), (12, 0.8, 3.0))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("policy", help="a residual LoseOne-v0 policy or run folder")
    ap.add_argument("seed", type=int, help="seed of episode 0 (not the evaluation's 2026)")
    ap.add_argument("--episodes", type=int, default=100)
    args = ap.parse_args(argv)
    sc = scenario("LoseOne-v0")
    policy = propfail.load_policy(sc.env_id, args.policy)
    settings = [{"min_yaw_rate": yr, "min_up": up, "max_speed": sp, "hold_s": 0.5} for yr, up, sp in SETTINGS]
    for h, _, s in evaluate_handovers(policy, settings, [sc], args.episodes, args.seed):
        print(h["min_yaw_rate"], h["min_up"], h["max_speed"], s["success_rate"], s["altitude_loss_median_m"],
              s["altitude_loss_max_m"], s["rms_after_recovery_median_m"], s["time_to_recover_median_s"], flush=True)


if __name__ == "__main__":
    main()
