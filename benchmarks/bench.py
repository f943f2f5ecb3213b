"""Throughput of the environments against a plain-numpy batched RK4 of the same model.

Measures, in one run:

- env steps/s through ``gymnasium.make_vec(id, num_envs=N)`` (the native Rust batch) with random
  actions, at each N of ``--sizes``, and the physics substeps/s this implies (steps x substeps);
- the numpy reference (`benchmarks/reference.py`, physics only: no observation, reward or
  termination) stepping N states with the same control period and physics step, same N;
- a plain numba RK4 of the same 17-value state (f64, ``parallel=True``, no fastmath, physics
  only), same N, if numba is installed (``pip install numba``; skipped otherwise);
- the single env through ``gymnasium.make`` (with its default wrappers) steps/s, and an empty
  env with the same spaces and the same wrappers (its step returns a constant observation), so
  the ratio shows the per-step overhead of the env itself.

Actions are pre-generated (not timed). The contenders of one N (rust, numpy, numba), and the
single and empty env, take turns: ``--repeats`` rounds, one block of at least ``--min-time``
seconds (whole calls) each per round, so that a slow phase of a shared machine (its speed swings
by tens of percent from one minute to the next) falls on every contender alike. The table shows
each contender's median and the ratios, each the median of its round-by-round ratios. The ratios
are the point: absolute numbers depend on the machine and its load (the machine info is printed
with the results). Run it with ``OPENBLAS_NUM_THREADS=1`` (`make bench` and
`benchmarks/throughput.py` set it): idle OpenBLAS threads spin beside rayon's.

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
import warnings
from typing import Any, Callable

import gymnasium as gym
import numpy as np

import propfail  # noqa: F401  (registers the ids)
from propfail import _arguments as arguments
from propfail._progress import progress_bar
from propfail._version import __version__
from policy_speed import bench_policies
from reference import Reference

__all__ = ["TARGETS", "Case", "machine_info", "timed", "take_turns", "round_ratio", "vector_case", "numpy_case",
           "numba_case", "single_case", "empty_case", "bench_vector", "bench_numpy", "bench_numba", "bench_single",
           "bench_empty", "build_parser", "check_args", "main"]

# The throughput targets (this project's 2-core reference machine); printed for comparison only.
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
        "propfail": __version__,
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE", "(not set)"),
        "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "(not set)"),
        "RAYON_NUM_THREADS": os.environ.get("RAYON_NUM_THREADS", "(not set)"),
        "platform": platform.platform(),
    }


class Case:
    """One measured loop: `run(k)` makes k calls of `per_call` items (env steps) each; `block`
    times one repeat of at least `min_time` seconds (whole calls, in doubling chunks) and keeps
    its rate (items/s) in `rates`."""

    def __init__(self, run: Callable[[int], None], per_call: int = 1, close: Callable[[], None] | None = None):
        if not callable(run):
            raise TypeError(f"run: expected a callable run(k), got {type(run).__name__}")
        if isinstance(per_call, bool) or not isinstance(per_call, (int, np.integer)) or per_call < 1:
            raise ValueError(f"per_call: expected an int >= 1 (items per call), got {per_call!r}")
        self.run, self.per_call, self._close = run, int(per_call), close
        self.rates: list[float] = []

    def block(self, min_time: float) -> None:
        calls, elapsed, chunk = 0, 0.0, 1
        t0 = time.perf_counter()
        while elapsed < min_time:
            self.run(chunk)
            calls += chunk
            elapsed = time.perf_counter() - t0
            chunk = min(chunk * 2, 4096)
        self.rates.append(self.per_call * calls / elapsed)

    def close(self) -> None:
        if self._close is not None:
            self._close()


def take_turns(cases: list[Case], min_time: float, repeats: int, warmup_calls: int = 2) -> None:
    """Times `cases` in turns: after a warm-up of each, `repeats` rounds of one block each, so
    that the machine's drift falls on all of them alike (compare them round by round)."""
    if not (isinstance(min_time, (int, float)) and not isinstance(min_time, bool) and 0 < min_time < float("inf")):
        raise ValueError(f"min_time: expected a finite number of seconds > 0, got {min_time!r}")
    for name, value, low in (("repeats", repeats, 1), ("warmup_calls", warmup_calls, 0)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise ValueError(f"{name}: expected an int >= {low}, got {value!r}")
    for case in cases:
        case.run(warmup_calls)
    for _ in range(repeats):
        for case in cases:
            case.block(min_time)


def timed(run_calls: Callable[[int], None], min_time: float, repeats: int, warmup_calls: int = 2) -> list[float]:
    """Calls/s of `run_calls(k)` (k calls), `repeats` times; each repeat at least `min_time` s."""
    case = Case(run_calls)
    take_turns([case], min_time, repeats, warmup_calls)
    return case.rates


def round_ratio(a: Case, b: Case) -> float:
    """The median of `a`'s rate over `b`'s, round by round (cases timed by `take_turns`)."""
    if not a.rates or len(a.rates) != len(b.rates):
        raise ValueError(f"rates: expected cases timed in the same rounds, got {len(a.rates)} and {len(b.rates)} blocks")
    return statistics.median(x / y for x, y in zip(a.rates, b.rates))


def vector_case(env_id: str, n: int, kwargs: dict[str, Any], pool: int, seed: int) -> tuple[Case, dict[str, Any]]:
    """`gymnasium.make_vec(env_id, n)` under a pool of seeded random actions (items: env steps),
    and what the other contenders need of its task (substeps, physics step, lost set, vehicle)."""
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
    meta = {"substeps": substeps, "physics_dt": cfg.physics_dt, "control_hz": cfg.control_hz, "lost": cfg.lost, "vehicle": cfg.vehicle}
    return Case(run, n, env.close), meta


def bench_vector(env_id: str, n: int, kwargs: dict[str, Any], min_time: float, repeats: int, pool: int, seed: int) -> dict[str, Any]:
    """`vector_case` timed alone: its env steps/s and its task."""
    case, meta = vector_case(env_id, n, kwargs, pool, seed)
    return {"steps_per_s": _alone(case, min_time, repeats), **meta}


def numpy_case(n: int, vehicle: Any, lost: tuple[int, ...], physics_dt: float, substeps: int, pool: int, seed: int) -> Case:
    """The numpy reference stepping n states (physics only; items: env steps)."""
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

    return Case(run, n)


def bench_numpy(n: int, vehicle: Any, lost: tuple[int, ...], physics_dt: float, substeps: int, min_time: float, repeats: int, pool: int, seed: int) -> list[float]:
    return _alone(numpy_case(n, vehicle, lost, physics_dt, substeps, pool, seed), min_time, repeats)


_NUMBA_KERNEL: Any = None


def _numba_kernel() -> Any:
    """The numba RK4 (compiled once per process), or None without numba."""
    global _NUMBA_KERNEL
    if _NUMBA_KERNEL is not None:
        return _NUMBA_KERNEL
    try:
        import numba
    except ImportError:
        return None

    njit = numba.njit(cache=False, fastmath=False)

    @njit
    def deriv(x, cmd, c, d):  # pragma: no cover - compiled
        # c: mass, arm, kappa_f, kappa_tau, gamma, gravity, ixx_t, iyy_t, izz_t, izz_p,
        #    ixx_b, iyy_b, izz_b, inv_sigma
        qw, qx, qy, qz = x[6], x[7], x[8], x[9]
        wp, wq, wr = x[10], x[11], x[12]
        f1 = c[2] * x[13] * x[13]
        f2 = c[2] * x[14] * x[14]
        f3 = c[2] * x[15] * x[15]
        f4 = c[2] * x[16] * x[16]
        a = (f1 + f2 + f3 + f4) / c[0]
        d[0] = x[3]
        d[1] = x[4]
        d[2] = x[5]
        d[3] = 2.0 * (qx * qz + qw * qy) * a
        d[4] = 2.0 * (qy * qz - qw * qx) * a
        d[5] = (1.0 - 2.0 * (qx * qx + qy * qy)) * a - c[5]
        d[6] = 0.5 * (-qx * wp - qy * wq - qz * wr)
        d[7] = 0.5 * (qw * wp + qy * wr - qz * wq)
        d[8] = 0.5 * (qw * wq + qz * wp - qx * wr)
        d[9] = 0.5 * (qw * wr + qx * wq - qy * wp)
        hx = c[6] * wp
        hy = c[7] * wq
        hz = c[8] * wr + c[9] * (x[13] + x[14] + x[15] + x[16])
        d[10] = ((f2 - f4) * c[1] - (wq * hz - wr * hy)) / c[10]
        d[11] = ((f3 - f1) * c[1] - (wr * hx - wp * hz)) / c[11]
        d[12] = (c[3] * (f1 - f2 + f3 - f4) - c[4] * wr - (wp * hy - wq * hx)) / c[12]
        for i in range(4):
            d[13 + i] = (cmd[i] - x[13 + i]) * c[13]

    @numba.njit(parallel=True, fastmath=False)
    def step(X, cmd, c, dt, substeps):  # pragma: no cover - compiled
        n = X.shape[0]
        for j in numba.prange(n):
            x = X[j].copy()
            k1 = np.empty(17)
            k2 = np.empty(17)
            k3 = np.empty(17)
            k4 = np.empty(17)
            y = np.empty(17)
            for _ in range(substeps):
                deriv(x, cmd[j], c, k1)
                for i in range(17):
                    y[i] = x[i] + 0.5 * dt * k1[i]
                deriv(y, cmd[j], c, k2)
                for i in range(17):
                    y[i] = x[i] + 0.5 * dt * k2[i]
                deriv(y, cmd[j], c, k3)
                for i in range(17):
                    y[i] = x[i] + dt * k3[i]
                deriv(y, cmd[j], c, k4)
                for i in range(17):
                    x[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
                nq = np.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9])
                if nq > 0.0 and np.isfinite(nq):
                    for i in range(6, 10):
                        x[i] /= nq
            X[j] = x

    _NUMBA_KERNEL = step
    return step


