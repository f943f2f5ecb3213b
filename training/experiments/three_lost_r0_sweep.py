"""The shipped LoseThree policy and the LQR across bands of the yaw rate at the failure, including
the bands between the evaluation scenarios (the schedule switches laws at 8 and 20 rad/s).

    python training/experiments/three_lost_r0_sweep.py [SEED] [POLICY_DIR]   (100 episodes per band;
                                                       default the shipped policy)
"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import gymnasium as gym  # noqa: E402

import propfail  # noqa: E402
from evaluate import Scenario, metrics, run_scenario, summarise  # noqa: E402
from propfail.baselines import LqrPolicy  # noqa: E402

seed = int(sys.argv[1]) if len(sys.argv) > 1 else 777
path = sys.argv[2] if len(sys.argv) > 2 else None
bands = [(0.5, 4.0), (4.0, 8.0), (8.0, 10.0), (10.0, 20.0), (18.0, 22.0), (20.0, 35.0)]
print("| r0 band (rad/s) | policy | success | terminated | altitude loss median / p90 (m) | lost <= 3 m |")
print("|---|---|---|---|---|---|")
for lo, hi in bands:
    sc = Scenario(f"r0 {lo:g}-{hi:g}", "propfail/LoseThree-v0", {"start_yaw_rate": (lo, hi)}, arrest_rule=True, max_altitude_loss=100.0)
    for name, pol in (("LQR", LqrPolicy.for_env(gym.make(sc.env_id))), ("learned", propfail.load_policy(sc.env_id, path))):
        s = summarise(metrics(sc, run_scenario(sc, pol, 100, seed)))
        print(f"| {lo:g}-{hi:g} | {name} | {s['success_rate']:.0%} | {s['terminated_rate']:.0%} | "
              f"{s['altitude_loss_median_m']:.2f} / {s['altitude_loss_p90_m']:.2f} | {s['altitude_loss_within_3m_rate']:.0%} |")
