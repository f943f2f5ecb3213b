"""The fuzz worker: a long-lived process that builds propfail objects from plain case
descriptions (made by hypothesis in the test process) and checks the properties on them.

Run as a script by `_fuzz_harness.Worker`. Protocol on a private pipe (fd 1 is redirected to
stderr so that nothing the product prints can corrupt it): the parent writes a 4-byte length
and a pickled case; the worker answers with a 4-byte length and a pickled result
``{"violations": [str, ...], "calls": int}``. A hang or a crash of the product is seen by the
parent (watchdog timeout / EOF), not here.

Properties checked per case:

(a) every call either succeeds with finite outputs (observations inside the observation space,
    rewards finite, termination reasons in `propfail.REASONS`, actions in [-1, 1]) or raises
    TypeError / ValueError (a subclass included) whose message names the argument; a value
    of the wrong type must raise TypeError, a wrong value of the right type ValueError;
(b) twin oracle: two objects built alike get the same valid calls; a call rejected on one
    leaves it bit-identical (`batch.states()`, `batch.time()`, the policy's actions from then
    on) to the untouched twin;
(c) determinism: the twins' outputs are bit-identical throughout; pickle / copy / deepcopy
    give an object that continues bit-identically and independently.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import math
import os
import pickle
import re
import struct
import sys
import threading
import traceback
import warnings
from typing import Any

import numpy as np

# Tags of generated values: what the product must do with them.
VALID = "valid"   # may be rejected (combinations), then with ValueError
TYPE = "type"     # must raise TypeError
VALUE = "value"   # must raise ValueError
ERROR = "error"   # must raise TypeError or ValueError
MAYBE = "maybe"   # accepted, or TypeError / ValueError

ALLOWED = (TypeError, ValueError)


class Case:
    """Collects the violations of one case."""

    def __init__(self) -> None:
        self.violations: list[str] = []
        self.calls = 0
        self._digest = hashlib.sha256()

    def record(self, out: Any) -> None:
        """Feeds an output into the case's digest (the same case in another process must give
        the same digest: determinism across processes)."""
        if isinstance(out, (tuple, list)):
            for x in out:
                self.record(x)
        elif isinstance(out, dict):
            for k in sorted(out, key=str):
                self._digest.update(str(k).encode())
                self.record(out[k])
        elif isinstance(out, np.ndarray) and out.dtype != object:
            self._digest.update(np.ascontiguousarray(out).tobytes())
        elif isinstance(out, np.ndarray):
            self.record(list(out.ravel()))
        else:
            self._digest.update(repr(out).encode())

    @property
    def digest(self) -> str:
        return self._digest.hexdigest()

    def fail(self, msg: str) -> None:
        self.violations.append(msg)


def _short(x: Any, n: int = 300) -> str:
    s = repr(x)
    return s if len(s) <= n else s[:n] + "..."


def _exc(e: BaseException) -> str:
    return f"{type(e).__module__}.{type(e).__name__}: {_short(str(e), 400)}"


def check_error(case: Case, what: str, e: BaseException, tag: str, names: tuple[str, ...] = (),
                allowed: tuple[type, ...] = ALLOWED, others: tuple[str, ...] = ()) -> None:
    """A call raised `e`: is that the right kind of error, naming one of `names`?

    `names`: the arguments generated bad; `others`: every other argument the case changed from
    its default (an error may be about one of those first). The class must match the tag when
    the message is about the bad argument (or nothing else was changed); the message must name
    one of `names` + `others`."""
    if not isinstance(e, allowed):
        case.fail(f"{what}: raised {_exc(e)} (only {'/'.join(t.__name__ for t in allowed)} allowed)")
        return
    msg = str(e)
    about_bad = not others or any(n in msg for n in names)
    if tag == TYPE and about_bad and not isinstance(e, TypeError) and isinstance(e, ValueError):
        case.fail(f"{what}: a value of the wrong type raised ValueError, expected TypeError: {_exc(e)}")
    if tag == VALUE and about_bad and isinstance(e, TypeError) and not isinstance(e, ValueError):
        case.fail(f"{what}: a value of the right type raised TypeError, expected ValueError: {_exc(e)}")
    if tag == VALID and isinstance(e, TypeError) and not isinstance(e, ValueError):
        case.fail(f"{what}: values of the right types raised TypeError, expected ValueError: {_exc(e)}")
    if names and tag in (TYPE, VALUE, ERROR):
        if not any(n in msg for n in names + tuple(others)):
            case.fail(f"{what}: the message does not name {' or '.join(names)}: {_exc(e)}")


def expect_raised(case: Case, what: str, tag: str) -> None:
    """A call that must have raised succeeded."""
    if tag in (TYPE, VALUE, ERROR):
        case.fail(f"{what}: accepted silently (must raise {'TypeError' if tag == TYPE else 'ValueError' if tag == VALUE else 'TypeError/ValueError'})")


def same_bytes(a: Any, b: Any) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


# ----------------------------------------------------------------------------- builders


def build_value(desc: Any) -> Any:
    """Plain data -> value; ("__vehicle__", dict) -> propfail.Vehicle, ("__mode__", name) ->
    AutoresetMode, ("__solution__", vdict, lost, rho) -> PeriodicSolution."""
    import propfail

    if isinstance(desc, tuple) and desc and isinstance(desc[0], str) and desc[0].startswith("__"):
        kind = desc[0]
        if kind == "__vehicle__":
            return propfail.Vehicle(**{k: build_value(v) for k, v in desc[1].items()})
        if kind == "__mode__":
            from gymnasium.vector import AutoresetMode

            return AutoresetMode[desc[1]]
        if kind == "__solution__":
            from propfail import analysis as an

            return an.periodic_solution(propfail.Vehicle(**desc[1]), desc[2], desc[3])
        if kind == "__array__":
            return np.asarray(desc[1], dtype=desc[2]) if desc[2] != "none" else np.asarray(desc[1])
    if isinstance(desc, dict):
        return {k: build_value(v) for k, v in desc.items()}
    if isinstance(desc, list):
        return [build_value(v) for v in desc]
    if isinstance(desc, tuple):
        return tuple(build_value(v) for v in desc)
    return desc


def make_env(spec: dict[str, Any]):
    """Single or vector env from a case's env spec."""
    import gymnasium as gym

    from propfail.envs import QuadrocopterEnv, QuadrocopterVectorEnv

    kwargs = build_value(spec["kwargs"])
    if spec["vector"]:
        extra = build_value(spec.get("vector_kwargs", {}))
        if spec.get("via_gym"):
            return gym.make_vec(spec["env_id"], num_envs=build_value(spec["num_envs"]), vectorization_mode="vector_entry_point",
                                **extra, **kwargs)
        return QuadrocopterVectorEnv(build_value(spec["num_envs"]), **extra, **kwargs)
    render = build_value(spec.get("render_kwargs", {}))
    if spec.get("via_gym"):
        return gym.make(spec["env_id"], **render, **kwargs)
    return QuadrocopterEnv(**render, **kwargs)


def raw(env):
    return getattr(env, "unwrapped", env)


def env_state_bytes(env) -> bytes:
    """The env's pickled state without its spaces (each gymnasium space seeds its own sampling
    RNG from the OS when first used; that is not the simulation's state)."""
    state = raw(env).__getstate__()
    return pickle.dumps({k: v for k, v in state.items() if not k.endswith("_space")})


def snapshot(env) -> tuple[bytes, bytes]:
    b = raw(env).batch
    return np.asarray(b.states()).tobytes(), np.asarray(b.time()).tobytes()


