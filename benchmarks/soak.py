#!/usr/bin/env python
"""Soak test: a long run of the native vector env with random actions and autoreset,
sampling the process's resident memory and checking every observation and reward.

    python benchmarks/soak.py                                   # 1e9 physics substeps (minutes)
    python benchmarks/soak.py --substeps 1e7                    # a quick check
    python benchmarks/soak.py --json results/benchmarks/soak.json

Counts physics substeps (RK4 steps of one env): env steps x substeps per control step. Memory is
VmRSS from /proc/self/status, sampled every --sample-every batch steps; the growth is the last
sample minus the first one after --warmup batch steps. Exit status 1 if any observation or
reward is non-finite, an observation leaves the observation space, or the memory grows by more
than --max-growth-mb. Not a test: the result goes into BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import propfail


def rss_mb() -> float:
    """Resident set size of this process (MiB), from /proc/self/status (Linux)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="propfail/LoseThree-v0", help="env id (default %(default)s)")
    p.add_argument("--num-envs", type=int, default=4096, help="batch size (default %(default)s)")
    p.add_argument("--substeps", type=float, default=1e9, help="physics substeps to run in all (default %(default).0e)")
    p.add_argument("--autoreset", default="next_step", choices=["next_step", "same_step"], help="autoreset mode")
    p.add_argument("--policy", default="random", choices=["random", "lqr"],
                   help="actions: uniform random, or the paper's LQR (propfail.baselines.LqrPolicy, episode_start from "
                        "the autoreset) so that the policy's memory is soaked too")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--sample-every", type=int, default=200, help="batch steps between memory samples")
    p.add_argument("--warmup", type=int, default=200, help="batch steps before the reference memory sample")
    p.add_argument("--max-growth-mb", type=float, default=64.0, help="memory growth that fails the soak (MiB)")
    p.add_argument("--max-seconds", type=float, default=None, help="stop early after this wall time (reported)")
    p.add_argument("--json", default=None, help="write the summary here (e.g. results/benchmarks/soak.json)")
    args = p.parse_args(argv)

    envs = gym.make_vec(args.env, num_envs=args.num_envs, autoreset_mode=args.autoreset)
    cfg = envs.unwrapped.config if hasattr(envs, "unwrapped") else envs.config
    per_step = int(cfg.substeps) * args.num_envs
    batch_steps = max(1, int(np.ceil(args.substeps / per_step)))
    space = envs.single_observation_space
    low, high = space.low[None, :], space.high[None, :]
    rng = np.random.default_rng(args.seed)

    policy = None
    if args.policy == "lqr":
        from propfail.baselines import LqrPolicy

        policy = LqrPolicy.for_env(envs)
    rss0 = rss_mb()
    obs, _ = envs.reset(seed=args.seed)
    starts = np.ones(args.num_envs, dtype=bool)
    pending = np.zeros(args.num_envs, dtype=bool)
    samples: list[tuple[int, float]] = [(0, rss_mb())]
    ref = None
    nonfinite_obs = nonfinite_reward = out_of_space = 0
    episodes = 0
    reasons = {name: 0 for name in propfail.REASONS[1:]}
    t0 = time.perf_counter()
    done_steps = 0
    for k in range(1, batch_steps + 1):
        if policy is None:
            actions = rng.uniform(-1.0, 1.0, (args.num_envs, 4)).astype(np.float32)
        else:
            actions, _ = policy.predict(obs, episode_start=starts)
        obs, reward, terminated, truncated, info = envs.step(actions)
        if not np.isfinite(obs).all():
            nonfinite_obs += int((~np.isfinite(obs)).any(axis=1).sum())
        elif ((obs < low) | (obs > high)).any():
            out_of_space += int(((obs < low) | (obs > high)).any(axis=1).sum())
        if not np.isfinite(reward).all():
            nonfinite_reward += int((~np.isfinite(reward)).sum())
        ended = terminated | truncated
        # SAME_STEP: obs is already the reset one. NEXT_STEP: the next step resets an env that ended
        # (its action ignored), so the observation after that one starts the episode.
        if args.autoreset == "same_step":
            starts = ended
        else:
            starts, pending = pending, ended
        if ended.any():
            episodes += int(ended.sum())
            codes = info.get("termination")
            if codes is None and "final_info" in info:
                codes = info["final_info"].get("termination")
            if codes is not None:
                for c in np.asarray(codes)[terminated]:
                    if 0 < int(c) < len(propfail.REASONS):
                        reasons[propfail.REASONS[int(c)]] += 1
        done_steps = k
        if k % args.sample_every == 0 or k == batch_steps:
            samples.append((k, rss_mb()))
            if ref is None and k >= args.warmup:
                ref = samples[-1]
            if args.max_seconds is not None and time.perf_counter() - t0 > args.max_seconds:
                break
    wall = time.perf_counter() - t0
    envs.close()
    substeps = done_steps * per_step
    rss = [r for _, r in samples]
    ref = ref or samples[-1]
    growth = samples[-1][1] - ref[1]
    ok = nonfinite_obs == 0 and nonfinite_reward == 0 and out_of_space == 0 and growth <= args.max_growth_mb
    stride = max(1, len(samples) // 200)
    summary = {
        "ok": ok,
        "complete": done_steps == batch_steps,
        "env_id": args.env,
        "num_envs": args.num_envs,
        "autoreset": args.autoreset,
        "policy": args.policy,
        "substeps_per_env_step": int(cfg.substeps),
        "substeps": int(substeps),
        "env_steps": int(done_steps * args.num_envs),
        "batch_steps": int(done_steps),
        "episodes_ended": episodes,
        "terminations": reasons,
        "wall_s": round(wall, 2),
        "substeps_per_s": round(substeps / wall) if wall > 0 else None,
        "rss_mb": {"before_env": round(rss0, 1), "first": round(rss[0], 1), "reference_after_warmup": round(ref[1], 1),
                   "last": round(rss[-1], 1), "max": round(max(rss), 1), "growth_after_warmup": round(growth, 1)},
        "rss_samples_mb": [(k, round(r, 1)) for k, r in samples[::stride]],
        "nonfinite_obs_rows": nonfinite_obs,
        "nonfinite_rewards": nonfinite_reward,
        "obs_outside_space_rows": out_of_space,
        "command": " ".join(["python", "benchmarks/soak.py"] + (argv if argv is not None else sys.argv[1:])),
        "machine": {"cpu": _cpu(), "nproc": os.cpu_count(), "python": platform.python_version(), "numpy": np.__version__,
                    "gymnasium": gym.__version__, "propfail": propfail.__version__,
                    "RAYON_NUM_THREADS": os.environ.get("RAYON_NUM_THREADS", "(not set)")},
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }
    print(f"soak {args.env} N={args.num_envs}: {substeps:.3e} substeps in {wall:.1f} s ({summary['substeps_per_s']:,} /s), "
          f"{episodes} episodes; RSS first {rss[0]:.1f} MiB, last {rss[-1]:.1f}, max {max(rss):.1f}, growth after warm-up "
          f"{growth:+.1f}; non-finite obs rows {nonfinite_obs}, rewards {nonfinite_reward}, outside space {out_of_space}; "
          f"{'OK' if ok else 'FAILED'}{'' if summary['complete'] else ' (stopped early: --max-seconds)'}")
    if args.json:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(summary, indent=1) + "\n")
        print(f"wrote {args.json}")
    return 0 if ok else 1


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


if __name__ == "__main__":
    sys.exit(main())
