"""Throughput of the environments against a plain-numpy batched RK4 of the same model.

Measures, in one run:

- env steps/s through ``gymnasium.make_vec(id, num_envs=N)`` (the native Rust batch) with random
  actions, at each N of ``--sizes``, and the physics substeps/s this implies (steps x substeps);
- the numpy reference (`propfail.reference`, physics only: no observation, reward or
  termination) stepping N states with the same control period and physics step, same N;
- the single env through ``gymnasium.make`` (with its default wrappers) steps/s.

Actions are pre-generated (not timed). Each measurement is repeated ``--repeats`` times, each
repeat lasting at least ``--min-time`` seconds (whole calls); the table shows medians and the
ratios rust / numpy. The ratios are the point: absolute numbers depend on the machine and its
load (the machine info is printed with the results).

    propfail bench                                        # N = 1, 64, 1024, 4096, 5 repeats
    propfail bench --sizes 1 64 --repeats 1 --min-time 0.2   # a quick check
    propfail bench --out results.json
    python benchmarks/throughput.py ...                   # the same (--json PATH = --out PATH)

`propfail bench` writes the JSON to `--out` (default `throughput.json` in the current folder);
`benchmarks/throughput.py` writes one only with `--json`/`--out` (the committed record,
`results/benchmarks/throughput.json`, is written with `--json results/benchmarks/throughput.json`).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from typing import Any, Callable

import gymnasium as gym
import numpy as np

import propfail
from propfail.reference import Reference

from ._progress import progress_bar

__all__ = ["TARGETS", "machine_info", "timed", "bench_vector", "bench_numpy", "bench_single", "build_parser", "main"]

# Targets of issue 2 (this project's 2-core reference machine); printed for comparison only.
TARGETS = {"steps_4096": 1_000_000, "ratio_4096": 5.0, "ratio_1": 100.0, "single": 300_000}


def machine_info() -> dict[str, Any]:
    cpu = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:
        affinity = os.cpu_count()
    return {
        "cpu": cpu,
        "nproc": affinity,
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "gymnasium": gym.__version__,
        "propfail": propfail.__version__,
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE", "(not set)"),
        "RAYON_NUM_THREADS": os.environ.get("RAYON_NUM_THREADS", "(not set)"),
        "platform": platform.platform(),
    }


def timed(run_calls: Callable[[int], None], min_time: float, repeats: int, warmup_calls: int = 2) -> list[float]:
    """Calls/s of `run_calls(k)` (k calls), `repeats` times; each repeat at least `min_time` s."""
    run_calls(warmup_calls)
    rates = []
    for _ in range(repeats):
        calls, elapsed, chunk = 0, 0.0, 1
        t0 = time.perf_counter()
        while elapsed < min_time:
            run_calls(chunk)
            calls += chunk
            elapsed = time.perf_counter() - t0
            chunk = min(chunk * 2, 4096)
        rates.append(calls / elapsed)
    return rates


def bench_vector(env_id: str, n: int, kwargs: dict[str, Any], min_time: float, repeats: int, pool: int, seed: int) -> dict[str, Any]:
    env = gym.make_vec(env_id, num_envs=n, **kwargs)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (pool, n, 4)).astype(np.float32)
    state = {"i": 0}

    def run(k: int) -> None:
        i = state["i"]
        step = env.step
        for _ in range(k):
            step(actions[i])
            i += 1
            if i == pool:
                i = 0
        state["i"] = i

    cfg = env.unwrapped.config
    substeps = int(round(cfg.control_dt / cfg.physics_dt))
    rates = [r * n for r in timed(run, min_time, repeats)]
    env.close()
    return {"steps_per_s": rates, "substeps": substeps, "physics_dt": cfg.physics_dt, "control_hz": cfg.control_hz, "lost": cfg.lost, "vehicle": cfg.vehicle}


def bench_numpy(n: int, vehicle: Any, lost: tuple[int, ...], physics_dt: float, substeps: int, min_time: float, repeats: int, pool: int, seed: int) -> list[float]:
    ref = Reference(vehicle, lost=lost, physics_dt=physics_dt)
    x0 = ref.hover_state(n, height=10.0)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (pool, n, 4))
    state = {"x": x0, "i": 0}

    def run(k: int) -> None:
        x, i = state["x"], state["i"]
        for _ in range(k):
            x = ref.step(x, actions[i], substeps)
            i += 1
            if i == pool:
                # Restart from hover so random actions never drive the states somewhere odd.
                i, x = 0, x0
        state["x"], state["i"] = x, i

    return [r * n for r in timed(run, min_time, repeats)]


def bench_single(env_id: str, kwargs: dict[str, Any], min_time: float, repeats: int, pool: int, seed: int) -> list[float]:
    env = gym.make(env_id, **kwargs)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (pool, 4)).astype(np.float32)
    state = {"i": 0}

    def run(k: int) -> None:
        i = state["i"]
        step, reset = env.step, env.reset
        for _ in range(k):
            _, _, term, trunc, _ = step(actions[i])
            if term or trunc:
                reset()
            i += 1
            if i == pool:
                i = 0
        state["i"] = i

    rates = timed(run, min_time, repeats)
    env.close()
    return rates


def fmt(x: float) -> str:
    return f"{x:,.0f}" if x >= 100 else f"{x:.3g}"


def build_parser(prog: str | None = None, default_out: str | None = None) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=prog, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env-id", default="propfail/LoseOne-v0")
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024, 4096], help="batch sizes N")
    ap.add_argument("--repeats", type=int, default=5, help="repeats per measurement (median reported)")
    ap.add_argument("--min-time", type=float, default=1.0, help="minimum seconds per repeat")
    ap.add_argument("--control-hz", type=float, default=100.0)
    ap.add_argument("--physics-dt", type=float, default=0.001, help="RK4 step (s)")
    ap.add_argument("--pool", type=int, default=64, help="distinct pre-generated action batches, cycled")
    ap.add_argument("--no-numpy", action="store_true", help="skip the numpy reference")
    ap.add_argument("--no-single", action="store_true", help="skip the single env")
    ap.add_argument("--seed", type=int, default=0)
    where = f"default: {default_out}, relative to the current folder" if default_out else "default: none written"
    ap.add_argument("--out", "--json", dest="json", metavar="PATH", default=default_out,
                    help=f"also write the results as JSON to PATH ({where})")
    ap.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    return ap


def main(argv: list[str] | None = None, prog: str | None = None, default_out: str | None = None) -> int:
    """Runs the benchmark; `prog` names the command in `--help` and in the JSON's `command`
    (default `python <script>`), `default_out` is the JSON written without `--out`."""
    ap = build_parser(prog, default_out)
    args = ap.parse_args(argv)
    if args.repeats < 1 or args.min_time <= 0 or args.pool < 1 or any(n < 1 for n in args.sizes):
        ap.error("--repeats, --pool and --sizes must be >= 1, --min-time > 0")

    kwargs = {"control_hz": args.control_hz, "physics_dt": args.physics_dt}
    info = machine_info()
    print("machine: " + ", ".join(f"{k}={v}" for k, v in info.items()), flush=True)
    print(f"env {args.env_id}, control {args.control_hz:g} Hz, physics {args.physics_dt * 1e3:g} ms, "
          f"{args.repeats} repeats x >= {args.min_time:g} s, medians\n", flush=True)

    rows = []
    bar = progress_bar("bench", False if args.quiet else None, unit="measurement",
                       total=len(args.sizes) * (1 + (not args.no_numpy)) + (not args.no_single))
    for n in args.sizes:
        bar.set_description(f"N={n} rust")
        vec = bench_vector(args.env_id, n, kwargs, args.min_time, args.repeats, args.pool, args.seed)
        sub = vec["substeps"]
        row: dict[str, Any] = {"N": n, "substeps": sub, "rust_steps_per_s": vec["steps_per_s"]}
        rust = statistics.median(vec["steps_per_s"])
        row["rust_median"] = rust
        row["rust_substeps_per_s"] = rust * sub
        bar.update(1)
        if not args.no_numpy:
            bar.set_description(f"N={n} numpy")
            np_rates = bench_numpy(n, vec["vehicle"], vec["lost"], vec["physics_dt"], sub, args.min_time, args.repeats, args.pool, args.seed)
            row["numpy_steps_per_s"] = np_rates
            row["numpy_median"] = statistics.median(np_rates)
            row["numpy_substeps_per_s"] = row["numpy_median"] * sub
            row["ratio"] = rust / row["numpy_median"]
            bar.update(1)
        rows.append(row)
        line = f"  N={n:<5d} rust {fmt(rust)} steps/s ({fmt(rust * sub)} substeps/s)"
        if "ratio" in row:
            line += f", numpy {fmt(row['numpy_median'])} steps/s, ratio {row['ratio']:.1f}x"
        bar.write(line)

    single = None
    if not args.no_single:
        bar.set_description("single env")
        rates = bench_single(args.env_id, kwargs, args.min_time, args.repeats, args.pool, args.seed)
        single = {"steps_per_s": rates, "median": statistics.median(rates)}
        bar.update(1)
    bar.close()

    head = f"| {'N':>5} | {'rust env steps/s':>17} | {'rust substeps/s':>16} | {'numpy steps/s':>14} | {'numpy substeps/s':>16} | {'rust/numpy':>10} |"
    print("\n" + head)
    print("|" + "|".join("-" * len(c) for c in head.split("|")[1:-1]) + "|")
    for r in rows:
        nm = fmt(r["numpy_median"]) if "numpy_median" in r else "-"
        ns = fmt(r["numpy_substeps_per_s"]) if "numpy_substeps_per_s" in r else "-"
        ra = f"{r['ratio']:.1f}x" if "ratio" in r else "-"
        print(f"| {r['N']:>5} | {fmt(r['rust_median']):>17} | {fmt(r['rust_substeps_per_s']):>16} | {nm:>14} | {ns:>16} | {ra:>10} |")
    if single is not None:
        print(f"\nsingle env (gymnasium.make, default wrappers): {fmt(single['median'])} steps/s")

    by_n = {r["N"]: r for r in rows}
    print("\nissue 2 targets (2-core reference machine; informational):")
    if 4096 in by_n:
        r = by_n[4096]
        print(f"  N=4096 env steps/s >= {TARGETS['steps_4096']:,}: {fmt(r['rust_median'])}")
        if "ratio" in r:
            print(f"  N=4096 rust/numpy >= {TARGETS['ratio_4096']:g}x: {r['ratio']:.1f}x")
    if 1 in by_n and "ratio" in by_n[1]:
        print(f"  N=1 rust/numpy >= {TARGETS['ratio_1']:g}x: {by_n[1]['ratio']:.1f}x")
    if single is not None:
        print(f"  single env >= {TARGETS['single']:,} steps/s: {fmt(single['median'])}")

    if args.json:
        out = {"machine": info, "env_id": args.env_id, "control_hz": args.control_hz, "physics_dt": args.physics_dt,
               "repeats": args.repeats, "min_time": args.min_time, "command": " ".join([prog or f"python {os.path.relpath(sys.argv[0])}", *(sys.argv[1:] if argv is None else argv)]),
               "vector": rows, "single": single, "targets": TARGETS}
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2, default=str)
        print(f"\nwrote {os.path.abspath(args.json)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