def numba_case(n: int, vehicle: Any, lost: tuple[int, ...], physics_dt: float, substeps: int, pool: int, seed: int) -> Case | None:
    """A plain numba RK4 of the same model and 17-value state (f64, ``parallel=True`` over the
    N vehicles, no fastmath, physics only: no observation, reward or termination; speed
    commands are computed before timing; items: env steps). None when numba is not installed."""
    step = _numba_kernel()
    if step is None:
        return None
    ref = Reference(vehicle, lost=lost, physics_dt=physics_dt)
    p = ref.params
    inv_sigma = 1.0 / p.sigma_mot if p.sigma_mot > 0 else 0.0
    c = np.array([p.mass, p.arm_length, p.kappa_f, p.kappa_tau, p.gamma, p.gravity, p.ixx_t, p.iyy_t, p.izz_t,
                  p.izz_p, p.ixx_b, p.iyy_b, p.izz_b, inv_sigma], dtype=np.float64)
    x0 = ref.hover_state(n, height=10.0)
    rng = np.random.default_rng(seed)
    cmds = [np.ascontiguousarray(ref.speed_commands(rng.uniform(-1, 1, (n, 4)))) for _ in range(pool)]
    state = {"x": x0.copy(), "i": 0}
    step(state["x"], cmds[0], c, physics_dt, 1)  # compile outside the timing

    def run(k: int) -> None:
        x, i = state["x"], state["i"]
        for _ in range(k):
            step(x, cmds[i], c, physics_dt, substeps)
            i += 1
            if i == pool:
                i = 0
                x[:] = x0
        state["i"] = i

    return Case(run, n)