def valid_actions(env, k: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    n = raw(env).num_envs if is_vector(env) else None
    shape = (4,) if n is None else (n, 4)
    return [rng.uniform(-1.0, 1.0, shape).astype(np.float32) for _ in range(k)]


def is_vector(env) -> bool:
    from gymnasium.vector import VectorEnv

    return isinstance(raw(env), VectorEnv) or isinstance(env, VectorEnv)


# ----------------------------------------------------------------------------- output checks


def check_obs(case: Case, what: str, env, obs: Any) -> None:
    u = raw(env)
    obs = np.asarray(obs)
    if obs.dtype != np.float32:
        case.fail(f"{what}: observation dtype {obs.dtype}, expected float32")
    if not np.isfinite(obs).all():
        case.fail(f"{what}: non-finite observation {_short(obs)}")
        return
    space = u.observation_space
    if obs.shape != space.shape:
        case.fail(f"{what}: observation shape {obs.shape}, expected {space.shape}")
    elif not space.contains(obs.astype(np.float32)):
        lo, hi = space.low, space.high
        bad = np.argwhere((obs < lo) | (obs > hi))
        case.fail(f"{what}: observation outside observation_space at {bad[:4].tolist()}: {obs[tuple(bad[0])]!r}")


def check_step(case: Case, what: str, env, out: Any) -> None:
    import propfail

    obs, reward, terminated, truncated, info = out
    check_obs(case, what, env, obs)
    if not np.isfinite(np.asarray(reward, dtype=np.float64)).all():
        case.fail(f"{what}: non-finite reward {_short(reward)}")
    if is_vector(env):
        if "termination" in info:
            codes = np.asarray(info["termination"])[np.asarray(info["_termination"], dtype=bool)]
            if not all(0 < int(c) < len(propfail.REASONS) for c in codes):
                case.fail(f"{what}: termination codes {codes.tolist()} not in REASONS")
    else:
        if terminated and info.get("termination") not in propfail.REASONS[1:]:
            case.fail(f"{what}: terminated with reason {info.get('termination')!r}, not in REASONS")
        if not isinstance(reward, float):
            case.fail(f"{what}: reward of type {type(reward).__name__}, expected float")


def outputs_equal(a: Any, b: Any) -> bool:
    """Bit-identical step/reset outputs (infos compared key by key)."""
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(outputs_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(outputs_equal(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray) and a.dtype == object:
        return isinstance(b, np.ndarray) and a.shape == b.shape and all(outputs_equal(x, y) for x, y in zip(a.ravel(), b.ravel()))
    if a is None or b is None:
        return a is b
    if isinstance(a, str) or isinstance(b, str):
        return a == b
    return same_bytes(a, b)


# ----------------------------------------------------------------------------- env cases


def _names_for(op: str, spec: dict[str, Any]) -> tuple[str, ...]:
    return {"step": ("action",), "reset": ("seed", "options", "reset_mask"), "set_setpoint": ("setpoint", "env_index"),
            "set_state": ("state", "env_index")}.get(op, ())


def absent(x: Any) -> bool:
    return isinstance(x, str) and x == "__absent__"


def apply_env_op(env, op: tuple) -> Any:
    name = op[0]
    if name == "step":
        return env.step(build_value(op[1]))
    if name == "reset":
        kw = {}
        if not absent(op[1]):
            kw["seed"] = build_value(op[1])
        if not absent(op[2]):
            kw["options"] = build_value(op[2])
        return env.reset(**kw)
    if name == "set_setpoint":
        return raw(env).batch.set_setpoint(build_value(op[1]), build_value(op[2]))
    if name == "set_state":
        state = op[1]
        if isinstance(state, tuple) and state and state[0] == "cur":  # the current state, one entry changed
            row = np.asarray(raw(env).batch.states())[0].copy()
            row[state[1] % len(row)] = state[2]
            state = row.tolist()
        return raw(env).batch.set_state(build_value(op[2]), build_value(state))
    raise AssertionError(f"unknown op {name}")


def _roundtrip(env, how: str):
    if how == "pickle":
        return pickle.loads(pickle.dumps(env))
    if how == "copy":
        # copy.copy of gymnasium's wrapper stack is shallow by gymnasium's design (the copy's
        # wrappers hold the same env); the env's own copy is a full one, and that is what counts.
        import gymnasium

        return copy.copy(env.unwrapped) if isinstance(env, gymnasium.Wrapper) else copy.copy(env)
    return copy.deepcopy(env)


def run_env(case: Case, c: dict[str, Any]) -> None:
    spec = c["env"]
    tag = spec.get("tag", VALID)
    names = tuple(spec.get("names", ()))
    what = f"construct {spec.get('label', '')}"
    try:
        a = make_env(spec)
    except BaseException as e:  # noqa: BLE001
        case.calls += 1
        check_error(case, what, e, tag, names, others=tuple(spec.get("others", ())))
        return
    case.calls += 1
    if tag in (TYPE, VALUE, ERROR):
        expect_raised(case, what, tag)
    try:
        b = make_env(spec)
    except BaseException as e:  # noqa: BLE001
        case.fail(f"construct the twin: raised {_exc(e)} where the first construction succeeded")
        return
    seed0 = c.get("seed0", 0)
    oa, ob = a.reset(seed=seed0), b.reset(seed=seed0)
    case.calls += 2
    check_obs(case, "first reset", a, oa[0])
    if not outputs_equal(oa, ob):
        case.fail(f"determinism: reset(seed={seed0}) of twins differ")
    closed = False
    for i, op in enumerate(c["ops"]):
        what = f"op {i} {_short(op, 200)}"
        name = op[0]
        if name in ("pickle", "copy", "deepcopy"):
            check_roundtrip(case, what, a, b, name, c.get("seed0", 0) + i)
            continue
        if name == "render":
            check_render(case, what, a, b)
            continue
        if name == "close":
            a.close()
            b.close()
            closed = True
            for j, after in enumerate((("step", None), ("reset", 0, "__absent__"))):
                call = ("step", valid_actions(a, 1, 0)[0]) if after[0] == "step" else after
                try:
                    apply_env_op(a, call)
                except BaseException as e:  # noqa: BLE001
                    if type(e).__name__ == "PanicException":
                        case.fail(f"{after[0]} after close: raised {_exc(e)}")
                    continue
                case.fail(f"{after[0]} after close: works silently (must raise)")
            break
        optag, body = op[-1], op[:-1]  # call ops end with their tag
        before = snapshot(a)
        case.calls += 1
        try:
            out = apply_env_op(a, body)
        except BaseException as e:  # noqa: BLE001
            check_error(case, what, e, optag, _names_for(name, spec))
            after = snapshot(a)
            if after != before:
                case.fail(f"{what}: rejected ({type(e).__name__}: {_short(str(e), 150)}) but changed the state (twin oracle)")
            if after != snapshot(b):
                case.fail(f"{what}: after the rejected call the env differs from its twin")
            else:
                # the whole env (RNG streams, episode counters, seeding flags) via its pickle
                try:
                    pa, pb = env_state_bytes(a), env_state_bytes(b)
                except BaseException:  # noqa: BLE001  (not picklable: its own finding)
                    pa = pb = None
                if pa != pb:
                    case.fail(f"{what}: rejected ({type(e).__name__}) but the env's pickled state (RNG, counters) "
                              "now differs from its twin's")
            continue
        if optag in (TYPE, VALUE, ERROR):
            expect_raised(case, what, optag)
        case.record(out)
        if name == "step":
            check_step(case, what, a, out)
        elif name == "reset":
            check_obs(case, what, a, out[0])
        try:
            out_b = apply_env_op(b, body)
        except BaseException as e:  # noqa: BLE001
            case.fail(f"{what}: succeeded on one twin, raised {_exc(e)} on the other (determinism)")
            return
        if not outputs_equal(out, out_b) or snapshot(a) != snapshot(b):
            case.fail(f"{what}: twins' outputs or states differ (determinism)")
            return
    if closed:
        return
    # both twins continue identically
    for k, act in enumerate(valid_actions(a, c.get("tail", 3), 12345)):
        try:
            oa, ob = a.step(act), b.step(act)
        except BaseException as e:  # noqa: BLE001
            case.fail(f"continue step {k}: raised {_exc(e)} on valid actions")
            return
        case.calls += 2
        case.record(oa)
        check_step(case, f"continue step {k}", a, oa)
        if not outputs_equal(oa, ob) or snapshot(a) != snapshot(b):
            case.fail(f"continue step {k}: twins differ (determinism / twin oracle)")
            return


def check_render(case: Case, what: str, a, b) -> None:
    """render(): a (size, size, 3) uint8 frame for 'rgb_array' (None otherwise); never changes
    the simulation."""
    before = snapshot(a)
    case.calls += 1
    try:
        frame = a.render()
        b.render()
    except BaseException as e:  # noqa: BLE001
        case.fail(f"{what}: render() raised {_exc(e)}")
        return
    mode = getattr(raw(a), "render_mode", None)
    if mode == "rgb_array":
        frames = frame if isinstance(frame, (list, tuple)) else [frame]
        for f in frames:
            f = np.asarray(f)
            if f.dtype != np.uint8 or f.ndim != 3 or f.shape[2] != 3:
                case.fail(f"{what}: render() gave {f.dtype} {f.shape}, expected (size, size, 3) uint8")
                break
    if snapshot(a) != before:
        case.fail(f"{what}: render() changed the simulation")


def check_roundtrip(case: Case, what: str, a, b, how: str, seed: int) -> None:
    """`how` (pickle, copy, deepcopy) of `a` continues bit-identically and independently; `b`
    gets the same treatment so that the twins stay in step."""
    case.calls += 1
    try:
        a2 = _roundtrip(a, how)
        b2 = _roundtrip(b, how)
    except BaseException as e:  # noqa: BLE001
        case.fail(f"{what}: {how} of the env raised {_exc(e)} (envs must pickle, copy and deepcopy)")
        return
    if snapshot(a2) != snapshot(a):
        case.fail(f"{what}: {how} of the env has another state")
        return
    act = valid_actions(a, 2, seed)
    try:
        o1 = a.step(act[0])
        before = snapshot(a)
        o2 = a2.step(act[0])
        b.step(act[0])
        b2.step(act[0])
    except BaseException as e:  # noqa: BLE001
        case.fail(f"{what}: stepping after {how} raised {_exc(e)}")
        return
    if not outputs_equal(o1, o2):
        case.fail(f"{what}: the {how} does not continue bit-identically")
    if snapshot(a) != before:
        case.fail(f"{what}: stepping the {how} moved the original (shared simulator)")
    try:
        a2.step(act[1])
    except BaseException as e:  # noqa: BLE001
        case.fail(f"{what}: stepping the {how} raised {_exc(e)}")
    if snapshot(a) != before:
        case.fail(f"{what}: stepping the {how} moved the original (shared simulator)")


# ----------------------------------------------------------------------------- lifecycle cases


def run_truncation(case: Case, c: dict[str, Any]) -> None:
    """gym.make(id, max_episode_steps=M) truncates at step M (not at episode_seconds)."""
    import gymnasium as gym

    m = c["max_episode_steps"]
    kw = dict(control_hz=100.0, physics_dt=0.01, ground="contact", bounds=(1e4, 1e4, 1e4), start_height=0.0)
    if c["episode_seconds"] is not None:
        kw["episode_seconds"] = c["episode_seconds"]
    env = gym.make("propfail/Quadrocopter-v0", max_episode_steps=m, **kw)
    env.reset(seed=0)
    act = np.full(4, -1.0, dtype=np.float32)
    for t in range(1, m + 2):
        _, _, term, trunc, info = env.step(act)
        case.calls += 1
        if term:
            return  # ended otherwise: no verdict
        if trunc:
            if t != m:
                case.fail(f"gym.make(..., max_episode_steps={m}, episode_seconds={c['episode_seconds']}): truncated at step {t}, expected {m}")
            return
    case.fail(f"gym.make(..., max_episode_steps={m}): not truncated after {m + 1} steps")


def run_threads(case: Case, c: dict[str, Any]) -> None:
    """Two threads on one vector env: each call works or raises an error naming the cause
    (never pyo3's bare 'Already borrowed', never a crash)."""
    from propfail.envs import QuadrocopterVectorEnv

    env = QuadrocopterVectorEnv(c["num_envs"], lost=(4,), control_hz=10.0 if c.get("target") != "policy" else 100.0)
    obs, _ = env.reset(seed=0)
    errors: list[BaseException] = []
    act = np.zeros((c["num_envs"], 4), dtype=np.float32)
    policy = None
    if c.get("target") == "policy":  # one LqrPolicy shared by two threads
        from propfail.baselines import LqrPolicy

        policy = LqrPolicy.for_env(env)
        policy.predict(obs)

    def work() -> None:
        for _ in range(c["steps"]):
            try:
                if policy is not None:
                    if c["mix"]:
                        policy.reset()
                    policy.predict(obs)
                    continue
                if c["mix"]:
                    env.reset(seed=1)
                env.step(act)
            except BaseException as e:  # noqa: BLE001
                errors.append(e)

    threads = [threading.Thread(target=work) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    case.calls += 2 * c["steps"]
    for e in errors[:3]:
        msg = str(e)
        if "Already borrowed" in msg or "already borrowed" in msg or not re.search(r"concurren|thread|in use|busy|another call", msg, re.I):
            case.fail(f"concurrent use of one vector env: {_exc(e)} (expected a clear error naming the concurrent use)")
            break


# ----------------------------------------------------------------------------- analysis cases

_RUNTIME_OK = {"periodic_solution", "rho_sweep", "solve_care", "solve_dare", "lqr", "lqr_gain", "paper_design"}


def _finite_result(x: Any, depth: int = 0) -> str | None:
    """None if every number reachable in `x` is finite, else a description."""
    import propfail._core as core

    if depth > 4:
        return None
    if isinstance(x, (bool, np.bool_, int, np.integer, str)) or x is None:
        return None
    if isinstance(x, (float, np.floating, complex, np.complexfloating)):
        return None if np.isfinite(x) else f"non-finite {x!r}"
    if isinstance(x, np.ndarray):
        if x.dtype.kind in "fc" and not np.isfinite(x).all():
            return f"non-finite array {_short(x, 160)}"
        return None
    if isinstance(x, (list, tuple)):
        for v in x:
            r = _finite_result(v, depth + 1)
            if r:
                return r
        return None
    if type(x).__module__ in ("propfail._core", "builtins") and hasattr(x, "__class__"):
        for attr in dir(x):
            if attr.startswith("_") or attr in ("check",):
                continue
            try:
                v = getattr(x, attr)
            except BaseException as e:  # noqa: BLE001
                return f"attribute {attr} raised {_exc(e)}"
            if callable(v):
                continue
            r = _finite_result(v, depth + 1)
            if r:
                # PeriodicSolution.period / radius are inf for a vanishing yaw rate (documented)
                if attr in ("period", "radius", "rho", "determinant_37", "spin_up_thrust_max"):
                    continue
                return f"{type(x).__name__}.{attr}: {r}"
    del core
    return None


def run_analysis(case: Case, c: dict[str, Any]) -> None:
    from propfail import analysis as an
    import propfail._core as core

    fn = getattr(core, c["fn"][5:]) if c["fn"].startswith("core.") else getattr(an, c["fn"])
    tag = c.get("tag", VALID)
    names = tuple(c.get("names", ()))
    what = f"analysis.{c['fn']}"
    allowed = ALLOWED + ((RuntimeError,) if c["fn"] in _RUNTIME_OK else ())
    results = []
    for rep in range(2):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", np.exceptions.ComplexWarning if hasattr(np, "exceptions") else np.ComplexWarning)
                args = [build_value(a) for a in c["args"]]
                kwargs = {k: build_value(v) for k, v in c["kwargs"].items()}
        except BaseException as e:  # noqa: BLE001
            # building a solution argument may fail (bad vehicle): that is part of the case
            case.calls += 1
            check_error(case, f"{what} (building the arguments)", e, MAYBE, allowed=ALLOWED + (RuntimeError,))
            return
        case.calls += 1
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                out = fn(*args, **kwargs)
        except BaseException as e:  # noqa: BLE001
            if isinstance(e, Warning):
                case.fail(f"{what}: emits {type(e).__name__} ({_short(str(e), 150)}) instead of rejecting the input")
                return
            if rep == 0:
                check_error(case, what, e, tag if not isinstance(e, RuntimeError) else MAYBE, names, allowed,
                            others=tuple(c.get("others", ())))
            results.append(("raise", type(e).__name__))
            continue
        if tag in (TYPE, VALUE, ERROR):
            expect_raised(case, what, tag)
            return
        r = _finite_result(out)
        if r:
            case.fail(f"{what}: accepted input gave {r}")
            return
        results.append(("ok", _digest(out)))
    if len(results) == 2 and results[0] != results[1]:
        case.fail(f"{what}: two identical calls differ ({results[0][0]} vs {results[1][0]})")


def _digest(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tobytes()
    if isinstance(x, (list, tuple)):
        return tuple(_digest(v) for v in x)
    if type(x).__module__ == "propfail._core":
        return tuple((a, _digest(getattr(x, a))) for a in dir(x) if not a.startswith("_") and not callable(getattr(x, a)))
    return repr(x)


# ----------------------------------------------------------------------------- policy cases

_OBS_CACHE: dict[tuple, np.ndarray] = {}


def obs_pool(lost: tuple, f_max: float | None, n: int, seed: int, steps: int = 6) -> list[np.ndarray]:
    """`steps` real observations (n, 26) of an env with lost set `lost` and random actions."""
    key = (lost, f_max, n, seed, steps)
    if key not in _OBS_CACHE:
        from propfail.envs import QuadrocopterVectorEnv

        kw: dict[str, Any] = {"lost": lost, "init_tilt_max": 0.1, "init_rate_max": 0.5, "start_height": 50.0,
                              "bounds": (100.0, 100.0, 100.0)}
        if f_max is not None:
            kw["f_max"] = f_max
        env = QuadrocopterVectorEnv(n, **kw)
        rng = np.random.default_rng(seed)
        out = [env.reset(seed=seed)[0]]
        for _ in range(steps - 1):
            out.append(env.step(rng.uniform(-1, 1, (n, 4)).astype(np.float32))[0])
        _OBS_CACHE[key] = np.stack(out)
    return list(_OBS_CACHE[key])


class ZeroModel:
    """A stand-in SB3 model (picklable): zero actions, the recurrent state passed through."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(obs), 4), dtype=np.float32), state


def make_policy(p: dict[str, Any]):
    import propfail
    from propfail.baselines import LqrPolicy

    kind = p["kind"]
    if kind == "lqr":
        return LqrPolicy(build_value(p["vehicle"]), build_value(p["lost"]), build_value(p["control_hz"]),
                         **build_value(p["options"]))
    if kind in ("spinup", "planned"):
        from propfail.policies.spinup.law import N_ADAPT, SpinUpLaw, SpinUpPolicy, SpinUpSchedule, n_weights

        adapt = tuple(np.linspace(-0.2, 0.2, N_ADAPT)) if p.get("adaptive") else ()
        knots = (0.0, 0.2) if p.get("knotted") else ()
        weights = tuple(np.linspace(-0.5, 0.5, n_weights(0) * max(1, len(knots))))
        adapt_inertia = tuple(np.linspace(0.2, -0.2, N_ADAPT)) if p.get("adaptive_inertia") else ()
        adapt_inertia_low = tuple(np.linspace(-0.3, 0.3, N_ADAPT)) if p.get("adaptive_inertia_low") else ()
        law = SpinUpLaw(full_thrust_s=0.3, coast_s=0.4, weights=weights, adapt=adapt, adapt_inertia=adapt_inertia,
                        adapt_inertia_low=adapt_inertia_low, knots_s=knots)
        bands = tuple((b, dataclasses.replace(law, full_thrust_s=0.2 + 0.1 * i, weights=weights[::-1]))
                      for i, b in enumerate(p.get("bands", ())))
        sched = SpinUpSchedule(((math.inf, law),), bands)
        if kind == "planned":  # a plan as small as it gets (one generation of two, 3 s ahead)
            from propfail import EnvConfig
            from propfail.envs.tasks import TASKS
            from propfail.policies.spinup.planner import PlanConfig, PlannedSpinUp

            config = EnvConfig(**{**TASKS["propfail/LoseThree-v0"], "vehicle": build_value(p["vehicle"]),
                                  "control_hz": build_value(p["control_hz"])})
            return PlannedSpinUp(sched, config, PlanConfig(generations=1, popsize=2, horizon_s=3.0))
        return SpinUpPolicy(sched, build_value(p["vehicle"]), build_value(p["control_hz"]), hold=p.get("hold", "position"),
                            handover=p.get("spin_handover", "orbit"),
                            **build_value(p["options"]))
    if kind == "recovery":
        from propfail.policies.recovery import RecoveryController

        return RecoveryController(build_value(p["vehicle"]), build_value(p["control_hz"]), **build_value(p["options"]))
    if kind == "learned":
        from propfail.policies import LearnedPolicy, ObsNormalizer
        from pathlib import Path

        norm = ObsNormalizer(mean=np.zeros(26), var=np.ones(26), clip_obs=10.0, epsilon=1e-8)
        lost = build_value(p["lost"])
        hz = build_value(p["control_hz"])
        config = {"env_id": "propfail/LoseOne-v0", "algo": "ppo",
                  "env_kwargs": {"lost": lost, "control_hz": hz, "vehicle": build_value(p["vehicle"]).to_dict()
                                 if isinstance(build_value(p["vehicle"]), propfail.Vehicle) else build_value(p["vehicle"])},
                  "residual": {"base": "lqr", "scale": 2.0, "lqr_options": build_value(p["options"]),
                               "handover": build_value(p.get("handover"))}}
        return LearnedPolicy(ZeroModel(), norm, config, Path("fuzz"))
    raise AssertionError(kind)


def policy_obs(pol_spec: dict[str, Any], desc: Any, step: int) -> Any:
    """An observation argument from its description: ("real", n, seed[, corruption]) or raw data."""
    if isinstance(desc, tuple) and desc and desc[0] == "real":
        _, n, seed, corrupt = desc
        o = obs_pool(tuple(pol_spec["obs_lost"]), pol_spec.get("obs_f_max"), n, seed)[step % 6].copy()
        if n == 1 and pol_spec.get("single"):
            o = o[0]
        if corrupt is None:
            return o
        kind, arg = corrupt
        if kind == "set":
            idx, val = arg
            o.reshape(-1)[idx % o.size] = val
            return o
        if kind == "shape":
            return o.reshape(-1)[: int(np.prod(arg))].reshape(arg) if int(np.prod(arg)) <= o.size else np.zeros(arg, np.float32)
        if kind == "dtype":
            return o.astype(arg)
        if kind == "list":
            return o.tolist()
        raise AssertionError(kind)
    return build_value(desc)


def apply_policy_op(pol, spec, op, step):
    name = op[0]
    if name == "predict":
        obs = policy_obs(spec, op[1], step)
        kw: dict[str, Any] = {}
        if not absent(op[2]):
            kw["episode_start"] = build_value(op[2])
        if not absent(op[3]):
            kw["deterministic"] = build_value(op[3])
        return pol.predict(obs, **kw)
    if name == "reset":
        return pol.reset(build_value(op[1]))
    raise AssertionError(name)


def check_actions(case: Case, what: str, out: Any) -> None:
    actions = np.asarray(out[0])
    if actions.dtype != np.float32:
        case.fail(f"{what}: actions dtype {actions.dtype}, expected float32")
    if not np.isfinite(actions).all() or (np.abs(actions) > 1.0).any():
        case.fail(f"{what}: actions not finite in [-1, 1]: {_short(actions)}")


def policy_tail(pol, spec, n: int, k: int = 3):
    """k predictions on fresh real observations for n envs (the policy's memory shows)."""
    pool = obs_pool(tuple(spec["obs_lost"]), spec.get("obs_f_max"), n, 99)
    if n == 1 and spec.get("single"):
        pool = [o[0] for o in pool]
    return [np.asarray(pol.predict(pool[i])[0]) for i in range(k)]


def run_policy(case: Case, c: dict[str, Any]) -> None:
    spec = c["policy"]
    tag = spec.get("tag", VALID)
    what = f"construct {spec['kind']} policy"
    try:
        a = make_policy(spec)
    except BaseException as e:  # noqa: BLE001
        case.calls += 1
        check_error(case, what, e, tag, tuple(spec.get("names", ())), others=tuple(spec.get("others", ())))
        return
    case.calls += 1
    if tag in (TYPE, VALUE, ERROR):
        expect_raised(case, what, tag)
    b = make_policy(spec)
    for i, op in enumerate(c["ops"]):
        what = f"op {i} {_short(op, 200)}"
        if op[0] in ("pickle", "deepcopy"):
            check_policy_roundtrip(case, what, a, b, spec, op[0])
            continue
        if op[0] == "resize":
            n0 = a.num_envs or 1
            case.calls += 4
            try:
                outs = []
                for m in (op[1], n0):
                    o = obs_pool(tuple(spec["obs_lost"]), spec.get("obs_f_max"), m, 5)[i % 6]
                    o = o[0] if m == 1 and spec.get("single") else o
                    outs.append((a.predict(o)[0], b.predict(o)[0]))
            except BaseException as e:  # noqa: BLE001
                case.fail(f"{what}: predict on another batch size raised {_exc(e)}")
                return
            for x, y in outs:
                check_actions(case, what, (x,))
                if not same_bytes(x, y):
                    case.fail(f"{what}: twins' actions differ after a batch-size change")
                    return
            if a.num_envs != n0:
                case.fail(f"{what}: num_envs {a.num_envs} after flying {n0} envs again")
            continue
        optag = op[-1]
        body = op[:-1]
        case.calls += 1
        try:
            out = apply_policy_op(a, spec, body, i)
        except BaseException as e:  # noqa: BLE001
            names = ("observation", "episode_start", "deterministic") if body[0] == "predict" else ("mask",)
            check_error(case, what, e, optag, names)
            # twin oracle on the memory itself: the rejected call must leave the pickled state equal
            # to the untouched twin's (skipped where a policy does not pickle; that is its own finding)
            try:
                sa, sb = pickle.dumps(a), pickle.dumps(b)
            except BaseException:  # noqa: BLE001
                sa = sb = None
            if sa != sb:
                case.fail(f"{what}: rejected ({type(e).__name__}) but the policy's memory now differs from its twin's")
                return
            continue
        if optag in (TYPE, VALUE, ERROR):
            expect_raised(case, what, optag)
        if body[0] == "predict":
            check_actions(case, what, out)
        try:
            out_b = apply_policy_op(b, spec, body, i)
        except BaseException as e:  # noqa: BLE001
            case.fail(f"{what}: succeeded on one twin, raised {_exc(e)} on the other")
            return
        if body[0] == "predict" and not same_bytes(out[0], out_b[0]):
            case.fail(f"{what}: twins' actions differ (determinism / twin oracle)")
            return
    n = a.num_envs or 2
    try:
        ta, tb = policy_tail(a, spec, n), policy_tail(b, spec, n)
    except BaseException as e:  # noqa: BLE001
        case.fail(f"continue: valid predictions raised {_exc(e)}")
        return
    case.calls += 6
    if not all(same_bytes(x, y) for x, y in zip(ta, tb)):
        case.fail("continue: after the case's calls the twins act differently (a rejected call changed the policy's memory)")


def check_policy_roundtrip(case: Case, what: str, a, b, spec, how: str) -> None:
    case.calls += 1
    try:
        a2 = pickle.loads(pickle.dumps(a)) if how == "pickle" else copy.deepcopy(a)
        b2 = pickle.loads(pickle.dumps(b)) if how == "pickle" else copy.deepcopy(b)
    except BaseException as e:  # noqa: BLE001
        case.fail(f"{what}: {how} of {type(a).__name__} raised {_exc(e)} (policies must pickle and deepcopy)")
        return
    if a2.num_envs != a.num_envs:
        case.fail(f"{what}: the {how} has num_envs {a2.num_envs}, the original {a.num_envs}")
        return
    n = a.num_envs or 2
    pool = obs_pool(tuple(spec["obs_lost"]), spec.get("obs_f_max"), n, 7)
    try:
        x1 = a.predict(pool[0])[0]
        x2 = a2.predict(pool[0])[0]
        b.predict(pool[0])
        b2.predict(pool[0])
        y2 = a2.predict(pool[1])[0]  # only the copy moves on
        y1 = a.predict(pool[1])[0]
        b2.predict(pool[1])
        b.predict(pool[1])
    except BaseException as e:  # noqa: BLE001
        case.fail(f"{what}: predict after {how} raised {_exc(e)}")
        return
    if not same_bytes(x1, x2) or not same_bytes(y1, y2):
        case.fail(f"{what}: the {how} of {type(a).__name__} does not continue with the same memory")


# ----------------------------------------------------------------------------- main loop

def run_long(case: Case, c: dict[str, Any]) -> None:
    """An accepted configuration flown for many steps with random actions and autoreset: every
    observation and reward stays finite and inside the space; twins end bit-identical."""
    spec = c["env"]
    try:
        a = make_env(spec)
    except BaseException as e:  # noqa: BLE001
        case.calls += 1
        check_error(case, "construct", e, VALID, others=tuple(spec.get("others", ())))
        return
    b = make_env(spec)
    a.reset(seed=c["seed0"])
    b.reset(seed=c["seed0"])
    rng = np.random.default_rng(c["seed0"])
    n = raw(a).num_envs
    for k in range(c["steps"]):
        act = rng.uniform(-1.0, 1.0, (n, 4)).astype(np.float32)
        out = a.step(act)
        b.step(act)
        case.calls += 2
        case.record(out)
        before = len(case.violations)
        check_step(case, f"long run step {k}", a, out)
        if len(case.violations) > before:
            return
    if snapshot(a) != snapshot(b):
        case.fail(f"long run: twins differ after {c['steps']} steps (determinism)")


def run_lanes(case: Case, c: dict[str, Any]) -> None:
    """Env i of a vector env seeded s is the single env seeded s + i, bit for bit, whatever the
    batch size (the core steps envs in SIMD lanes with a scalar fallback; README's promise)."""
    from propfail.envs import QuadrocopterEnv, QuadrocopterVectorEnv

    n = c["num_envs"]
    try:  # a vehicle object in the kwargs is built here, and may be rejected: a construction error
        kw = build_value(c["kwargs"])
        v = QuadrocopterVectorEnv(n, autoreset_mode="disabled", num_threads=c.get("num_threads"), **kw)
    except BaseException as e:  # noqa: BLE001
        case.calls += 1
        check_error(case, "construct", e, VALID, others=tuple(c.get("others", ())))
        return
    singles = [QuadrocopterEnv(**kw) for _ in range(n)]
    ov, _ = v.reset(seed=c["seed0"])
    for i, e in enumerate(singles):
        o, _ = e.reset(seed=c["seed0"] + i)
        if not same_bytes(o, ov[i]):
            case.fail(f"lanes: env {i} of the batch of {n} starts unlike the single env seeded seed + {i}")
            return
    rng = np.random.default_rng(c["seed0"])
    alive = np.ones(n, dtype=bool)
    for k in range(c["steps"]):
        act = rng.uniform(-1.0, 1.0, (n, 4)).astype(np.float32)
        if not alive.any():
            return
        ov, rv, tv, trv, _ = v.step(act)
        case.calls += 1 + int(alive.sum())
        for i in np.flatnonzero(alive):
            o, r, t, tr, _ = singles[i].step(act[i])
            if not (same_bytes(o, ov[i]) and np.float64(r).tobytes() == np.float64(rv[i]).tobytes() and t == tv[i] and tr == trv[i]):
                case.fail(f"lanes: step {k}: env {i} of the batch of {n} differs from its single env (obs, reward or flags)")
                return
            if t or tr:
                alive[i] = False


def run_sb3(case: Case, c: dict[str, Any]) -> None:
    """The SB3 adapter (propfail.sb3.PropfailVecEnv): construction, step (step_async + step_wait),
    seed, reset, close, against a twin; needs stable-baselines3 (skipped without it)."""
    try:
        from propfail.sb3 import PropfailVecEnv
    except ImportError:
        return
    def make():  # the kwargs are built here: a vehicle object among them may be rejected
        return PropfailVecEnv(c["env_id"], build_value(c["num_envs"]), seed=build_value(c["seed"]), **build_value(c["kwargs"]))

    try:
        a = make()
    except BaseException as e:  # noqa: BLE001
        case.calls += 1
        check_error(case, "construct PropfailVecEnv", e, c["tag"], tuple(c["names"]), others=tuple(c["names"]))
        return
    case.calls += 1
    if c["tag"] in (TYPE, VALUE, ERROR):
        expect_raised(case, "construct PropfailVecEnv", c["tag"])
    b = make()
    try:
        oa, ob = a.reset(), b.reset()
    except BaseException as e:  # noqa: BLE001
        check_error(case, "first reset", e, MAYBE, ("seed",))  # a seed checked only here: the construction already failed the case
        return
    seeded = build_value(c["seed"]) is not None
    if seeded and not same_bytes(oa, ob):
        case.fail("determinism: first reset of twins differ")
    n = a.num_envs
    for i, op in enumerate(c["ops"]):
        what = f"op {i} {_short(op, 200)}"
        name, tag = op[0], op[-1]
        snap = np.asarray(a.batch.states()).tobytes(), np.asarray(a.batch.time()).tobytes()
        case.calls += 1
        try:
            if name == "step":
                out = a.step(build_value(op[1]))
            elif name == "seed":
                out = a.seed(build_value(op[1]))
            elif name == "reset":
                out = a.reset()
            elif name == "close":
                a.close()
                b.close()
                try:
                    a.step(np.zeros((n, 4), np.float32))
                except BaseException as e:  # noqa: BLE001
                    if type(e).__name__ == "PanicException":
                        case.fail(f"step after close: {_exc(e)}")
                    return
                case.fail("PropfailVecEnv: step after close() works silently (must raise)")
                return
        except BaseException as e:  # noqa: BLE001
            check_error(case, what, e, tag, ("action", "seed"))
            if (np.asarray(a.batch.states()).tobytes(), np.asarray(a.batch.time()).tobytes()) != snap:
                case.fail(f"{what}: rejected but changed the state (twin oracle)")
            continue
        if tag in (TYPE, VALUE, ERROR):
            expect_raised(case, what, tag)
        if name == "step":
            obs, rew, dones, infos = out
            if not np.isfinite(obs).all() or not np.isfinite(rew).all():
                case.fail(f"{what}: non-finite observation or reward")
        try:
            out_b = b.step(build_value(op[1])) if name == "step" else b.seed(build_value(op[1])) if name == "seed" else b.reset()
        except BaseException as e:  # noqa: BLE001
            case.fail(f"{what}: succeeded on one twin, raised {_exc(e)} on the other")
            return
        if seeded and name != "seed" and not outputs_equal(out, out_b):
            case.fail(f"{what}: twins differ (determinism)")
            return


def run_vehicle(case: Case, c: dict[str, Any]) -> None:
    """propfail.Vehicle(**d), Vehicle.paper(**d), Vehicle.paper().replace(**d), Vehicle.preset(name):
    a vehicle with finite parameters that round-trips through to_dict and pickle, or
    TypeError / ValueError naming the field."""
    import propfail

    d = build_value(c["fields"])
    how = c["how"]
    case.calls += 1
    try:
        if how == "new":
            v = propfail.Vehicle(**d)
        elif how == "paper":
            v = propfail.Vehicle.paper(**d)
        elif how == "replace":
            v = propfail.Vehicle.paper().replace(**d)
        else:
            v = propfail.Vehicle.preset(c["name"])
    except BaseException as e:  # noqa: BLE001
        check_error(case, f"Vehicle {how}", e, c["tag"], tuple(c["names"]), others=tuple(c["names"]) + tuple(d))
        return
    if c["tag"] in (TYPE, VALUE, ERROR):
        expect_raised(case, f"Vehicle {how}", c["tag"])
    r = _finite_result(v)
    if r:
        case.fail(f"Vehicle {how}: {r}")
    try:
        w = propfail.Vehicle(**v.to_dict())
        u = pickle.loads(pickle.dumps(v))
    except BaseException as e:  # noqa: BLE001
        case.fail(f"Vehicle {how}: to_dict / pickle round trip raised {_exc(e)}")
        return
    if w.to_dict() != v.to_dict() or u.to_dict() != v.to_dict():
        case.fail(f"Vehicle {how}: to_dict / pickle round trip changed the parameters")


def run_airframe(case: Case, c: dict[str, Any]) -> None:
    """propfail.Vehicle.from_file of a mutated airframe file: a vehicle with finite parameters
    that reads the same twice and round-trips through to_dict, or ValueError naming the field
    (a file is data: every complaint about it is a ValueError)."""
    import tempfile

    import yaml

    import propfail

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "airframe.yml")
        with open(path, "w") as f:
            yaml.safe_dump(c["doc"], f, allow_unicode=True)
        case.calls += 1
        try:
            v = propfail.Vehicle.from_file(path)
        except BaseException as e:  # noqa: BLE001
            check_error(case, "Vehicle.from_file", e, c["tag"], tuple(c["names"]), allowed=(ValueError,))
            return
        if c["tag"] in (TYPE, VALUE, ERROR):
            expect_raised(case, "Vehicle.from_file", c["tag"])
        r = _finite_result(v)
        if r:
            case.fail(f"Vehicle.from_file: {r}")
        if propfail.Vehicle.from_file(path).to_dict() != v.to_dict() or propfail.Vehicle(**v.to_dict()).to_dict() != v.to_dict():
            case.fail("Vehicle.from_file: a second read or the to_dict round trip changed the parameters")


def run_selftest(case: Case, c: dict[str, Any]) -> None:
    """The harness's own check: a hang (a loop that never yields) or an abort of the worker."""
    if c["what"] == "hang":
        while True:
            pass
    if c["what"] == "abort":
        os.abort()



# ----------------------------------------------------------------------------- second pass: the newer surfaces

def build_failures(desc: Any) -> Any:
    """("__events__", form, events) -> the schedule as a list, tuple, iterator, generator or an
    endless iterator; anything else as build_value."""
    import itertools

    if not (isinstance(desc, tuple) and desc and desc[0] == "__events__"):
        return build_value(desc)
    _, form, events = desc
    events = [dict(e) for e in events]
    if form == "list":
        return events
    if form == "tuple":
        return tuple(events)
    if form == "iter":
        return iter(events)
    if form == "generator":
        return (e for e in events)
    if form == "repeat":
        return itertools.repeat(events[0])
    if form == "chain_repeat":
        return itertools.chain(events, itertools.repeat(events[-1]))
    if form == "bad_item":
        return events[:-1] + ["time 1.0, propeller 2"]
    raise AssertionError(form)


def expected_effectiveness(events: list[dict], t: float) -> list[float]:
    eff = [1.0] * 4
    for e in sorted(events, key=lambda e: e["time"]):
        if e["time"] <= t:
            eff[e["propeller"] - 1] = e["effectiveness"]
    return eff


def _check_truth(case: Case, what: str, eff: np.ndarray, ft: np.ndarray, now: float) -> bool:
    if eff.shape[-1] != 4 or ft.shape != eff.shape:
        case.fail(f"{what}: truth() shapes {eff.shape} {ft.shape}, expected (n, 4)")
        return False
    if not (np.isfinite(eff).all() and (eff >= 0).all() and (eff <= 1).all()):
        case.fail(f"{what}: effectiveness {eff.tolist()} outside [0, 1]")
        return False
    if ((eff == 0.0).sum(axis=-1) > 3).any():
        case.fail(f"{what}: four propellers lost at once (effectiveness {eff.tolist()}); at most three is the rule")
        return False
    if np.isnan(ft).any() or (ft < 0).any() or (np.isfinite(ft) & (ft > now + 1e-9)).any():
        case.fail(f"{what}: failure_time {ft.tolist()} not in [0, now = {now}] or inf")
        return False
    if (np.isinf(ft) & (eff < 1.0)).any():
        case.fail(f"{what}: a propeller below full effectiveness with failure_time inf: {eff.tolist()} {ft.tolist()}")
        return False
    return True


def _same_physics(case: Case, what: str, state: np.ndarray, eff: np.ndarray, act: np.ndarray, after: np.ndarray,
                  kwargs: dict) -> None:
    """The physics oracle: a twin env whose propellers have `eff` from the start, put in `state`
    and given `act`, must land where the scheduled env did (a propeller reported at
    effectiveness e gives e of its thrust: 0 none, 1 all)."""
    from propfail.envs import QuadrocopterEnv

    fixed = [{"time": 0.0, "propeller": p + 1, "effectiveness": float(eff[p])} for p in range(4) if eff[p] < 1.0]
    twin = QuadrocopterEnv(**{**kwargs, "failures": fixed or None})
    twin.reset(seed=0)
    twin.unwrapped.batch.set_state(0, state.tolist())
    twin.step(act)
    got = np.asarray(twin.unwrapped.batch.states())[0]
    scale = np.maximum(1.0, np.abs(after))
    if not np.all(np.abs(got - after) <= 1e-9 * scale):
        k = int(np.argmax(np.abs(got - after) / scale))
        case.fail(f"{what}: the reported effectiveness {eff.tolist()} does not match the physics: a twin with those "
                  f"propellers from the start differs in state[{k}] ({after[k]!r} scheduled, {got[k]!r} twin)")


def run_schedule(case: Case, c: dict[str, Any]) -> None:
    """failures= of every form: works (info's effectiveness equals truth(), follows the schedule,
    at most three lost, and matches the physics) or raises TypeError / ValueError naming it;
    an endless iterator is refused quickly (the watchdog catches a hang)."""
    import propfail
    from propfail.envs import QuadrocopterEnv, QuadrocopterVectorEnv

    base = {"bounds": (100.0, 100.0, 100.0), "start_height": 50.0}
    kwargs = {**base, **build_value(c["extra"])}
    what = f"construct {c['via']} with failures={_short(c['failures'], 200)}"
    case.calls += 1
    try:
        fails = build_failures(c["failures"])
        if c["via"] == "config":
            propfail.EnvConfig(failures=fails, **kwargs)
            env = None
        elif c["via"] == "single":
            env = QuadrocopterEnv(failures=fails, **kwargs)
        else:
            env = QuadrocopterVectorEnv(2, failures=fails, autoreset_mode="disabled", **kwargs)
    except BaseException as e:  # noqa: BLE001
        check_error(case, what, e, c["tag"], tuple(c["names"]))
        return
    expect_raised(case, what, c["tag"])
    if env is None:
        return
    u = raw(env)
    obs, info = env.reset(seed=c["seed0"])
    dt = 1.0 / float(u.batch.config.control_hz) if hasattr(u.batch.config, "control_hz") else 0.01
    rng = np.random.default_rng(c["seed0"])
    n = u.num_envs if c["via"] == "vector" else 1
    events = None if c.get("draw") or c.get("ambiguous") else c.get("events")
    oracle_every = 7
    for k in range(45):
        act = rng.uniform(-0.3, 0.3, (n, 4) if c["via"] == "vector" else (4,)).astype(np.float32)
        before_state = np.asarray(u.batch.states())[0].copy()
        eff0, ft0 = (np.asarray(x, dtype=np.float64) for x in u.batch.truth())
        out = env.step(act)
        case.calls += 1
        check_step(case, f"step {k}", env, out)
        eff, ft = (np.asarray(x, dtype=np.float64) for x in u.batch.truth())
        now = float(np.asarray(u.batch.time()).ravel()[0])
        if not _check_truth(case, f"step {k}", eff, ft, now):
            return
        info = out[4]
        ie = np.asarray(info.get("effectiveness"), dtype=np.float64) if "effectiveness" in info else None
        if ie is None or ie.reshape(-1, 4).shape != eff.reshape(-1, 4).shape or not np.array_equal(ie.reshape(-1, 4), eff.reshape(-1, 4)):
            case.fail(f"step {k}: info['effectiveness'] {None if ie is None else ie.tolist()} is not truth() {eff.tolist()}")
            return
        if events is not None and not any(abs(e["time"] - now) < 2.5 * dt for e in events):
            want = expected_effectiveness(events, now)
            if not np.allclose(eff.reshape(-1, 4)[0], want, atol=1e-12, rtol=0):
                case.fail(f"step {k} (t = {now:.3f} s): effectiveness {eff.reshape(-1, 4)[0].tolist()}, the schedule "
                          f"{_short(events, 300)} says {want}")
                return
        if k % oracle_every == 3 and np.array_equal(eff0, eff) and np.array_equal(ft0, ft) and not (out[2] if n == 1 else out[2][0]):
            a0 = act if n == 1 else act[0]
            _same_physics(case, f"step {k}", before_state, eff.reshape(-1, 4)[0], a0,
                          np.asarray(u.batch.states())[0].copy(), kwargs)
            case.calls += 2
        done = (out[2] or out[3]) if n == 1 else bool(np.asarray(out[2])[0] or np.asarray(out[3])[0])
        if done:
            break
    if c.get("draw") and c.get("no_gap") and c.get("successive_only"):
        # 'successive' without a gap: refused, or the losses come one after another
        lost_times = [t for e_, t in zip(eff.reshape(-1, 4)[0], ft.reshape(-1, 4)[0]) if e_ == 0.0 and np.isfinite(t)]
        if len(lost_times) >= 2 and len(set(lost_times)) == 1:
            case.fail(f"a successive draw without 'gap' lost {len(lost_times)} propellers at one instant {lost_times[0]}")


def _scalar_or_range(v: Any) -> tuple[float, float] | None:
    if isinstance(v, (tuple, list)) and len(v) == 2:
        return float(v[0]), float(v[1])
    if isinstance(v, (bool, np.bool_)) or v is None:
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x, x


def run_randomisation(case: Case, c: dict[str, Any]) -> None:
    """Each randomisation keyword fixed or as a (lo, hi) range: refused naming it, or applied
    (the drawn vehicle inside the range, the fixed value used even where nothing else draws, the
    start spreads obeyed) and flown with finite outputs; a range is accepted only where both its
    ends are accepted as fixed values (a range escapes no check)."""
    import propfail
    from propfail.envs import QuadrocopterVectorEnv

    kw = build_value(c["kwargs"])
    what = f"construct with {_short(c['kwargs'], 200)}"
    case.calls += 1
    try:
        env = QuadrocopterVectorEnv(3, autoreset_mode="disabled", **kw)
    except BaseException as e:  # noqa: BLE001
        check_error(case, what, e, c["tag"], tuple(c["names"]))
        return
    expect_raised(case, what, c["tag"])
    for k in c["keys"]:
        v = kw[k]
        if k in ("random_yaw",) or not (isinstance(v, (tuple, list)) and len(v) == 2):
            continue
        for end in (v[0], v[1]):
            case.calls += 1
            try:
                QuadrocopterVectorEnv(1, **{**kw, k: end})
            except BaseException as e:  # noqa: BLE001
                case.fail(f"{k}={v!r} accepted as a range, but its end {end!r} as a fixed value raised {_exc(e)} "
                          "(a range must pass the checks its values do)")
                return
    nominal = propfail.Vehicle.paper().to_dict()
    scales = {"mass_scale": ("mass",), "arm_length_scale": ("arm_length",), "motor_time_scale": ("sigma_mot",)}
    for seed in (c["seed0"], c["seed0"] + 99):
        env.reset(seed=seed)
        case.calls += 1
        vs = [v.to_dict() for v in env.batch.vehicles()]
        st = np.asarray(env.batch.states())
        for k in c["keys"]:
            r = _scalar_or_range(kw[k])
            if r is None:
                continue
            lo, hi = r
            tol = lambda x: 1e-9 * max(1.0, abs(x))  # noqa: E731
            checks = []
            if k in scales:
                f = scales[k][0]
                checks = [(f, d[f], nominal[f] * lo, nominal[f] * hi) for d in vs]
            elif k == "f_max":
                checks = [("f_max", d["f_max"], lo, hi) for d in vs]
            elif k == "inertia_scale":
                checks = [(f"inertia_total[{j}]", d["inertia_total"][j], nominal["inertia_total"][j] * lo,
                           nominal["inertia_total"][j] * hi) for d in vs for j in range(3)]
            elif k == "init_vel_max":
                checks = [("|vel|", float(np.abs(s[propfail.STATE["vel"]]).max()), 0.0, hi) for s in st]
            elif k == "init_tilt_max":
                # body z's vertical component: 1 - 2 (x^2 + y^2) of the (w, x, y, z) quaternion
                checks = [("tilt", float(np.arccos(np.clip(1 - 2 * (s[propfail.STATE["quat"]][1] ** 2 + s[propfail.STATE["quat"]][2] ** 2), -1, 1))), 0.0, hi + 1e-7) for s in st]
            elif k == "init_rate_max":
                checks = [("|p|, |q|", float(np.abs(s[propfail.STATE["rates"]][:2]).max()), 0.0, hi) for s in st]
            for name, x, a, b in checks:
                if not (np.isfinite(x) and a - tol(a) <= x <= b + tol(b)):
                    case.fail(f"{k}={kw[k]!r}: the episode's {name} is {x!r}, outside [{a!r}, {b!r}] (seed {seed})")
                    return
        for j in range(5):
            out = env.step(np.zeros((3, 4), np.float32))
            case.calls += 1
            before = len(case.violations)
            check_step(case, f"seed {seed} step {j}", env, out)
            if len(case.violations) > before:
                return


def run_delay(case: Case, c: dict[str, Any]) -> None:
    """obs_delay / action_delay against the memory cap: a batch within the cap builds and steps;
    one beyond it raises MemoryError (or ValueError) before allocating, never aborts."""
    import gymnasium as gym

    from propfail.envs import QuadrocopterVectorEnv

    kw = dict(obs_delay=c["obs_delay"], action_delay=c["action_delay"], control_hz=c["control_hz"], physics_dt=c["physics_dt"])
    what = f"construct {c['num_envs']} envs with {kw}"
    case.calls += 1
    try:
        if c["via"] == "gym":
            env = gym.make_vec("propfail/Quadrocopter-v0", num_envs=c["num_envs"], vectorization_mode="vector_entry_point", **kw)
        else:
            env = QuadrocopterVectorEnv(c["num_envs"], **kw)
    except BaseException as e:  # noqa: BLE001
        allowed = ALLOWED + (MemoryError,)
        if isinstance(e, MemoryError):
            if not any(nm in str(e) for nm in ("num_envs", "obs_delay", "action_delay", "memory", "bytes")):
                case.fail(f"{what}: MemoryError naming nothing: {_exc(e)}")
            return
        check_error(case, what, e, VALUE if c["tag"] == VALUE else MAYBE, ("obs_delay", "action_delay", "num_envs"),
                    allowed=allowed)
        return
    if c["tag"] == VALUE:
        case.fail(f"{what}: a delay beyond {MAX_DELAY} physics steps accepted")
        return
    if c["huge"]:
        case.fail(f"{what}: accepted, though its delay lines alone need more than 16 GB (the cap must refuse it "
                  "before allocating)")
        return
    env.reset(seed=c["seed0"])
    rng = np.random.default_rng(c["seed0"])
    n = raw(env).num_envs
    for k in range(3):
        out = env.step(rng.uniform(-1, 1, (n, 4)).astype(np.float32))
        case.calls += 1
        check_step(case, f"step {k}", env, out)
    env.close()


MAX_DELAY = 10_000


def run_render(case: Case, c: dict[str, Any]) -> None:
    """render_mode / render_size of any type: refused with TypeError / ValueError naming it, or
    frames of the asked (height, width, 3) uint8; render() after close() raises."""
    import gymnasium as gym

    from propfail.envs import QuadrocopterEnv, QuadrocopterVectorEnv
    from propfail.envs.tasks import TASKS

    kw = build_value(c["kwargs"])
    what = f"construct {c['via']} {c['env_id']} with {_short(c['kwargs'])}"
    case.calls += 1
    try:
        if c["via"] == "gym":
            env = gym.make(c["env_id"], **kw)
        elif c["via"] == "gym_vec":
            env = gym.make_vec(c["env_id"], num_envs=2, vectorization_mode="vector_entry_point", **kw)
        elif c["via"] == "single":
            env = QuadrocopterEnv(**TASKS[c["env_id"]], **kw)
        else:
            env = QuadrocopterVectorEnv(2, **TASKS[c["env_id"]], **kw)
    except BaseException as e:  # noqa: BLE001
        check_error(case, what, e, c["tag"], tuple(c["names"]))
        return
    expect_raised(case, what, c["tag"])
    env.reset(seed=c["seed0"])
    env.step(np.zeros((2, 4) if c["via"] in ("gym_vec", "vector") else (4,), np.float32))
    mode = kw.get("render_mode")
    case.calls += 1
    try:
        frame = env.render()
    except BaseException as e:  # noqa: BLE001
        if not (mode in ("rgb_array", "rgb_array_list") and isinstance(e, ImportError)):  # (the render extra missing)
            case.fail(f"render() with render_mode={mode!r} raised {_exc(e)}")
        return
    if mode in ("rgb_array", "rgb_array_list"):
        size = kw.get("render_size", 480)
        w, h = (int(size), int(size)) if np.ndim(size) == 0 else (int(size[0]), int(size[1]))
        frames = frame if isinstance(frame, (list, tuple)) else [frame]
        arr = [np.asarray(f) for f in frames]
        arr = [a for f in arr for a in (f if f.ndim == 4 else [f])]
        if not arr:
            case.fail("render() gave no frame")
        for f in arr:
            if f.dtype != np.uint8 or f.shape != (h, w, 3):
                case.fail(f"render() gave {f.dtype} {f.shape}, expected uint8 {(h, w, 3)} for render_size={size!r}")
                break
    if c["after_close"]:
        env.close()
        case.calls += 1
        try:
            out = env.render()
        except BaseException as e:  # noqa: BLE001
            if type(e).__name__ == "PanicException" or not isinstance(e, Exception):
                case.fail(f"render() after close(): {_exc(e)}")
            return
        if mode is not None:
            case.fail(f"render() after close() returned {type(out).__name__} (must raise)")


SHIPPED = None


def _shipped_root():
    from pathlib import Path

    import propfail

    return Path(propfail.__file__).parent / "policies" / "shipped"


class _Crafted:
    """A pickle whose loading creates a marker file: proof that a pickle ran."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _corrupt(folder, f: str, how: str, seed: int, marker: str) -> None:
    import json

    import shutil

    rng = np.random.default_rng(seed)
    p = folder / f
    if p.is_dir() and how not in ("dir", "nan_stats", "shape_stats", "crafted_pkl", "crafted_pkl_only"):
        shutil.rmtree(p)
    if how == "remove":
        if p.is_file():
            p.unlink()
    elif how == "truncate":
        if p.is_file():
            data = p.read_bytes()
            p.write_bytes(data[: int(rng.integers(0, max(1, len(data))))])
    elif how == "random":
        p.write_bytes(rng.integers(0, 256, int(rng.integers(1, 4096)), dtype=np.uint8).tobytes())
    elif how == "yaml":
        p.write_text(str(rng.choice(["- a\n- b\n", "key: [1, 2\n", "algo: 5\n", "!!python/object:os.system 'x'\n", ": :\n",
                                     "env_id: propfail/LoseTwo-v0\nalgo: ppo\n", "\t\tbad: tabs\n", "null\n"])))
    elif how == "json":
        p.write_text(str(rng.choice(["{", "[]", "null", '{"weights": "x"}', '{"params": [NaN]}', '"str"', "{} {}",
                                     json.dumps({"law": {}, "params": {"a": 1e400}})])))
    elif how == "empty":
        p.write_bytes(b"")
    elif how == "dir":
        if p.is_file():
            p.unlink()
        p.mkdir(exist_ok=True)
    elif how in ("nan_stats", "shape_stats"):
        q = folder / "vecnormalize.npz"
        if q.is_file():
            try:
                with np.load(q, allow_pickle=False) as z:
                    d = {k: np.array(z[k]) for k in z.files}
            except Exception:  # noqa: BLE001  (already corrupted by an earlier op)
                return
            for k, v in d.items():
                if v.dtype.kind == "f" and v.size:
                    if how == "nan_stats":
                        v.reshape(-1)[int(rng.integers(0, v.size))] = rng.choice([np.nan, np.inf, -np.inf])
                    else:
                        d[k] = np.ones(v.size + 1)
                    break
            with open(q, "wb") as fh:
                np.savez(fh, **d)
    elif how in ("crafted_pkl", "crafted_pkl_only"):
        (folder / "vecnormalize.pkl").write_bytes(pickle.dumps(_Crafted(marker)))
        if how == "crafted_pkl_only":
            q = folder / "vecnormalize.npz"
            if q.is_file():
                q.unlink()


def run_policy_folder(case: Case, c: dict[str, Any]) -> None:
    """load_policy over corrupted copies of the shipped folders: a working policy (finite
    actions in [-1, 1]) or FileNotFoundError / PolicyFolderError / TypeError / ValueError; a
    vecnormalize.pkl is never unpickled without allow_pickle=True."""
    import shutil
    import tempfile
    from pathlib import Path

    import propfail

    with tempfile.TemporaryDirectory(prefix="propfail-fuzz-") as tmp:
        tmp = Path(tmp)
        folder = tmp / c["source"]
        shutil.copytree(_shipped_root() / c["source"], folder)
        marker = str(tmp / "PICKLE_RAN")
        for f, how, seed in c["ops"]:
            _corrupt(folder, f, how, seed, marker)
        path = folder if c["path_kind"] == "folder" else tmp / "missing" if c["path_kind"] == "missing" else folder / "config.yml"
        env_id = c["env_id"]
        what = f"load_policy({_short(env_id, 60)}, path={'folder' if c['use_path'] else None}) after {c['ops']}"
        case.calls += 1
        try:
            pol = propfail.load_policy(env_id, path=str(path)) if c["use_path"] else propfail.load_policy(env_id)
        except BaseException as e:  # noqa: BLE001
            if os.path.exists(marker):
                case.fail(f"{what}: a vecnormalize.pkl was unpickled without allow_pickle=True (the crafted file ran)")
            if not isinstance(e, (FileNotFoundError, TypeError, ValueError)):
                case.fail(f"{what}: raised {_exc(e)} (FileNotFoundError / PolicyFolderError / TypeError / ValueError only)")
                return
            if c["id_tag"] == TYPE and not isinstance(e, TypeError):
                case.fail(f"{what}: an env id of the wrong type raised {_exc(e)}, expected TypeError")
            if isinstance(e, TypeError) and c["id_tag"] != TYPE:
                case.fail(f"{what}: raised TypeError for a str env id: {_exc(e)}")
            if isinstance(e, (TypeError,)) and "env_id" not in str(e):
                case.fail(f"{what}: the TypeError does not name env_id: {_exc(e)}")
            if isinstance(e, propfail.PolicyFolderError) and c["use_path"] and c["source"] not in str(e) \
                    and "folder" not in str(e):
                case.fail(f"{what}: the PolicyFolderError names no folder: {_exc(e)}")
            return
        if os.path.exists(marker):
            case.fail(f"{what}: a vecnormalize.pkl was unpickled without allow_pickle=True (the crafted file ran)")
        if c["id_tag"] == TYPE:
            case.fail(f"{what}: an env id of the wrong type was accepted")
        # a working policy: finite actions in [-1, 1] on observations of its own task
        import gymnasium as gym

        eid = env_id if isinstance(env_id, str) and env_id in gym.registry else f"propfail/{c['source']}"
        env = gym.make(eid)
        obs, _ = env.reset(seed=0)
        for k in range(3):
            case.calls += 1
            try:
                a = np.asarray(pol.predict(obs[None], deterministic=True)[0])
            except BaseException as e:  # noqa: BLE001
                case.fail(f"{what}: loaded, then predict raised {_exc(e)} (a malformed folder must fail at load)")
                return
            if not (np.isfinite(a).all() and np.abs(a).max() <= 1.0):
                case.fail(f"{what}: loaded, then predicted {a.tolist()} (finite, in [-1, 1] expected)")
                return
            obs = env.step(a.reshape(4))[0]


def run_cli(case: Case, c: dict[str, Any]) -> None:
    """propfail.cli.main(argv) in this process: exit status 0, 1 or 2 (2 where a refused flag
    value is given), one line `propfail <cmd>: error: ...` on stderr, no uncaught exception and
    nothing left in the working folder."""
    import contextlib
    import io
    import tempfile
    from pathlib import Path

    import propfail.cli as cli

    cwd = os.getcwd()
    env_before = {k: os.environ.pop(k) for k in ("PROPFAIL_POLICIES", "PROPFAIL_TRACEBACK") if k in os.environ}
    with tempfile.TemporaryDirectory(prefix="propfail-fuzz-cli-") as tmp:
        tmp = Path(tmp)
        work = tmp / "work"
        work.mkdir()
        folder = tmp / "not_a_policy"
        folder.mkdir()
        garbage = tmp / "garbage.yml"
        garbage.write_text("- just\n- a list\n")
        subs = {"OUT": str(work / "new" / "out"), "DIR": str(folder), "GARBAGE": str(garbage), "NOFILE": str(tmp / "nofile")}
        argv = [subs.get(a, a).replace("DIR", str(folder)) for a in c["argv"]]
        cmd = argv[0]
        out, err = io.StringIO(), io.StringIO()
        os.chdir(work)
        case.calls += 1
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                try:
                    rc = cli.main(argv)
                except SystemExit as e:
                    rc = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
        except BaseException as e:  # noqa: BLE001
            case.fail(f"propfail {' '.join(argv)[:300]}: uncaught {_exc(e)} (a traceback)")
            return
        finally:
            os.chdir(cwd)
            os.environ.update(env_before)
        left = sorted(str(p.relative_to(work)) for p in work.rglob("*"))
        stderr = err.getvalue()
        lines = [ln for ln in stderr.splitlines() if ln.strip()]
        line = f"propfail {' '.join(argv)[:300]}"
        if rc not in (0, 1, 2):
            case.fail(f"{line}: exit status {rc!r}, expected 0, 1 or 2")
        if "Traceback" in stderr:
            case.fail(f"{line}: stderr holds a traceback: {stderr[-600:]}")
        if c["end"] in ("bad", "bogus") and rc != 2:
            case.fail(f"{line}: a refused flag value gave exit status {rc!r}, expected 2 (stderr {stderr[-300:]!r})")
        if c["end"] == "help" and rc not in (0, 2):
            case.fail(f"{line}: --help gave exit status {rc!r}")
        if rc in (1, 2):
            if not lines or not lines[-1].startswith(f"propfail {cmd}: error: "):
                case.fail(f"{line}: exit {rc} without a last stderr line `propfail {cmd}: error: ...`: {stderr[-400:]!r}")
            elif rc == 2 and len(lines) != 1:
                case.fail(f"{line}: a usage error of {len(lines)} stderr lines, expected one: {stderr[-600:]!r}")
        if rc != 0 and left:
            case.fail(f"{line}: exit {rc} left {left[:8]} behind in the working folder")
        if c["end"] == "help" and rc == 0 and left:
            case.fail(f"{line}: --help wrote {left[:8]}")


RUNNERS = {"selftest": run_selftest, "airframe": run_airframe, "long": run_long, "sb3": run_sb3, "lanes": run_lanes, "vehicle": run_vehicle, "env": run_env, "truncation": run_truncation, "threads": run_threads, "analysis": run_analysis,
           "policy": run_policy, "schedule": run_schedule, "randomisation": run_randomisation, "delay": run_delay,
           "render": run_render, "policy_folder": run_policy_folder, "cli": run_cli}


def run_case(c: dict[str, Any]) -> dict[str, Any]:
    case = Case()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            RUNNERS[c["kind"]](case, c)
    except BaseException as e:  # noqa: BLE001
        tb = traceback.format_exc(limit=6)
        case.fail(f"unexpected {_exc(e)} escaped the case\n{tb}")
    return {"violations": case.violations, "calls": case.calls, "digest": case.digest}


def _read_exact(f, n: int) -> bytes:
    buf = b""
    while len(buf) < n:
        chunk = f.read(n - len(buf))
        if not chunk:
            raise EOFError
        buf += chunk
    return buf


def main() -> None:
    limit = int(os.environ.get("PROPFAIL_FUZZ_MEMORY", str(6 << 30)))
    try:
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    except (ImportError, ValueError, OSError):
        pass
    out_fd = os.dup(1)
    os.dup2(2, 1)  # anything printed goes to stderr, the protocol keeps its own pipe
    inp = os.fdopen(0, "rb", buffering=0)
    out = os.fdopen(out_fd, "wb", buffering=0)
    import propfail  # noqa: F401  (import once, before the first case)

    out.write(b"RDY!")
    while True:
        try:
            (n,) = struct.unpack("<I", _read_exact(inp, 4))
        except EOFError:
            return
        c = pickle.loads(_read_exact(inp, n))
        res = pickle.dumps(run_case(c))
        out.write(struct.pack("<I", len(res)) + res)


if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    main()
