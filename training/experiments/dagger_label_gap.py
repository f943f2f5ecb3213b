"""How far a MidFlightThree-v0 DAgger student is from its spin-up teacher's labels, by phase
(the MidFlightThree attempts, RESULTS.md section 7): the student flies (deterministic),
the privileged teacher (`DetectedSpinUp` over `PrivilegedRecovery`, hold "arrest") labels every
step; printed per phase (before the arrest point, after it, and after it split by whether the
teacher has handed over to its LQR or still flies its law) for the remaining propeller: the
mean and RMS of student minus label, the labels' spread and share saturated, the student's
spread and its correlation with the labels.

    python training/experiments/dagger_label_gap.py runs/MidFlightThree-v0__dagger__0__arrest_cont [--envs 48] [--seed 555]
    python training/experiments/dagger_label_gap.py runs/MidFlightThree-v0__dagger__0__memoryless_cont --memoryless
    python training/experiments/dagger_label_gap.py runs/MidFlightThree-v0__dagger__0__handover_cont --memoryless --handover arrest
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import propfail
from propfail.policies.observation import env_config
from propfail.training.imitation import DaggerConfig, _expert, _lost_bits


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("policy", help="the student's policy folder (HistoryFeatures with arrest_point)")
    ap.add_argument("--envs", type=int, default=48)
    ap.add_argument("--seed", type=int, default=555)
    ap.add_argument("--hold", default="arrest", help="the teacher's SpinUpPolicy hold")
    ap.add_argument("--handover", default="orbit", help="the teacher's SpinUpPolicy handover")
    ap.add_argument("--memoryless", action="store_true", help="the teacher's LQR without orbit filter, outer loop at 100 Hz")
    args = ap.parse_args()
    options = {"orbit_filter": False, "outer_hz": 100.0} if args.memoryless else {}
    cfg = DaggerConfig("propfail/MidFlightThree-v0", expert="spin-up", success="arrest", spin_up_hold=args.hold,
                       spin_up_handover=args.handover, spin_up_options=options)
    n = args.envs
    venv = gym.make_vec(cfg.env_id, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode="disabled")
    teacher = _expert(cfg, venv)
    student = propfail.load_policy(cfg.env_id, args.policy)
    obs, info = venv.reset(seed=args.seed)
    ft = np.asarray(info["failure_time"], dtype=np.float64)
    t, starts, alive = np.zeros(n), np.ones(n, bool), np.ones(n, bool)
    dt = env_config(venv).control_dt
    steps = int(round(float(env_config(venv).kwargs()["episode_seconds"]) / dt))
    rows = []
    for k in range(steps):
        if k > 0:
            teacher.recovery.switch_to(_lost_bits(ft, t - cfg.label_delay))
        label, _ = teacher.predict(obs, episode_start=starts)
        act, _ = student.predict(obs, episode_start=starts)
        rows.append((label, act, student.features._arrest._arrested.copy(), teacher.remaining, alive.copy(),
                     teacher.spin_up.handed_over))
        starts[:] = False
        obs, _, term, trunc, info = venv.step(act)
        ft = np.asarray(info["failure_time"], dtype=np.float64)
        t += dt
        alive &= ~(term | trunc)
    lab, act, arrested, remaining, live, lqr = (np.array([r[i] for r in rows]) for i in range(6))
    for name, phase in (("spin-up (before the arrest)", ~arrested), ("hold (after the arrest)", arrested),
                        ("  of which the teacher on its LQR", arrested & lqr), ("  of which the teacher on its law", arrested & ~lqr)):
        k, e = np.nonzero(phase & live & (remaining > 0))
        if len(k) == 0:
            print(f"{name}: no steps")
            continue
        j = remaining[k, e] - 1
        lab_j, act_j = lab[k, e, j], act[k, e, j]
        d = act_j - lab_j
        print(f"{name}: {len(d)} steps; student - label mean {d.mean():+.4f}, RMS {np.sqrt(np.mean(d ** 2)):.4f}; "
              f"labels std {lab_j.std():.3f} ({np.mean(np.abs(lab_j) > 0.99):.1%} saturated), student std {act_j.std():.3f}, "
              f"correlation {np.corrcoef(lab_j, act_j)[0, 1]:.3f}")


if __name__ == "__main__":
    main()