def bench_numba(n: int, vehicle: Any, lost: tuple[int, ...], physics_dt: float, substeps: int, min_time: float, repeats: int, pool: int, seed: int) -> list[float] | None:
    case = numba_case(n, vehicle, lost, physics_dt, substeps, pool, seed)
    return None if case is None else _alone(case, min_time, repeats)


class _EmptyEnv(gym.Env):
    """The spaces of a propfail env and nothing else: step returns a constant observation."""

    def __init__(self, observation_space: Any = None, action_space: Any = None):
        self.observation_space = observation_space
        self.action_space = action_space
        self._obs = np.zeros(observation_space.shape, dtype=observation_space.dtype)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        return self._obs, {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        return self._obs, 0.0, False, False, {}


def empty_case(env_id: str, kwargs: dict[str, Any], pool: int, seed: int) -> Case:
    """An empty env with `env_id`'s spaces through ``gymnasium.make``, registered with the same
    wrapper settings as `env_id` (its order enforcing and env checker on or off alike), stepped as
    `single_case` steps the env."""
    probe = gym.make(env_id, **kwargs)
    spec = gym.spec(env_id)
    spaces = {"observation_space": probe.observation_space, "action_space": probe.action_space}
    probe.close()
    name = f"propfail-bench/Empty-{int(spec.order_enforce)}{int(spec.disable_env_checker)}-v0"
    if name not in gym.registry:
        gym.register(name, entry_point=_EmptyEnv, order_enforce=spec.order_enforce, disable_env_checker=spec.disable_env_checker)
    env = gym.make(name, **spaces)
    # Its one constant observation is what makes it the cheapest env possible, and the one thing
    # the env checker warns about (on its first steps): those steps run here, the warning muted.
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*share an object.*")
        env.reset(seed=seed)
        for _ in range(3):
            env.step(env.action_space.sample())
    return _step_case(env, pool, seed)


def single_case(env_id: str, kwargs: dict[str, Any], pool: int, seed: int) -> Case:
    """The single env through ``gymnasium.make`` (items: steps)."""
    return _step_case(gym.make(env_id, **kwargs), pool, seed)


def bench_empty(env_id: str, kwargs: dict[str, Any], min_time: float, repeats: int, pool: int, seed: int) -> list[float]:
    return _alone(empty_case(env_id, kwargs, pool, seed), min_time, repeats)


def bench_single(env_id: str, kwargs: dict[str, Any], min_time: float, repeats: int, pool: int, seed: int) -> list[float]:
    return _alone(single_case(env_id, kwargs, pool, seed), min_time, repeats)


def _alone(case: Case, min_time: float, repeats: int) -> list[float]:
    """`case` timed on its own (the `bench_*` functions), then closed: its rates."""
    take_turns([case], min_time, repeats)
    case.close()
    return case.rates


def _step_case(env: Any, pool: int, seed: int) -> Case:
    """`env` under a pool of seeded random actions (resetting as episodes end); the one loop
    behind `single_case` and `empty_case`, so the two rates compare like for like."""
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

    return Case(run, 1, env.close)


def fmt(x: float) -> str:
    return f"{x:,.0f}" if x >= 100 else f"{x:.3g}"


#: The largest action pool: --pool x the largest of --sizes pre-generated action rows (memory).
MAX_POOL_ROWS = 1 << 24


def build_parser(prog: str | None = None, default_out: str | None = None) -> argparse.ArgumentParser:
    ids = ", ".join(k for k in gym.registry if k.startswith("propfail/"))
    ap = arguments.OneLineParser(prog=prog, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="Exit status: 0 done, 2 a bad argument (checked before anything runs), 1 a failed run.")
    ap.add_argument("--env-id", default="propfail/LoseOne-v0", help=f"the task benchmarked (default: %(default)s): {ids}")
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024, 4096],
                    help=f"batch sizes N, each 1 to {arguments.MAX_NUM_ENVS:,} (default: %(default)s)")
    ap.add_argument("--repeats", type=int, default=5,
                    help="rounds, >= 1; each contender runs one block per round (median reported) (default: %(default)s)")
    ap.add_argument("--min-time", type=float, default=1.0, help="minimum seconds per block, > 0 (default: %(default)s)")
    ap.add_argument("--control-hz", type=float, default=100.0,
                    help="control rate of the env and the references (Hz; the env's checks apply) (default: %(default)s)")
    ap.add_argument("--physics-dt", type=float, default=0.001,
                    help="RK4 step (s), at most the control period (default: %(default)s)")
    ap.add_argument("--pool", type=int, default=64,
                    help=f"distinct pre-generated action batches, cycled; >= 1, and pool x the largest N at most "
                         f"{MAX_POOL_ROWS:,} (default: %(default)s)")
    ap.add_argument("--no-numpy", action="store_true", help="skip the numpy reference")
    ap.add_argument("--no-numba", action="store_true", help="skip the numba RK4 (skipped anyway without numba)")
    ap.add_argument("--no-single", action="store_true", help="skip the single env (and the empty env)")
    ap.add_argument("--policy-sizes", type=int, nargs="+", default=[1, 100], metavar="N",
                    help="batch sizes of the policy section, each in 1..4096 (default: %(default)s)")
    ap.add_argument("--no-policies", action="store_true", help="skip the policy section (each shipped policy's predict "
                    "beside the env step)")
    ap.add_argument("--seed", type=int, default=0,
                    help="seed of the envs (env i of N gets seed + i, below 2**63) and of the random actions (default: %(default)s)")
    where = f"default: {default_out}, relative to the current folder" if default_out else "default: none written"
    ap.add_argument("--out", "--json", dest="json", metavar="PATH", default=default_out,
                    help=f"also write the results as JSON to PATH, written once all is measured ({where})")
    ap.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    return ap


