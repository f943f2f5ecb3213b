"""Frames per second of `render_mode="rgb_array"` (the target: >= 200 at 480x480), headless.

    python benchmarks/render_fps.py [--size 480] [--frames 200] [--repeats 5]

Each env id is stepped 150 control steps with random actions (a trail, a tilted vehicle), then
`env.render()` is timed (drawing and the (H, W, 3) uint8 copy) in `--repeats` runs of
`--frames` frames; prints each run and the median, by the wall clock and per CPU second of this
process (the latter less sensitive to other load on a shared machine).
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np

import propfail  # noqa: F401  (registers the ids)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--size", type=int, default=480)
    p.add_argument("--frames", type=int, default=200)
    p.add_argument("--repeats", type=int, default=5)
    args = p.parse_args()
    for env_id in ("propfail/LoseOne-v0", "propfail/LoseThree-v0"):
        env = gym.make(env_id, render_mode="rgb_array", render_size=args.size)
        env.reset(seed=0)
        env.action_space.seed(0)
        for _ in range(150):
            env.step(env.action_space.sample())
        frame = env.render()
        assert frame.shape == (args.size, args.size, 3) and frame.dtype == np.uint8
        runs, cpu = [], []
        for _ in range(args.repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            for _ in range(args.frames):
                env.render()
            runs.append(args.frames / (time.perf_counter() - t0))
            cpu.append(args.frames / (time.process_time() - c0))
        print(f"{env_id} {args.size}x{args.size}: frames/s (wall) {[round(r) for r in runs]}, median "
              f"{statistics.median(runs):.0f}; per CPU second, median {statistics.median(cpu):.0f}")


if __name__ == "__main__":
    main()
