"""Hand-over settings of the earlier (PPO residual, now archived) LoseThree policy on a seed other
than the evaluation seed: both yawing-failure scenarios, 100 episodes each, no hand-over and four
(min_yaw_rate, min_up, max_speed) settings (hold 0.5 s).

    python training/experiments/handover_sweep_three.py results/ablations/archived_ppo_residual/policy 777 [--episodes 100]
"""

from __future__ import annotations

import argparse

import propfail
from propfail.training.evaluation import evaluate_handovers, scenario

#: None (no hand-over) or (min_yaw_rate rad/s, min_up, max_speed m/s)
SETTINGS = (None, (25.0, 0.85, 3.0), (20.0, 0.85, 3.0), (25.0, 0.9, 2.0), (30.0, 0.85, 3.0))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("policy", help="a residual LoseThree-v0 policy or run folder")
    ap.add_argument("seed", type=int, help="seed of episode 0 (not the evaluation's 2026)")
    ap.add_argument("--episodes", type=int, default=100)
    args = ap.parse_args(argv)
    scenarios = [scenario("LoseThree-v0 r0 10-20"), scenario("LoseThree-v0 r0 20-35")]
    policy = propfail.load_policy(scenarios[0].env_id, args.policy)
    settings = [None if t is None else {"min_yaw_rate": t[0], "min_up": t[1], "max_speed": t[2], "hold_s": 0.5} for t in SETTINGS]
    for h, sc, s in evaluate_handovers(policy, settings, scenarios, args.episodes, args.seed):
        label = None if h is None else (h["min_yaw_rate"], h["min_up"], h["max_speed"])
        print(label, sc.name, f"success {s['success_rate']:.2f} within3m {s['altitude_loss_within_3m_rate']:.2f} "
              f"median {s['altitude_loss_median_m']:.2f} p90 {s['altitude_loss_p90_m']:.2f}", flush=True)


if __name__ == "__main__":
    main()