def check_args(args: argparse.Namespace) -> None:
    """Every flag against what it takes (a ValueError starting with the flag's name), the env's
    config built once; runs and writes nothing."""
    ids = [k for k in gym.registry if k.startswith("propfail/")]
    arguments.choice("--env-id", args.env_id, ids, "env id")
    for n in args.sizes:
        arguments.integer("--sizes", n, 1, arguments.MAX_NUM_ENVS)
    for n in args.policy_sizes:
        arguments.integer("--policy-sizes", n, 1, 4096)
    arguments.integer("--repeats", args.repeats, 1)
    arguments.number("--min-time", args.min_time, 0.0, low_open=True)
    arguments.integer("--pool", args.pool, 1)
    if args.pool * max(args.sizes) > MAX_POOL_ROWS:
        raise ValueError(f"--pool: {args.pool} x the largest --sizes {max(args.sizes)} is more than {MAX_POOL_ROWS:,} "
                         "pre-generated action rows")
    arguments.seed("--seed", args.seed, count=max(args.sizes))
    for flag, value in (("--control-hz", args.control_hz), ("--physics-dt", args.physics_dt)):
        arguments.number(flag, value, 0.0, low_open=True)
    try:
        arguments.env_kwargs("", gym.spec(args.env_id).kwargs, {"control_hz": args.control_hz, "physics_dt": args.physics_dt})
    except ValueError as e:  # (the env names the field: name the flag)
        msg = str(e).removeprefix(": ")
        flag = "--physics-dt" if msg.startswith("physics_dt") or "control_hz" not in msg else "--control-hz"
        raise ValueError(f"{flag}: {msg}") from None
    if args.json:
        arguments.output_path("--out", args.json, folder=False)


