#!/usr/bin/env python
"""Cost of the three-lost spin-up: the shipped schedule's `predict` at batch 1 and 100 against
the env's step (`gym.make_vec("propfail/LoseThree-v0", num_envs=N)`), and the CPU time of one
planner hover episode (`load_policy("propfail/LoseThree-v0", kind="planned")`, default plan).

    python benchmarks/spinup.py                  # all three
    python benchmarks/spinup.py --no-planner     # the predict and step figures only

Times are per call (µs; per env at batch 100), the best of `--repeats` runs of `--steps` steps
on one episode's observations (process CPU time, which another job on the machine moves less
than wall time); the planner's is the CPU time (s) of one hover episode to its end.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import propfail  # noqa: E402


def _observations(n: int, steps: int, seed: int) -> list[np.ndarray]:
    """One episode's observations (the shipped schedule flying), so predict sees real phases."""
    env = gym.make_vec("propfail/LoseThree-v0", num_envs=n)
    policy = propfail.load_policy("propfail/LoseThree-v0")
    obs, _ = env.reset(seed=seed)
    out = []
    start = np.ones(n, dtype=bool)
    for _ in range(steps):
        out.append(obs.copy())
        a, _ = policy.predict(obs, episode_start=start)
        start[:] = False
        obs, *_ = env.step(a)
    env.close()
    return out


def predict_and_step(n: int, steps: int, repeats: int) -> tuple[float, float]:
    """(predict, env.step) µs per call at batch n, best of `repeats`."""
    trace = _observations(n, steps, seed=11)
    policy = propfail.load_policy("propfail/LoseThree-v0")
    best_p = best_s = float("inf")
    env = gym.make_vec("propfail/LoseThree-v0", num_envs=n)
    for _ in range(repeats):
        start = np.ones(n, dtype=bool)
        t0 = time.process_time()
        for obs in trace:
            a, _ = policy.predict(obs, episode_start=start)
            start[:] = False
        best_p = min(best_p, (time.process_time() - t0) / steps * 1e6)
        env.reset(seed=11)
        a = np.zeros((n, 4), dtype=np.float32)
        t0 = time.process_time()
        for _ in range(steps):
            env.step(a)
        best_s = min(best_s, (time.process_time() - t0) / steps * 1e6)
    env.close()
    return best_p, best_s


def planner_episode(seed: int) -> float:
    """CPU seconds of one planned hover episode (identification, plan, and the flight; the
    `cma` package imported before, a one-time cost)."""
    import cma  # noqa: F401
    env = gym.make_vec("propfail/LoseThree-v0", num_envs=1, vectorization_mode="vector_entry_point",
                       autoreset_mode=gym.vector.AutoresetMode.DISABLED)
    policy = propfail.load_policy("propfail/LoseThree-v0", kind="planned")
    obs, _ = env.reset(seed=seed)
    start = np.ones(1, dtype=bool)
    t0 = time.process_time()
    for _ in range(env.unwrapped.config.max_episode_steps if hasattr(env.unwrapped, "config") else 2000):
        a, _ = policy.predict(obs, episode_start=start)
        start[:] = False
        obs, _, te, tr, _ = env.step(a)
        if te[0] or tr[0]:
            break
    cpu = time.process_time() - t0
    env.close()
    plan = policy.plans.get(0, {})
    print(f"planner episode seed {seed}: {cpu:.2f} s CPU; schedule cost {plan.get('schedule_cost')}, plan cost {plan.get('cost')}, "
          f"altitude loss on the model {plan.get('altitude_loss_m')} m")
    return cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-planner", action="store_true")
    ap.add_argument("--planner-seeds", type=int, nargs="*", default=[3])
    args = ap.parse_args()
    for n in (1, 100):
        p, s = predict_and_step(n, args.steps, args.repeats)
        per = "per call" if n == 1 else "per env"
        print(f"batch {n}: predict {p / n:.2f} µs, env.step {s / n:.2f} µs {per}")
    if not args.no_planner:
        for seed in args.planner_seeds:
            planner_episode(seed)


if __name__ == "__main__":
    main()
