"""The shipped LoseThree policy and the LQR across bands of the yaw rate at the failure, including
the bands between the evaluation scenarios (the schedule switches laws at 8 and 20 rad/s).

    python training/experiments/three_lost_r0_sweep.py [SEED] [POLICY_DIR] [--episodes 100]
        (default seed 777, the shipped policy; a markdown table on stdout)
"""

from __future__ import annotations

import argparse

import gymnasium as gym

import propfail
from propfail.policies import LqrPolicy
from propfail.training.evaluation import Scenario, evaluate_policy
from propfail.envs.success import ARREST

#: Bands of r0 (rad/s), with the evaluation's two yawing scenarios and the bands around the
#: schedule's switches.
BANDS = ((0.5, 4.0), (4.0, 8.0), (8.0, 10.0), (10.0, 20.0), (18.0, 22.0), (20.0, 35.0))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("seed", type=int, nargs="?", default=777, help="seed of episode 0 (not the evaluation's 2026)")
    ap.add_argument("policy", nargs="?", default=None, help="policy or run folder (default: the shipped policy)")
    ap.add_argument("--episodes", type=int, default=100, help="episodes per band")
    args = ap.parse_args(argv)
    print("| r0 band (rad/s) | policy | success | terminated | altitude loss median / p90 (m) | lost <= 3 m |")
    print("|---|---|---|---|---|---|")
    for lo, hi in BANDS:
        sc = Scenario(f"r0 {lo:g}-{hi:g}", "propfail/LoseThree-v0", {"start_yaw_rate": (lo, hi)}, ARREST)
        policies = (("LQR", LqrPolicy.for_env(gym.make(sc.env_id))), ("learned", propfail.load_policy(sc.env_id, args.policy)))
        for name, pol in policies:
            s = evaluate_policy(sc, pol, args.episodes, args.seed)
            print(f"| {lo:g}-{hi:g} | {name} | {s['success_rate']:.0%} | {s['terminated_rate']:.0%} | "
                  f"{s['altitude_loss_median_m']:.2f} / {s['altitude_loss_p90_m']:.2f} | {s['altitude_loss_within_3m_rate']:.0%} |",
                  flush=True)


if __name__ == "__main__":
    main()