def main(argv: list[str] | None = None, prog: str | None = None, default_out: str | None = None) -> int:
    """Runs the benchmark; `prog` names the command in `--help` and in the JSON's `command`
    (default `python <script>`), `default_out` is the JSON written without `--out`. A bad
    argument exits 2 (one line) before anything runs."""
    ap = build_parser(prog, default_out)
    args = ap.parse_args(argv)
    try:
        check_args(args)
    except ValueError as e:
        ap.error(str(e))

    kwargs = {"control_hz": args.control_hz, "physics_dt": args.physics_dt}
    info = machine_info()
    print("machine: " + ", ".join(f"{k}={v}" for k, v in info.items()), flush=True)
    print(f"env {args.env_id}, control {args.control_hz:g} Hz, physics {args.physics_dt * 1e3:g} ms, "
          f"{args.repeats} rounds x >= {args.min_time:g} s, contenders in turns; medians, ratios round by round\n",
          flush=True)

    rows = []
    bar = progress_bar("bench", False if args.quiet else None, unit="measurement",
                       total=len(args.sizes) * (1 + (not args.no_numpy) + (not args.no_numba)) + 2 * (not args.no_single))
    for n in args.sizes:
        bar.set_description(f"N={n}")
        vec, task = vector_case(args.env_id, n, kwargs, args.pool, args.seed)
        sub = task["substeps"]
        others = (task["vehicle"], task["lost"], task["physics_dt"], sub, args.pool, args.seed)
        cases = {"rust": vec}
        if not args.no_numpy:
            cases["numpy"] = numpy_case(n, *others)
        if not args.no_numba:
            nb = numba_case(n, *others)
            if nb is not None:
                cases["numba"] = nb
        take_turns(list(cases.values()), args.min_time, args.repeats)
        vec.close()
        bar.update(1 + (not args.no_numpy) + (not args.no_numba))
        rust = statistics.median(vec.rates)
        row: dict[str, Any] = {"N": n, "substeps": sub, "rust_steps_per_s": vec.rates, "rust_median": rust,
                               "rust_substeps_per_s": rust * sub}
        for name, key in (("numpy", "ratio"), ("numba", "ratio_numba")):
            if name in cases:
                rates = cases[name].rates
                row[f"{name}_steps_per_s"] = rates
                row[f"{name}_median"] = statistics.median(rates)
                row[f"{name}_substeps_per_s"] = row[f"{name}_median"] * sub
                row[key] = round_ratio(vec, cases[name])
        rows.append(row)
        line = f"  N={n:<5d} rust {fmt(rust)} steps/s ({fmt(rust * sub)} substeps/s)"
        if "ratio" in row:
            line += f", numpy {fmt(row['numpy_median'])} steps/s, ratio {row['ratio']:.1f}x"
        if "ratio_numba" in row:
            line += f", numba {fmt(row['numba_median'])} steps/s, ratio {row['ratio_numba']:.2f}x"
        bar.write(line)

    single = None
    if not args.no_single:
        bar.set_description("single and empty env")
        one, empty = single_case(args.env_id, kwargs, args.pool, args.seed), empty_case(args.env_id, kwargs, args.pool, args.seed)
        take_turns([one, empty], args.min_time, args.repeats)
        one.close()
        empty.close()
        single = {"steps_per_s": one.rates, "median": statistics.median(one.rates), "empty_steps_per_s": empty.rates,
                  "empty_median": statistics.median(empty.rates), "ratio_empty": round_ratio(one, empty)}
        bar.update(2)
    bar.close()

    head = (f"| {'N':>5} | {'rust env steps/s':>17} | {'rust substeps/s':>16} | {'numpy steps/s':>14} | {'numpy substeps/s':>16} "
            f"| {'rust/numpy':>10} | {'numba substeps/s':>16} | {'rust/numba':>10} |")
    print("\n" + head)
    print("|" + "|".join("-" * len(c) for c in head.split("|")[1:-1]) + "|")
    for r in rows:
        nm = fmt(r["numpy_median"]) if "numpy_median" in r else "-"
        ns = fmt(r["numpy_substeps_per_s"]) if "numpy_substeps_per_s" in r else "-"
        ra = f"{r['ratio']:.1f}x" if "ratio" in r else "-"
        bs = fmt(r["numba_substeps_per_s"]) if "numba_substeps_per_s" in r else "-"
        rb = f"{r['ratio_numba']:.2f}x" if "ratio_numba" in r else "-"
        print(f"| {r['N']:>5} | {fmt(r['rust_median']):>17} | {fmt(r['rust_substeps_per_s']):>16} | {nm:>14} | {ns:>16} | {ra:>10} | {bs:>16} | {rb:>10} |")
    if single is not None:
        print(f"\nsingle env (gymnasium.make, default wrappers): {fmt(single['median'])} steps/s; "
              f"empty env, same wrappers: {fmt(single['empty_median'])} steps/s; ratio {100 * single['ratio_empty']:.0f} %")

    by_n = {r["N"]: r for r in rows}
    print("\nthroughput targets (2-core reference machine; informational):")
    if 4096 in by_n:
        r = by_n[4096]
        print(f"  N=4096 env steps/s >= {TARGETS['steps_4096']:,}: {fmt(r['rust_median'])}")
        if "ratio" in r:
            print(f"  N=4096 rust/numpy >= {TARGETS['ratio_4096']:g}x: {r['ratio']:.1f}x")
    if 1 in by_n and "ratio" in by_n[1]:
        print(f"  N=1 rust/numpy >= {TARGETS['ratio_1']:g}x: {by_n[1]['ratio']:.1f}x")
    if single is not None:
        print(f"  single env >= {TARGETS['single']:,} steps/s: {fmt(single['median'])}")

    policies = None
    if not args.no_policies:
        print("\nshipped policies: predict beside the env step of the same batch (us per call, in turns):", flush=True)
        policies = bench_policies(args.policy_sizes, args.pool, args.seed, take_turns, Case, args.min_time, args.repeats)

    if args.json:
        out = {"machine": info, "env_id": args.env_id, "control_hz": args.control_hz, "physics_dt": args.physics_dt,
               "repeats": args.repeats, "min_time": args.min_time, "command": " ".join([prog or f"python {os.path.relpath(sys.argv[0])}", *(sys.argv[1:] if argv is None else argv)]),
               "vector": rows, "single": single, "policies": policies, "targets": TARGETS}
        with arguments.staged_file(args.json) as tmp, open(tmp, "w") as f:  # (moved into place once written)
            json.dump(out, f, indent=2, default=str)
        print(f"\nwrote {os.path.abspath(args.json)}")
    return 0


if __name__ == "__main__":
    sys.exit(arguments.guarded(main, f"python {os.path.relpath(sys.argv[0])}"))
