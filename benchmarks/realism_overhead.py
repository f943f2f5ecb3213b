"""What the flight-as-it-happens options cost (docs/realism.md): the native vector env with every option
off and with all of them on, in the same build and run, as physics substeps per second.

    python benchmarks/realism_overhead.py [--envs 4096] [--steps 200] [--repeats 5] [--out FILE]
    python benchmarks/realism_overhead.py --off-only   # also runs on a build without the options
    python benchmarks/realism_overhead.py --breakdown  # also all on but the Gaussian draws

`--breakdown` adds the all-on case with ideal sensors and a steady wind (no gusts): every option
but the 21 Gaussian draws per env step (3 for the gusts' control-rate OU step, 18 for the sensor
noise, bias and drift), so the difference is what those draws cost.

The cases take turns, one block of `--steps` steps each, `--repeats` times; each is reported as
its median, and beside it the median of its block-by-block ratios to options off. Run it with
nothing else busy on the machine; BENCHMARKS.md quotes the medians."""

from __future__ import annotations

import argparse
import json
import os

# numpy's BLAS threads would spin beside rayon's on the same cores.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import platform
import statistics
import sys
import time

import gymnasium as gym
import numpy as np

import propfail  # noqa: F401  (registers the ids)

#: Every flight-as-it-happens option switched on at once.
ALL_ON = {
    "failures": {"case": "successive", "time": (1.0, 4.0), "gap": (2.0, 4.0)},
    "observe_failure": "none",
    "sensors": "onboard",
    "obs_delay": 0.005,
    "action_delay": 0.003,
    "motor_time_scale": (0.8, 1.2),
    "kappa_f_scale": (0.95, 1.05),
    "f_max": (7.0, 8.0),
    "arm_length_scale": (0.98, 1.02),
    "com_offset_max": 0.005,
    "linear_drag": 0.05,
    "wind": {"mean": (1.0, 0.0, 0.0), "gust_std": 0.5, "gust_time": 1.0},
    "thrust_loss": "paper",
}
#: All on but what draws Gaussian numbers each step (sensor noise, gusts).
NO_DRAWS = {**ALL_ON, "sensors": "ideal", "wind": {"mean": (1.0, 0.0, 0.0), "gust_std": 0.0, "gust_time": 1.0}}
BASE = {"f_max": 7.6, "start_height": 250.0, "bounds": (100.0, 100.0, 300.0), "episode_seconds": 25.0}


class _Case:
    """One configuration's vector env, stepped in timed blocks."""

    def __init__(self, kwargs: dict, envs: int):
        self.env = gym.make_vec("propfail/Quadrocopter-v0", num_envs=envs, **{**BASE, **kwargs})
        self.env.reset(seed=0)
        self.act = np.zeros((envs, 4), dtype=np.float32)
        self.per_step = envs * self.env.unwrapped.config.substeps
        self.env.step(self.act)
        self.rates: list[float] = []

    def block(self, steps: int) -> None:
        t = time.perf_counter()
        for _ in range(steps):
            self.env.step(self.act)
        self.rates.append(self.per_step * steps / (time.perf_counter() - t))


def measure(cases: dict[str, dict], envs: int, steps: int, repeats: int) -> dict[str, list[float]]:
    """Substeps per second of each case, `repeats` blocks each, the cases taking turns block by
    block (so that the machine's drift, large on a shared VM, falls on every case alike)."""
    made = {name: _Case(kw, envs) for name, kw in cases.items()}
    for _ in range(repeats):
        for case in made.values():
            case.block(steps)
    return {name: case.rates for name, case in made.items()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--envs", type=int, default=4096)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--off-only", action="store_true", help="only the options-off case (for an older build)")
    ap.add_argument("--breakdown", action="store_true", help="also all on without the Gaussian draws")
    ap.add_argument("--out", default=None, help="JSON output file (default: print only)")
    a = ap.parse_args(argv)
    cases = {"off": {}}
    if not a.off_only:
        cases["all_on"] = ALL_ON
        if a.breakdown:
            cases["no_draws"] = NO_DRAWS
    rates = measure(cases, a.envs, a.steps, a.repeats)
    med = {name: statistics.median(r) for name, r in rates.items()}
    off = med["off"]
    out = {"envs": a.envs, "steps": a.steps, "repeats": a.repeats, "off_substeps_per_s": off,
           "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
           "command": " ".join(["python", os.path.relpath(sys.argv[0]), *sys.argv[1:]])}
    print(f"options off: {off / 1e6:.2f} M substeps/s (median of {a.repeats} blocks of {a.steps} steps)")
    for name, key, label in (("all_on", "all_on", "all options on"),
                             ("no_draws", "no_draws", "all on but sensor noise and gusts")):
        if name in med:
            # Also the median of the block-by-block ratios (each against the off block before it).
            paired = statistics.median(x / y for x, y in zip(rates[name], rates["off"]))
            out.update({f"{key}_substeps_per_s": med[name], f"{key}_over_off": med[name] / off,
                        f"{key}_over_off_paired": paired})
            print(f"{label}: {med[name] / 1e6:.2f} M substeps/s ({med[name] / off:.1%} of off; "
                  f"block by block {paired:.1%})")
    if a.out:
        with open(a.out, "w") as f:
            json.dump(out, f, indent=1)
        print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
