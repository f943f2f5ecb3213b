"""Hypothesis strategies for the fuzz cases: plain picklable data (floats, ints, strings,
tuples, lists, dicts, numpy scalars and arrays) with a tag saying what the product must do
with each value (see `_fuzz_worker`: valid, type, value, error, maybe).

Values are generated in the test process; the worker builds the objects. A keyword value is
a pair ``(value, tag)``; an env case mutates up to three keywords of a registered task."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import strategies as st

from _fuzz_worker import ERROR, MAYBE, TYPE, VALID, VALUE

NAN, INF = float("nan"), float("inf")

SPECIAL = [0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 10.0, 100.0, 1e-3, 1e3, 1e-9, 1e9, 1e15, 1e-15, 1e-300, 5e-324, 1e300,
           1.7976931348623157e308, -1e300, 3.5e38, 2.0 ** 63, 2.0 ** 64]
NONFINITE = [NAN, INF, -INF]
WRONG_TYPES = ["1.0", "abc", "", [1.0], {"a": 1.0}, 1 + 2j, b"1", {}]


def log_floats(lo: int = -30, hi: int = 30) -> st.SearchStrategy[float]:
    return st.builds(lambda m, e: m * 10.0 ** e, st.floats(-10.0, 10.0, allow_nan=False), st.integers(lo, hi))


def finite_floats() -> st.SearchStrategy[float]:
    return st.one_of(st.sampled_from(SPECIAL), log_floats(), st.floats(allow_nan=False, allow_infinity=False),
                     st.floats(-10.0, 10.0))


@st.composite
def number(draw, domain: str = "pos", optional: bool = False, integral: bool = False):
    """A float keyword value with its tag. domain 'pos': >= 0 (0 may still be rejected),
    'any': any finite; 'posint': integer >= 1."""
    kind = draw(st.sampled_from(["float"] * 7 + ["nonfinite", "wrongtype", "bool", "none", "npint"]))
    if kind == "none":
        return None, (VALID if optional else TYPE)
    if kind == "bool":
        return draw(st.sampled_from([True, False, np.bool_(True)])), TYPE
    if kind == "wrongtype":
        return draw(st.sampled_from(WRONG_TYPES)), TYPE
    if kind == "nonfinite":
        x = draw(st.sampled_from(NONFINITE))
        return draw(st.sampled_from([x, np.float64(x), np.float32(x)])), VALUE
    if kind == "npint":
        i = draw(st.integers(-5, 10 ** 6))
        v = draw(st.sampled_from([i, np.int64(i), np.int32(max(min(i, 2 ** 31 - 1), -2 ** 31))]))
        x = float(int(v))
    else:
        x = draw(finite_floats())
        rep = draw(st.sampled_from(["py", "np64", "np32"]))
        if rep == "np64":
            v = np.float64(x)
        elif rep == "np32" and abs(x) < 3e38:
            v = np.float32(x)
            x = float(v)
        else:
            v = x
    if domain == "any":
        return v, VALID
    if x < 0:
        return v, VALUE
    return v, VALID


@st.composite
def count(draw, optional: bool = True):
    """An int keyword (max_episode_steps): >= 1."""
    kind = draw(st.sampled_from(["small"] * 5 + ["big", "bad", "float", "wrongtype", "none"]))
    if kind == "none":
        return None, (VALID if optional else TYPE)
    if kind == "small":
        i = draw(st.integers(1, 3000))
        return draw(st.sampled_from([i, np.int64(i), np.uint32(i)])), VALID
    if kind == "big":
        i = draw(st.sampled_from([2 ** 31, 2 ** 32, 2 ** 53 + 1, 2 ** 63 - 1, 2 ** 63, 2 ** 64 - 1, 2 ** 64, 10 ** 30, 10 ** 100]))
        return i, (VALUE if i >= 2 ** 64 else MAYBE)
    if kind == "bad":
        return draw(st.sampled_from([0, -1, -(2 ** 63), -(10 ** 30)])), VALUE
    if kind == "float":
        x = draw(st.sampled_from([2.5, 100.0, 1e300, NAN, INF, -1.0]))
        return x, (MAYBE if x == 100.0 else ERROR)
    return draw(st.sampled_from(WRONG_TYPES + [True])), TYPE


@st.composite
def vec3(draw, domain: str = "any", optional: bool = False):
    kind = draw(st.sampled_from(["ok"] * 6 + ["nonfinite", "length", "scalar", "wrongelem", "string", "none"]))
    if kind == "none":
        return None, (VALID if optional else TYPE)
    if kind == "string":
        return "abc", TYPE
    if kind == "scalar":
        return draw(st.floats(0.5, 5.0)), ERROR
    if kind == "length":
        n = draw(st.sampled_from([0, 1, 2, 4, 5]))
        return tuple(1.0 for _ in range(n)), VALUE
    xs = [draw(number(domain)) for _ in range(3)]
    vals = [v for v, _ in xs]
    tags = [t for _, t in xs]
    if kind == "nonfinite":
        i = draw(st.integers(0, 2))
        vals[i] = draw(st.sampled_from(NONFINITE))
        tags[i] = VALUE
    if kind == "wrongelem":
        i = draw(st.integers(0, 2))
        vals[i] = draw(st.sampled_from(["x", None, [1.0]]))
        tags[i] = TYPE
    if TYPE in tags:
        tag = TYPE
    elif VALUE in tags:
        tag = VALUE
    else:
        tag = VALID
    form = draw(st.sampled_from(["tuple", "list", "array"]))
    if form == "array" and tag == VALID:
        return np.asarray([float(v) for v in vals]), tag
    return (tuple(vals) if form == "tuple" else list(vals)), tag


@st.composite
def range_kw(draw, domain: str = "pos", optional: bool = False):
    """A value or a (lo, hi) pair (`optional`: or None, the keyword's default)."""
    kind = draw(st.sampled_from(["value", "value", "pair", "pair", "reversed", "length", "wrongelem"]))
    if kind == "value":
        v, tag = draw(number(domain, optional=optional))
        # A list among the wrong scalars is, for a range keyword, a pair of the wrong length.
        return (v, VALUE) if isinstance(v, list) else (v, tag)
    if kind == "length":
        return tuple(1.0 for _ in range(draw(st.sampled_from([0, 1, 3])))), VALUE
    if kind == "wrongelem":
        return (1.0, "x"), TYPE
    (a, ta), (b, tb) = draw(number(domain)), draw(number(domain))
    if TYPE in (ta, tb):
        return (a, b), TYPE
    if VALUE in (ta, tb):
        return (a, b), VALUE
    lo, hi = sorted([float(a), float(b)])
    if kind == "reversed":
        return ((hi, lo), VALUE) if hi > lo else ((lo, hi), VALID)
    return (lo, hi), VALID


def enum_kw(valid: list[str]):
    return st.one_of(
        st.sampled_from(valid).map(lambda s: (s, VALID)),
        st.sampled_from(["", "PAPER ", "nope", "Crash", "hover2"]).map(lambda s: (s, VALUE)),
        st.sampled_from([1, 1.0, None, ["paper"], True]).map(lambda s: (s, TYPE)),
    )


def bool_kw():
    return st.one_of(
        st.sampled_from([True, False, np.bool_(True), np.bool_(False)]).map(lambda b: (b, VALID)),
        st.sampled_from([0, 1]).map(lambda b: (b, MAYBE)),
        st.sampled_from(["yes", "True", None, 0.5, [True]]).map(lambda b: (b, TYPE)),
    )


LOST_VALID = [(), (1,), (2,), (3,), (4,), (1, 3), (2, 4), (1, 2), (2, 3, 4), (1, 2, 3), (1, 3, 4), (1, 2, 4)]
LOST_LQR = [(1,), (2,), (3,), (4,), (1, 3), (2, 4), (2, 3, 4), (1, 2, 3), (1, 3, 4), (1, 2, 4)]


def lost_kw(sets=LOST_VALID):
    return st.one_of(
        st.sampled_from(sets).map(lambda t: (t, VALID)),
        st.sampled_from(sets).map(lambda t: (list(t), VALID)),
        st.sampled_from([(5,), (0,), (1, 1), (-1,), (1, 2, 3, 4), (4, 4, 4), (2 ** 64,), 7, -3]).map(lambda t: (t, VALUE)),
        st.sampled_from([(1.5,), ("1",), "12", 4.0, ([1],), None, {"a": 1}, (True,)]).map(lambda t: (t, TYPE)),
    )


VEHICLE_FIELDS = {"mass": "pos", "arm_length": "pos", "kappa_f": "pos", "kappa_tau": "pos", "gamma": "pos",
                  "f_min": "pos", "f_max": "pos", "sigma_mot": "pos", "gravity": "pos"}


@st.composite
def vehicle_dict(draw, f_max: float | None = None):
    """Overrides of the paper's vehicle, with their combined tag."""
    keys = draw(st.lists(st.sampled_from(sorted(VEHICLE_FIELDS) + ["inertia_total", "prop_inertia"]), max_size=3, unique=True))
    d, tags = {}, []
    if f_max is not None:
        d["f_max"] = f_max
    for k in keys:
        if k == "inertia_total":
            v, t = draw(vec3("pos"))
        elif k == "prop_inertia":
            v, t = draw(st.one_of(st.tuples(st.floats(0, 1e-3), st.floats(0, 1e-3)).map(lambda x: (x, VALID)),
                                  st.just(((1e-5,), VALUE)), st.just(((-1e-5, 1e-5), VALUE))))
        else:
            v, t = draw(number(VEHICLE_FIELDS[k]))
        d[k] = v
        tags.append(t)
    if draw(st.integers(0, 20)) == 0:
        d["mas"] = 0.5
        tags.append(VALUE)
    return d, combine(tags)


def combine(tags: list[str], strict: bool = False) -> str:
    """The tag of a call with several generated arguments. One bad argument: its tag, unless
    (`strict`) another argument is not plainly valid either (then the call may fail on that one
    first, and only 'error' is required)."""
    bad = [t for t in tags if t in (TYPE, VALUE, ERROR)]
    if len(bad) == 1 and strict and any(t == MAYBE for t in tags):
        return ERROR
    if len(bad) == 1:
        return bad[0]
    if bad:
        return ERROR
    return MAYBE if MAYBE in tags else VALID


@st.composite
def vehicle_kw(draw):
    kind = draw(st.sampled_from(["paper", "dict", "dict", "object", "badname", "wrongtype"]))
    if kind == "paper":
        return "paper", VALID
    if kind == "badname":
        return draw(st.sampled_from(["hummingbird", "", "Paper"])), VALUE
    if kind == "wrongtype":
        return draw(st.sampled_from([1, 1.0, ["paper"], None, True])), TYPE
    d, tag = draw(vehicle_dict())
    return (("__vehicle__", d) if kind == "object" else d), tag


REWARD_KEYS = ["alive", "pos", "vel", "tilt", "action", "crash", "pos_clip", "vel_clip"]


@st.composite
def reward_kw(draw):
    kind = draw(st.sampled_from(["dict", "dict", "dict", "none", "unknown", "wrongtype", "wrongvalue"]))
    if kind == "none":
        return None, VALID
    if kind == "wrongtype":
        return draw(st.sampled_from([1.0, "pos", [("pos", 1.0)], True])), TYPE
    keys = draw(st.lists(st.sampled_from(REWARD_KEYS), max_size=3, unique=True))
    d, tags = {}, []
    for k in keys:
        v, t = draw(number("any"))
        d[k] = v
        tags.append(t)
    if kind == "unknown":
        d["bogus"] = 1.0
        tags.append(VALUE)
    if kind == "wrongvalue":
        d["alive"] = draw(st.sampled_from(["1", None, [1.0]]))
        tags.append(TYPE)
    return d, combine(tags)


@st.composite
def failures_kw(draw):
    """Failure events [{time, propeller, effectiveness}] or a draw {case, time, gap}."""
    kind = draw(st.sampled_from(["none", "events", "events", "draw", "draw", "bad_event", "bad_draw", "wrongtype"]))
    if kind == "none":
        return None, VALID
    if kind == "wrongtype":
        return draw(st.sampled_from(["any-one", 4, [4], [("time", 1.0)], True])), TYPE
    if kind in ("events", "bad_event"):
        events, tags = [], []
        for _ in range(draw(st.integers(1, 3))):
            (t, tt) = draw(number("pos"))
            if t is None:  # None is an absent key there: the event "needs a 'time'", a ValueError
                tt = VALUE
            e = {"time": t, "propeller": draw(st.integers(1, 4)), "effectiveness": draw(st.floats(0.0, 1.0))}
            events.append(e)
            tags.append(tt)
        if kind == "bad_event":
            k, v, t = draw(st.sampled_from([("propeller", 5, VALUE), ("propeller", 0, VALUE), ("propeller", 1.5, TYPE),
                                             ("effectiveness", 1.5, VALUE), ("effectiveness", -0.1, VALUE),
                                             ("effectiveness", NAN, VALUE), ("time", NAN, VALUE), ("time", -1.0, VALUE),
                                             ("time", "2", TYPE), ("bogus", 1.0, VALUE)]))
            events[0][k] = v
            tags.append(t)
        return events, combine(tags)
    d = {"case": draw(st.sampled_from(["any-one", "any-opposing-pair", "any-three", "successive", "any-one-or-pair", "any"])),
         "time": sorted([draw(st.floats(0.0, 5.0)), draw(st.floats(0.0, 5.0))])}
    if draw(st.booleans()):
        d["gap"] = sorted([draw(st.floats(0.0, 2.0)), draw(st.floats(0.0, 2.0))])
    mixture = {"any-one-or-pair": ["any-one", "any-opposing-pair"],
               "any": ["any-one", "any-opposing-pair", "any-three", "successive"]}.get(d["case"])
    if mixture and draw(st.booleans()):
        d["weights"] = {c: draw(st.floats(0.1, 10.0)) for c in draw(st.lists(st.sampled_from(mixture), unique=True))}
    if kind == "bad_draw":
        k, v, t = draw(st.sampled_from([("case", "any-two", VALUE), ("case", 3, TYPE), ("time", [2.0, 1.0], VALUE),
                                         ("time", [NAN, 1.0], VALUE), ("time", [1.0], VALUE), ("gap", [-1.0, 1.0], VALUE),
                                         ("time", "soon", TYPE), ("extra", 1, VALUE),
                                         ("weights", {"bogus-case": 1.0}, VALUE), ("weights", {"any-one": -1.0}, VALUE),
                                         ("weights", {"any-one": NAN}, VALUE), ("weights", [1.0, 2.0], TYPE)]))
        d[k] = v
        return d, t
    return d, VALID


SENSOR_FIELDS = ["pos_std", "pos_drift", "vel_std", "att_std", "gyro_std", "gyro_bias_std", "gyro_bias_walk", "gyro_range"]


@st.composite
def sensors_kw(draw):
    kind = draw(st.sampled_from(["preset", "preset", "dict", "dict", "badname", "unknown", "wrongtype"]))
    if kind == "preset":
        return draw(st.sampled_from(["ideal", "mocap", "onboard"])), VALID
    if kind == "badname":
        return draw(st.sampled_from(["perfect", "", "MOCAP"])), VALUE
    if kind == "wrongtype":
        return draw(st.sampled_from([1, None, ["mocap"], True])), TYPE
    d, tags = {}, []
    if draw(st.booleans()):
        d["preset"] = draw(st.sampled_from(["ideal", "mocap", "onboard"]))
    for k in draw(st.lists(st.sampled_from(SENSOR_FIELDS), max_size=3, unique=True)):
        v, t = draw(number("pos"))
        d[k] = v
        tags.append(t)
    if kind == "unknown":
        d["lidar_std"] = 0.1
        tags.append(VALUE)
    return d, combine(tags)


@st.composite
def wind_kw(draw):
    kind = draw(st.sampled_from(["none", "dict", "dict", "unknown", "wrongtype"]))
    if kind == "none":
        return None, VALID
    if kind == "wrongtype":
        return draw(st.sampled_from([1.0, "gusty", [1.0, 0.0, 0.0], True])), TYPE
    d, tags = {}, []
    for k in draw(st.lists(st.sampled_from(["mean", "gust_std", "gust_time"]), max_size=3, unique=True)):
        # None reads as absent (the field's default), as every optional key of a dict keyword
        v, t = draw(vec3("any", optional=True)) if k == "mean" else draw(number("pos", optional=True))
        d[k] = v
        tags.append(t)
    if kind == "unknown":
        d["direction"] = 1.0
        tags.append(VALUE)
    return d, combine(tags)


def thrust_loss_kw():
    # a string is a preset name: an unknown one (also "1.0" among the wrong types) is a ValueError
    coefficient = number("pos").map(lambda vt: (vt[0], VALUE) if isinstance(vt[0], str) else vt)
    return st.one_of(coefficient, st.just(("paper", VALID)), st.sampled_from(["Paper", "none"]).map(lambda s: (s, VALUE)))


def kw_strategies():
    pos = lambda: number("pos")  # noqa: E731
    return {
        "lost": lost_kw(),
        "failure_time": pos(),
        "vehicle": vehicle_kw(),
        "f_max": range_kw("pos", optional=True),  # a value or a per-episode range
        "control_hz": pos(),
        "physics_dt": pos(),
        "start_height": pos(),
        "episode_seconds": pos(),
        "max_episode_steps": count(),
        "setpoint": vec3("any", optional=True),
        "start": enum_kw(["hover", "periodic"]),
        "periodic_rho": pos(),
        "start_offset": vec3("any"),
        "start_yaw_rate": range_kw("any"),
        "init_pos_max": pos(),
        "init_tilt_max": pos(),
        "init_rate_max": pos(),
        "init_vel_max": pos(),
        "random_yaw": bool_kw(),
        "mass_scale": range_kw("pos"),
        "inertia_scale": range_kw("pos"),
        "reward": reward_kw(),
        "bounds": vec3("pos"),
        "max_body_rate": pos(),
        "linear_drag": pos(),
        "rotational_damping": pos(),
        "rigid_body": enum_kw(["paper", "exact"]),
        "ground": enum_kw(["crash", "contact"]),
        "max_landing_speed": pos(),
        "failures": failures_kw(),
        "observe_failure": enum_kw(["mask", "none"]),
        "sensors": sensors_kw(),
        "obs_delay": pos(),
        "action_delay": pos(),
        "motor_time_scale": range_kw("pos"),
        "kappa_f_scale": range_kw("pos"),
        "arm_length_scale": range_kw("pos"),
        "com_offset_max": pos(),
        "wind": wind_kw(),
        "thrust_loss": thrust_loss_kw(),
    }


KW = kw_strategies()
SUBNAMES = {"vehicle": tuple(VEHICLE_FIELDS) + ("inertia_total", "prop_inertia", "mas"), "reward": tuple(REWARD_KEYS) + ("bogus",),
            "failures": ("time", "propeller", "effectiveness", "case", "gap", "bogus", "extra"),
            "sensors": tuple(SENSOR_FIELDS) + ("preset", "lidar_std"), "wind": ("mean", "gust_std", "gust_time", "direction")}
KEYWORDS = sorted(KW)


@st.composite
def mutations(draw, max_keys: int = 3, gym_make: bool = False):
    """Up to `max_keys` keywords with generated values; -> (kwargs, tag, names).

    `gym_make`: the keywords go through `gymnasium.make`, whose own `TimeLimit` takes only a
    Python int for `max_episode_steps` (a numpy integer is its TypeError, for every env)."""
    keys = draw(st.lists(st.sampled_from(KEYWORDS), max_size=max_keys, unique=True))
    kw, tags, bad = {}, [], []
    for k in keys:
        v, t = draw(KW[k])
        if gym_make and k == "max_episode_steps" and isinstance(v, np.integer):
            t = TYPE
        kw[k] = v
        tags.append(t)
        if t in (TYPE, VALUE, ERROR):
            bad.append(k)
            bad.extend(SUBNAMES.get(k, ()))  # a message may name the field inside
    if draw(st.integers(0, 30)) == 0:
        kw["not_a_setting"] = 1.0
        tags.append(TYPE)
        bad.append("not_a_setting")
    return kw, combine(tags, strict=True), tuple(bad)


@st.composite
def valid_mutations(draw, max_keys: int = 3):
    """Up to `max_keys` keywords with values tagged valid (which the validator may still
    reject as a combination): settings that, when accepted, must simulate cleanly."""
    keys = draw(st.lists(st.sampled_from(KEYWORDS), max_size=max_keys, unique=True))
    kw = {}
    for k in keys:
        for _ in range(8):
            v, t = draw(KW[k])
            if t == VALID:
                kw[k] = v
                break
    return kw


def task_ids():
    from propfail.envs.tasks import TASKS

    return sorted(TASKS)


# ----------------------------------------------------------------------------- env ops


@st.composite
def action(draw, n: int | None):
    shape = (4,) if n is None else (n, 4)
    kind = draw(st.sampled_from(["ok"] * 8 + ["wide", "nonfinite", "shape", "dtype", "list", "wrongtype"]))
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
    a = rng.uniform(-1, 1, shape)
    if kind == "ok":
        return a.astype(draw(st.sampled_from([np.float32, np.float64]))), VALID
    if kind == "wide":
        a[np.unravel_index(draw(st.integers(0, a.size - 1)), shape)] = draw(st.sampled_from([1e30, -1e30, 3e38, -1e300, 5.0]))
        return a, VALID
    if kind == "list":
        return a.tolist(), VALID
    if kind == "nonfinite":
        a = a.astype(draw(st.sampled_from([np.float32, np.float64])))
        a[np.unravel_index(draw(st.integers(0, a.size - 1)), shape)] = draw(st.sampled_from(NONFINITE))
        return a, VALUE
    if kind == "shape":
        bad = draw(st.sampled_from([(), (3,), (5,), (1, 4), (4, 1), (2, 4), (0, 4), (4, 4), (3, 4, 1), (12,)]))
        if bad == shape:
            bad = (5,)
        return np.zeros(bad, dtype=np.float32), VALUE
    if kind == "dtype":
        dt = draw(st.sampled_from(["int64", "int32", "uint8", "bool", "complex128", "object", "float16"]))
        if dt == "float16":
            return a.astype(dt), MAYBE
        return a.astype(dt), ERROR
    return draw(st.sampled_from([None, "abc", {"a": 1}, 0.5])), ERROR


@st.composite
def seed(draw, n: int | None):
    kind = draw(st.sampled_from(["ok"] * 4 + ["none", "neg", "big", "float", "wrongtype"] + (["list", "badlist", "listlen"] * 2 if n else [])))
    if kind == "ok":
        i = draw(st.integers(0, 2 ** 64 - 1))
        return draw(st.sampled_from([i, np.uint64(i)] + ([np.int64(i)] if i < 2 ** 63 else []))), VALID
    if kind == "none":
        return None, VALID
    if kind == "neg":
        return draw(st.integers(-(2 ** 70), -1)), VALUE
    if kind == "big":
        return draw(st.integers(2 ** 64, 2 ** 200)), MAYBE
    if kind == "float":
        return draw(st.sampled_from([1.0, 1.5, NAN, INF])), ERROR
    if kind == "wrongtype":
        return draw(st.sampled_from(["7", "x", b"1", {"a": 1}, True, 1 + 1j])), TYPE
    assert n is not None
    seeds = [draw(st.integers(0, 2 ** 63)) for _ in range(n)]
    if kind == "list":
        return draw(st.sampled_from([seeds, tuple(seeds), np.asarray(seeds, dtype=np.uint64)])), VALID
    if kind == "listlen":
        return seeds + [1] if draw(st.booleans()) else seeds[:-1], VALUE
    i = draw(st.integers(0, n - 1))
    bad, tag = draw(st.sampled_from([("x", TYPE), (-1, VALUE), (1.5, ERROR), (2 ** 64, MAYBE), (None, MAYBE)]))
    seeds[i] = bad
    return seeds, tag


@st.composite
def options(draw, n: int | None):
    kind = draw(st.sampled_from(["absent", "absent", "none", "empty", "unknown", "wrongtype"] + (["mask"] * 3 + ["badmask"] * 2 if n else [])))
    if kind == "absent":
        return "__absent__", VALID
    if kind == "none":
        return None, VALID
    if kind == "empty":
        return {}, VALID
    if kind == "unknown":
        return {"foo": 1}, MAYBE
    if kind == "wrongtype":
        return draw(st.sampled_from([5, "reset_mask", [1, 2]])), ERROR
    assert n is not None
    if kind == "mask":
        return {"reset_mask": np.asarray(draw(st.lists(st.booleans(), min_size=n, max_size=n)), dtype=bool)}, VALID
    bad, tag = draw(st.sampled_from([
        (np.ones(n + 1, bool), VALUE), (np.ones(max(n - 1, 0), bool), VALUE), (np.ones((n, 1), bool), VALUE),
        (np.ones(n, dtype=np.float64) * 0.5, ERROR), (["x"] * n, TYPE), (np.ones(n, dtype=np.int64), MAYBE), (None, MAYBE),
    ]))
    return {"reset_mask": bad}, tag


@st.composite
def env_op(draw, n: int | None):
    kind = draw(st.sampled_from(["step"] * 8 + ["reset"] * 3 + ["setpoint", "state", "pickle", "copy", "deepcopy", "render"]))
    if kind == "step":
        a, t = draw(action(n))
        return ("step", a, t)
    if kind == "reset":
        (s, ts), (o, to) = draw(seed(n)), draw(options(n))
        return ("reset", s, o, combine([ts, to], strict=True))
    if kind == "setpoint":
        (sp, t1) = draw(vec3("any"))
        idx, t2 = draw(env_index(n))
        # two generated arguments, either may be checked first: only 'error' is required
        return ("set_setpoint", sp, idx, ERROR if combine([t1, t2]) in (TYPE, VALUE, ERROR) else combine([t1, t2]))
    if kind == "state":
        k = draw(st.integers(0, 16))
        val, t1 = draw(st.one_of(finite_floats().map(lambda x: (x, MAYBE)), st.sampled_from(NONFINITE).map(lambda x: (x, VALUE))))
        state = ("cur", k, val)
        if draw(st.integers(0, 5)) == 0:
            state, t1 = draw(st.sampled_from([([0.0] * 16, VALUE), ([0.0] * 18, VALUE), ("abc", TYPE), (None, TYPE)]))
        idx, t2 = draw(env_index(n, optional=False))
        return ("set_state", state, idx, ERROR if combine([t1, t2]) in (TYPE, VALUE, ERROR) else combine([t1, t2]))
    return (kind,)


@st.composite
def env_index(draw, n: int | None, optional: bool = True):
    m = 1 if n is None else n
    return draw(st.one_of(
        st.integers(0, m - 1).map(lambda i: (i, VALID)),
        st.just((None, VALID if optional else TYPE)),
        st.sampled_from([m, m + 5, 2 ** 64, 2 ** 70]).map(lambda i: (i, VALUE)),
        st.sampled_from([-1, -(2 ** 63)]).map(lambda i: (i, ERROR)),
        st.sampled_from(["0", 0.0, 1.5]).map(lambda i: (i, TYPE)),
    ))


@st.composite
def num_envs(draw):
    return draw(st.one_of(
        st.integers(1, 4).map(lambda i: (i, VALID)),
        st.integers(1, 4).map(lambda i: (np.int64(i), VALID)),
        st.sampled_from([0, -1, 10 ** 9, 10 ** 12, 2 ** 63, 2 ** 64, 10 ** 30]).map(lambda i: (i, VALUE)),
        st.sampled_from([2.0, 2.5, "2", None, True, [2]]).map(lambda i: (i, TYPE)),
    ))


@st.composite
def render_extra(draw, via_gym: bool = False):
    """render_mode / render_size, sometimes ('human' is left out: it opens a window). Through
    gym.make a render_mode that is not a string fails inside gymnasium's own make (AttributeError
    on .endswith), before propfail sees it: not generated there."""
    extra, tags, names = {}, [], []
    if draw(st.integers(0, 3)) == 0:
        v, t = draw(st.one_of(
            st.sampled_from([None, "rgb_array"]).map(lambda s: (s, VALID)),
            st.sampled_from(["bogus", "RGB_ARRAY", ""]).map(lambda s: (s, VALUE)),
            *([] if via_gym else [st.sampled_from([1, True, ["rgb_array"]]).map(lambda s: (s, TYPE))]),
        ))
        extra["render_mode"] = v
        tags.append(t)
        names.append("render_mode")
        if draw(st.booleans()):
            v, t = draw(st.one_of(
                st.sampled_from([16, 64, 100, np.int64(32)]).map(lambda s: (s, VALID)),
                st.sampled_from([0, -1, 10 ** 6, 10 ** 12, 2 ** 64]).map(lambda s: (s, VALUE)),
                st.sampled_from(["64", None, 64.5, True, [64]]).map(lambda s: (s, ERROR)),
            ))
            extra["render_size"] = v
            tags.append(t)
            names.append("render_size")
    return extra, tags, names


@st.composite
def vector_extra(draw):
    extra, tags, names = {}, [], []
    if draw(st.booleans()):
        v, t = draw(st.one_of(
            st.sampled_from(["next_step", "same_step", "disabled", "NextStep", "SameStep"]).map(lambda s: (s, VALID)),
            st.sampled_from(["NEXT_STEP", "SAME_STEP", "DISABLED"]).map(lambda s: (("__mode__", s), VALID)),
            st.sampled_from(["sometimes", ""]).map(lambda s: (s, VALUE)),
            st.sampled_from([0, 1.0, None, ["next_step"]]).map(lambda s: (s, ERROR)),
        ))
        extra["autoreset_mode"] = v
        tags.append(t)
        names.append("autoreset_mode")
    if draw(st.booleans()):
        v, t = draw(st.one_of(
            st.sampled_from([None, 1, 2]).map(lambda s: (s, VALID)),
            st.sampled_from([0, -1, 10 ** 6, 2 ** 64]).map(lambda s: (s, VALUE)),
            st.sampled_from([1.5, "2", True]).map(lambda s: (s, TYPE)),
        ))
        extra["num_threads"] = v
        tags.append(t)
        names.append("num_threads")
    return extra, tags, names


# ----------------------------------------------------------------------------- analysis


@st.composite
def matrix(draw, rows: int, cols: int, name: str, kind: str = "any"):
    """(array, tag): an (rows, cols) real matrix at some scale, or a corrupted one."""
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
    scale = 10.0 ** draw(st.sampled_from([0, 0, 0, 1, -1, 3, -3, 10, -10, 100, -100, 150, -150, 300, -300]))
    m = rng.standard_normal((rows, cols))
    if kind == "psd":
        m = m @ m.T
    elif kind == "pd":
        m = m @ m.T + 0.1 * np.eye(rows)
    m = m * scale
    c = draw(st.sampled_from(["ok"] * 6 + ["zero", "entry", "nonfinite", "complex", "shape", "ndim", "dtype", "list"]))
    if c == "zero":
        return np.zeros((rows, cols)), VALID
    if c == "entry":
        m[draw(st.integers(0, rows - 1)), draw(st.integers(0, cols - 1))] = draw(st.sampled_from([1e308, -1e308, 5e-324, 1e200]))
        return m, VALID
    if c == "nonfinite":
        m[draw(st.integers(0, rows - 1)), draw(st.integers(0, cols - 1))] = draw(st.sampled_from(NONFINITE))
        return m, VALUE
    if c == "complex":
        return m + 1j * draw(st.sampled_from([0.0, 1.0])), ERROR
    if c == "shape":
        return np.ones((rows + 1, cols)), VALUE
    if c == "ndim":
        return draw(st.sampled_from([np.ones(rows), np.ones((rows, cols, 1)), np.float64(1.0)])), VALUE
    if c == "dtype":
        return draw(st.sampled_from([np.asarray([["a"] * cols] * rows), np.full((rows, cols), None, dtype=object)])), ERROR
    if c == "list":
        return m.tolist(), VALID
    return m, VALID


SOLUTION_LOST = [(4,), (1,), (2, 4), (1, 3), (2, 3, 4), (1, 2, 3)]


@st.composite
def solution_desc(draw):
    lost = draw(st.sampled_from(SOLUTION_LOST))
    rho = draw(st.sampled_from([None, 0.5, 0.1, 3.0])) if len(lost) == 1 else None
    d, _ = draw(vehicle_dict(f_max=7.6 if len(lost) == 3 else None))
    return ("__solution__", d, lost, rho)


@st.composite
def vehicle_arg(draw, f_max=None):
    kind = draw(st.sampled_from(["v"] * 6 + ["wrong"]))
    if kind == "wrong":
        return draw(st.sampled_from(["paper", {"mass": 0.5}, None, 1.0])), TYPE
    d, _ = draw(vehicle_dict(f_max=f_max))
    return ("__vehicle__", d), VALID  # a bad dict fails while building: allowed there


@st.composite
def state17(draw):
    """A 17-state (position, velocity, unit quaternion, body rates, motor speeds), at some scale,
    or a corrupted one."""
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
    x = np.zeros(17)
    x[0:3] = rng.standard_normal(3) * 10.0 ** draw(st.sampled_from([0, 2, 6, 12, 300]))
    x[3:6] = rng.standard_normal(3) * 10.0 ** draw(st.sampled_from([0, 1, 3, 8]))
    q = rng.standard_normal(4)
    x[6:10] = q / np.linalg.norm(q)
    x[10:13] = rng.standard_normal(3) * 10.0 ** draw(st.sampled_from([0, 1, 2, 3, 5]))
    x[13:17] = np.array([-1, 1, -1, 1]) * rng.uniform(0, 1000, 4) * draw(st.sampled_from([1.0, 1.0, 10.0, 1e6]))
    kind = draw(st.sampled_from(["ok"] * 5 + ["nonfinite", "length", "wrongtype", "quat"]))
    if kind == "nonfinite":
        x[draw(st.integers(0, 16))] = draw(st.sampled_from(NONFINITE))
        return x, VALUE
    if kind == "length":
        return x[: draw(st.sampled_from([0, 13, 16]))], VALUE
    if kind == "wrongtype":
        return draw(st.sampled_from(["abc", None, [[0.0] * 17]])), ERROR
    if kind == "quat":
        x[6:10] = draw(st.sampled_from([[0.0, 0.0, 0.0, 0.0], [2.0, 0.0, 0.0, 0.0]]))
        return x, MAYBE
    return (x.tolist() if draw(st.booleans()) else x), VALID


@st.composite
def core_case(draw):
    """The core's own dynamics functions (`propfail._core.derivative` / `rk4`)."""
    fn = draw(st.sampled_from(["derivative", "rk4"]))
    args, tags, names = [], [], []

    def add(value_tag, name):
        v, t = value_tag
        args.append(v)
        tags.append(t)
        if t in (TYPE, VALUE, ERROR):
            names.append(name)

    add(draw(vehicle_arg()), "vehicle")
    add(draw(state17()), "state")
    cmd = draw(st.one_of(st.lists(st.floats(-2000, 2000), min_size=4, max_size=4).map(lambda x: (x, VALID)),
                         st.sampled_from([([NAN, 0.0, 0.0, 0.0], VALUE), ([1.0, 2.0], VALUE), ("abcd", ERROR),
                                          ([1e300, 0.0, 0.0, 0.0], MAYBE)])))
    add(cmd, "speed_cmd")
    if fn == "rk4":
        add(draw(number("pos")), "dt")
    kwargs = {}
    if draw(st.booleans()):
        v, t = draw(enum_kw(["paper", "exact"]))
        kwargs["rigid_body"] = v
        tags.append(t)
        if t in (TYPE, VALUE, ERROR):
            names.append("rigid_body")
    if draw(st.booleans()):
        v, t = draw(number("pos"))
        kwargs[draw(st.sampled_from(["linear_drag", "rotational_damping"]))] = v
        tags.append(t)
        names.extend(["linear_drag", "rotational_damping"] if t in (TYPE, VALUE, ERROR) else [])
    others = ("vehicle", "state", "speed_cmd", "dt", "rigid_body", "linear_drag", "rotational_damping", "state17") + SUBNAMES["vehicle"]
    return {"kind": "analysis", "fn": "core." + fn, "args": args, "kwargs": kwargs, "tag": combine(tags, strict=True),
            "names": tuple(names), "others": others}


@st.composite
def analysis_case(draw):
    fn = draw(st.sampled_from([
        "periodic_solution", "rho_sweep", "input_map", "paper_costs", "reduced_attitude_model", "model_difference",
        "uncontrollable_conditions", "coupling_constant", "controllability_matrix", "controllability_rank",
        "controllable", "is_stabilisable", "extended_model", "solve_care", "solve_dare", "riccati_residual",
        "discretize", "lqr", "lqr_gain", "paper_design",
    ]))
    args, kwargs, tags, names = [], {}, [], []

    def add(value_tag, name, kw=None):
        v, t = value_tag
        if kw is None:
            args.append(v)
        else:
            kwargs[kw] = v
        tags.append(t)
        if t in (TYPE, VALUE, ERROR):
            names.append(name)

    if fn in ("periodic_solution", "paper_design"):
        lost, tl = draw(lost_kw(LOST_LQR))
        add(draw(vehicle_arg(7.6 if isinstance(lost, tuple) and len(lost) == 3 else None)), "vehicle")
        add((lost, tl), "lost")
        add(draw(number("pos", optional=True)), "rho")
        if fn == "paper_design":
            add(draw(number("pos", optional=True)), "dt")
            add(draw(bool_kw()), "exact")
        # rho with two or three lost is an error, documented
        if len(tags) > 2 and args[2] is not None and isinstance(lost, tuple) and len(lost) > 1 and tl == VALID:
            tags.append(MAYBE)
    elif fn == "rho_sweep":
        add(draw(vehicle_arg()), "vehicle")
        rhos = draw(st.lists(st.one_of(log_floats(-3, 3).map(abs), st.sampled_from([2.0, 0.0, NAN, INF, -1.0])), max_size=8))
        args.append(rhos)
        tags.append(VALID if all(math.isfinite(r) and r > 0 for r in rhos) else MAYBE)
        add(draw(lost_kw([(1,), (2,), (3,), (4,)])), "lost")
    elif fn in ("input_map", "paper_costs"):
        add(draw(lost_kw(LOST_LQR)), "lost")
    elif fn in ("reduced_attitude_model", "model_difference", "uncontrollable_conditions"):
        add(draw(vehicle_arg()), "vehicle")
        add(draw(st.one_of(solution_desc().map(lambda s: (s, VALID)),
                           st.sampled_from([None, "sol", 1.0]).map(lambda s: (s, TYPE)))), "solution")
        if fn == "reduced_attitude_model":
            add(draw(bool_kw()), "exact")
            add(draw(enum_kw(["paper", "exact"])), "rigid_body")
    elif fn == "coupling_constant":
        add(draw(vehicle_arg()), "vehicle")
        add(draw(number("any")), "r_bar")
        add(draw(number("any")), "omega_sum")
        add(draw(bool_kw()), "as_printed")
    else:
        n, m = draw(st.integers(1, 7)), draw(st.integers(1, 3))
        if draw(st.integers(0, 15)) == 0:  # now and then a large system (iteration caps, cost)
            n, m = draw(st.sampled_from([(20, 2), (40, 4), (64, 8)]))
        if fn == "extended_model":
            # a Vehicle or sigma_mot itself: vehicle_arg's "wrong" 1.0 is a valid sigma_mot here
            v, t = draw(st.one_of(number("pos"), vehicle_arg()))
            add((v, VALID) if type(v) is float and t == TYPE else (v, t), "sigma_mot")
        add(draw(matrix(n, n, "A")), "A")
        add(draw(matrix(n, m, "B")), "B")
        if fn in ("solve_care", "solve_dare", "riccati_residual", "lqr", "lqr_gain"):
            add(draw(matrix(n, n, "Q", "psd")), "Q")
            add(draw(matrix(m, m, "R", "pd")), "R")
        if fn == "riccati_residual":
            add(draw(matrix(n, n, "P", "psd")), "P")
            add(draw(bool_kw()), "discrete")
        if fn == "controllability_rank":
            add(draw(number("pos", optional=True)), "tol")
        if fn == "is_stabilisable":
            add(draw(bool_kw()), "discrete")
        if fn == "discretize":
            add(draw(number("pos")), "dt")
        if fn in ("lqr", "lqr_gain"):
            add(draw(number("pos", optional=True)), "dt")
    tag = combine(tags)
    others = ("vehicle", "lost", "rho", "dt", "exact", "solution", "rigid_body", "r_bar", "omega_sum", "A", "B", "Q", "R",
              "P", "tol", "discrete", "sigma_mot") + SUBNAMES["vehicle"]
    return {"kind": "analysis", "fn": fn, "args": args, "kwargs": kwargs, "tag": tag, "names": tuple(names),
            "others": others}


# ----------------------------------------------------------------------------- policies

LQR_OPTIONS = {"outer_hz": "pos", "zeta": "pos", "omega_n": "pos", "q_rates": "pos", "r_input": "pos", "rho": "pos",
               "spin_up_rate": "pos", "spin_up_bandwidth": "pos", "spin_up_thrust_max": "pos", "max_tilt": "pos"}


@st.composite
def lqr_options(draw):
    keys = draw(st.lists(st.sampled_from(sorted(LQR_OPTIONS) + ["q_axis", "discrete", "exact_model", "orbit_filter"]),
                         max_size=2, unique=True))
    d, tags = {}, []
    for k in keys:
        if k == "q_axis":
            v, t = draw(st.one_of(st.tuples(st.floats(0.1, 100), st.floats(0.1, 100)).map(lambda x: (list(x), VALID)),
                                  st.just(([1.0], VALUE)), st.just((["a", 1.0], TYPE)), st.just(([NAN, 1.0], VALUE))))
        elif k in ("discrete", "exact_model", "orbit_filter"):
            v, t = draw(bool_kw())
        else:
            v, t = draw(number("pos"))
            if k == "spin_up_thrust_max" and t == VALUE and np.isposinf(v):
                t = VALID  # +inf is the option's default: no cap on the spin-up thrust
        d[k] = v
        tags.append(t)
    if draw(st.integers(0, 20)) == 0:
        d["bogus"] = 1.0
        tags.append(TYPE)
    return d, combine(tags), [k for k, t in zip(list(d), tags) if t in (TYPE, VALUE, ERROR)]


@st.composite
def control_hz(draw):
    return draw(st.one_of(
        st.sampled_from([50.0, 100.0, 200.0, 500.0, 1000.0]).map(lambda x: (x, VALID)),
        st.sampled_from([100, np.float32(100.0), np.int64(200)]).map(lambda x: (x, VALID)),
        st.sampled_from([1e-6, 1e-3, 1.0, 1e4, 1e5, 1e6, 1e9, 1e12, 1e300, 1.7976931348623157e308]).map(lambda x: (x, VALID)),
        st.sampled_from([0.0, -0.0, -100.0, NAN, INF, -INF]).map(lambda x: (x, VALUE)),
        st.sampled_from(["100", None, [100.0], True, 1 + 0j]).map(lambda x: (x, TYPE)),
    ))


@st.composite
def handover_kw(draw):
    """The residual policies' hand-over settings (hold_s, min_yaw_rate, min_up, max_speed)."""
    kind = draw(st.sampled_from(["ok", "ok", "unknown", "wrongtype", "badvalue", "notdict"]))
    if kind == "notdict":
        return draw(st.sampled_from([1.0, "on", [("hold_s", 0.5)]])), TYPE
    d = {k: draw(st.floats(0.0, 30.0)) for k in draw(st.lists(st.sampled_from(["hold_s", "min_yaw_rate", "min_up", "max_speed"]),
                                                                unique=True, min_size=1))}
    if kind == "unknown":
        d["hold"] = 0.5
        return d, VALUE
    if kind == "wrongtype":
        d[next(iter(d))] = draw(st.sampled_from(["0.5", None, [0.5], True]))
        return d, TYPE
    if kind == "badvalue":
        d[next(iter(d))] = draw(st.sampled_from([NAN, -INF]))
        return d, VALUE
    return d, VALID


SAFE_OPTIONS = [{}, {}, {"omega_n": 1.5}, {"zeta": 0.9}, {"discrete": False}, {"orbit_filter": False}, {"q_axis": [10.0, 10.0]}]


RECOVERY_NUMBERS = ["threshold", "threshold_recovering", "relative_threshold", "bias_time", "holdoff", "max_misfit",
                    "integral_gain", "healthy_integral_gain", "integral_limit", "integral_band", "omega_n", "zeta", "max_tilt",
                    "q_rates", "q_yaw_rate", "q_axis", "r_input"]


@st.composite
def recovery_options(draw):
    """Keyword settings of propfail.policies.RecoveryController."""
    keys = draw(st.lists(st.sampled_from(RECOVERY_NUMBERS + ["persist", "thrust_model", "lqr_options"]), max_size=2, unique=True))
    d, tags = {}, []
    for k in keys:
        if k == "persist":
            v, t = draw(st.one_of(st.sampled_from([1, 2, 5, np.int64(3)]).map(lambda x: (x, VALID)),
                                  st.sampled_from([0, -1]).map(lambda x: (x, VALUE)),
                                  st.sampled_from([2.5, "2", None, True]).map(lambda x: (x, TYPE))))
        elif k == "thrust_model":
            v, t = draw(enum_kw(["command", "obs"]))
        elif k == "lqr_options":
            v, t = draw(st.sampled_from([({}, VALID), ({"spin_up_rate": 10.0}, VALID), ({"bogus": 1.0}, TYPE), ("x", TYPE)]))
        else:
            v, t = draw(number("pos"))
        d[k] = v
        tags.append(t)
    return d, combine(tags), [k for k, t in zip(list(d), tags) if t in (TYPE, VALUE, ERROR)]


@st.composite
def nominal_policy_spec(draw):
    """A policy that builds: the ops (predict, reset, pickle) are what is fuzzed."""
    kind = draw(st.sampled_from(["lqr"] * 4 + ["spinup", "learned", "recovery", "planned"]))
    if kind in ("spinup", "planned"):
        lost = (2, 3, 4)
    elif kind == "recovery":  # the env the observations come from: healthy or any lost set
        lost = draw(st.sampled_from([(), (4,), (2, 4), (2, 3, 4)]))
    elif kind == "learned":
        lost = draw(st.sampled_from([(4,), (1,), (2, 4), (1, 3), (2, 3, 4)]))
    else:
        lost = draw(st.sampled_from(LOST_LQR))
    three = len(lost) == 3
    vd = {"f_max": 7.6} if three else {}
    handover = draw(st.one_of(st.none(), handover_kw().filter(lambda h: h[1] == VALID).map(lambda h: h[0]))) \
        if kind == "learned" else None
    # a spin-up law that adapts to the vehicle reads it ADAPT_S in (5 predicts at 50 Hz)
    spin = kind in ("spinup", "planned")  # (the planner flies a spin-up schedule and plans over it)
    adaptive = draw(st.booleans()) if spin else False
    adaptive_inertia = draw(st.booleans()) if spin else False  # (its nominal reading: a flight at control_hz)
    adaptive_inertia_low = draw(st.booleans()) if spin else False
    # a schedule with inertia bands switches laws by the reading (the last band maybe open above)
    bands = draw(st.sampled_from([(), (-0.5,), (-0.5, 0.8, math.inf), (math.inf,)])) if spin else ()
    # the spin-up's memory for each hold and hand-over, and weights varying in time
    hold = draw(st.sampled_from(["position", "velocity", "arrest"])) if kind == "spinup" else "position"
    knotted = draw(st.booleans()) if spin else False
    spin_handover = draw(st.sampled_from(["orbit", "arrest"])) if kind == "spinup" else "orbit"
    return {"kind": kind, "vehicle": vd if kind == "learned" else ("__vehicle__", vd), "lost": lost, "adaptive": adaptive,
            "adaptive_inertia": adaptive_inertia, "adaptive_inertia_low": adaptive_inertia_low, "bands": bands,
            "hold": hold, "knotted": knotted, "spin_handover": spin_handover,
            "control_hz": draw(st.sampled_from([50.0, 100.0, 200.0, 500.0, np.float32(100.0), 100])),
            "options": draw(st.sampled_from(SAFE_OPTIONS)) if kind != "recovery" else {}, "handover": handover, "others": (),
            "tag": VALID, "names": (),
            "obs_lost": lost, "obs_f_max": 7.6 if three else None}


@st.composite
def policy_spec(draw):
    if draw(st.integers(0, 9)) < 6:
        return draw(nominal_policy_spec())
    kind = draw(st.sampled_from(["lqr"] * 6 + ["spinup", "learned", "recovery"]))
    tags, names = [], []
    if kind == "spinup":
        lost, tl = (2, 3, 4), VALID
    else:
        lost, tl = draw(lost_kw(LOST_LQR))
    if kind != "lqr" and tl != VALID:
        lost, tl = (4,), VALID
    if kind == "learned" and len(lost) > 1 and tuple(sorted(lost)) not in ((1, 3), (2, 4)) and len(lost) != 3:
        lost = (4,)
    if kind == "recovery":  # takes no lost set
        lost, tl = (), VALID
    tags.append(tl)
    if tl in (TYPE, VALUE, ERROR):
        names.append("lost")
    three = isinstance(lost, (tuple, list)) and len(lost) == 3
    if draw(st.integers(0, 4)) == 0:
        vd, tv = draw(vehicle_dict(f_max=7.6 if three else None))
        tv = VALID if tv not in (TYPE, VALUE, ERROR) else tv
    else:
        vd, tv = ({"f_max": 7.6} if three else {}), VALID
    vehicle = ("__vehicle__", vd) if kind != "learned" else vd
    if kind != "learned" and draw(st.integers(0, 15)) == 0:
        vehicle, tv = draw(st.sampled_from([("paper", TYPE), ({}, TYPE), (None, TYPE)]))
        names.append("vehicle")
    tags.append(tv)
    if tv in (TYPE, VALUE, ERROR):
        names.extend(("vehicle",) + SUBNAMES["vehicle"])
    hz, th = draw(control_hz())
    tags.append(th)
    if th in (TYPE, VALUE, ERROR):
        names.append("control_hz")
    opts, to, bad = draw(lqr_options() if kind != "recovery" else recovery_options())
    tags.append(to)
    names += bad
    handover = None
    if kind == "learned" and draw(st.booleans()):
        handover, th = draw(handover_kw())
        tags.append(th)
        if th in (TYPE, VALUE, ERROR):
            names.append("handover")
    obs_lost = tuple(lost) if tl == VALID else (4,)
    if kind == "recovery":
        obs_lost = ()
    others = ("vehicle", "lost", "control_hz", "control rate", "control_dt", "physics_dt", "max_episode_steps") + SUBNAMES["vehicle"] + tuple(LQR_OPTIONS) + (
        "q_axis", "discrete", "exact_model", "orbit_filter") + tuple(RECOVERY_NUMBERS) + ("persist", "thrust_model", "lqr_options")
    return {"kind": kind, "vehicle": vehicle, "lost": lost, "control_hz": hz, "options": opts, "others": others,
            "handover": handover,
            "tag": combine(tags), "names": tuple(names), "obs_lost": obs_lost,
            "obs_f_max": 7.6 if len(obs_lost) == 3 else None}


@st.composite
def episode_start(draw, n: int):
    return draw(st.one_of(
        st.just(("__absent__", VALID)), st.just((None, VALID)),
        st.lists(st.booleans(), min_size=n, max_size=n).map(lambda x: (x, VALID)),
        st.lists(st.booleans(), min_size=n, max_size=n).map(lambda x: (np.asarray(x), VALID)),
        st.lists(st.booleans(), min_size=n, max_size=n).map(lambda x: (np.asarray(x, dtype=np.int64), MAYBE)),
        st.sampled_from([[True] * (n + 1), [False] * max(n - 1, 0), np.ones((n, 2), bool)]).map(lambda x: (x, VALUE)),
        st.sampled_from([[0.5] * n, [NAN] * n]).map(lambda x: (x, ERROR)),
        st.sampled_from([["a"] * n, "yes", {"a": 1}]).map(lambda x: (x, TYPE)),
    ))


@st.composite
def policy_op(draw, n: int, single: bool):
    kind = draw(st.sampled_from(["predict"] * 8 + ["reset", "pickle", "deepcopy", "resize"]))
    if kind in ("pickle", "deepcopy"):
        return (kind,)
    if kind == "resize":  # another batch size (fresh memory), then back to n (fresh again)
        return ("resize", draw(st.sampled_from([m for m in (1, 2, 3, 5) if m != n])))
    if kind == "reset":
        mask, t = draw(st.one_of(
            st.just((None, VALID)),
            st.lists(st.booleans(), min_size=n, max_size=n).map(lambda x: (np.asarray(x), VALID)),
            st.sampled_from([np.ones(n + 1, bool), [True] * (n + 2)]).map(lambda x: (x, VALUE)),
            st.sampled_from([["x"] * n, "all"]).map(lambda x: (x, TYPE)),
        ))
        return ("reset", mask, t)
    corrupt, tc = draw(st.one_of(
        st.just((None, VALID)), st.just((None, VALID)), st.just((None, VALID)),
        st.tuples(st.integers(0, 10 ** 4), st.sampled_from(NONFINITE)).map(lambda x: (("set", x), VALUE)),
        st.tuples(st.integers(0, 10 ** 4), st.sampled_from([1e30, -1e30, 3e38, 1e-40, 100.0])).map(lambda x: (("set", x), VALID)),
        st.sampled_from([(25,), (27,), (n, 25), (n, 26, 1), (0, 26), ()]).map(lambda s: (("shape", s), VALUE)),
        st.sampled_from(["float64", "int64", "float16"]).map(lambda d: (("dtype", d), MAYBE)),
        st.sampled_from(["complex128"]).map(lambda d: (("dtype", d), ERROR)),
        st.just((("list", None), VALID)),
    ))
    obs = ("real", n, draw(st.integers(0, 3)), corrupt)
    if draw(st.integers(0, 20)) == 0:
        obs, tc = draw(st.sampled_from([(None, TYPE), ("abc", TYPE), (5.0, VALUE), ({"obs": 1}, TYPE)]))
    es, te = draw(episode_start(n))
    det, td = draw(st.one_of(st.sampled_from(["__absent__"] * 4 + [True, False, np.bool_(False)]).map(lambda d: (d, VALID)),
                             st.sampled_from(["yes", 1, None, 0.0]).map(lambda d: (d, TYPE))))
    return ("predict", obs, es, det, combine([tc, te, td], strict=True))


# ----------------------------------------------------------------------------- second pass: the newer surfaces
# (failure schedules, randomisation keywords, delays against the memory cap, render arguments,
# policy folders, the command line)

SCHEDULE_TIMES = [0.0, 0.0, 0.05, 0.1, 0.2, 0.3]


def schedule_counts(events: list[dict]) -> tuple[int, int, bool]:
    """(most lost at once after each instant's events, the same with an instant's losses applied
    before its restores, whether a propeller gets two values at one instant)."""
    eff = [1.0] * 4
    most_after = most_losses_first = 0
    ambiguous = False
    for t in sorted({e["time"] for e in events}):
        group = [e for e in events if e["time"] == t]
        props = [e["propeller"] for e in group]
        ambiguous |= len(set(props)) < len(props) and len({(e["propeller"], e["effectiveness"]) for e in group}) > len(set(props))
        losses_first = list(eff)
        for e in group:
            if e["effectiveness"] == 0.0:
                losses_first[e["propeller"] - 1] = 0.0
        most_losses_first = max(most_losses_first, sum(x == 0.0 for x in losses_first))
        for e in group:
            eff[e["propeller"] - 1] = e["effectiveness"]
        most_after = max(most_after, sum(x == 0.0 for x in eff))
    return most_after, max(most_losses_first, most_after), ambiguous


@st.composite
def schedule_case(draw):
    """failures= as a list, tuple, iterator, generator or endless iterator of events that lose
    and restore propellers (more than three at once too), or a draw {case, time, gap}; with
    failure_time / lost beside it now and then; through EnvConfig, the single or the vector env."""
    via = draw(st.sampled_from(["config", "single", "single", "vector"]))
    names = ["failures", "time", "propeller", "effectiveness", "case", "gap", "weights"]
    extra, tags = {}, []
    if draw(st.integers(0, 3)) == 0:
        k, v, t = draw(st.sampled_from([("failure_time", 0.0, MAYBE), ("failure_time", 3.0, VALUE), ("failure_time", 0.5, VALUE),
                                         ("lost", (2,), VALUE), ("lost", (), MAYBE)]))
        extra[k] = v
        tags.append(t)
        names += ["failure_time", "lost"]
    if draw(st.integers(0, 4)) == 0:  # a draw
        case = draw(st.sampled_from(["any", "any", "successive", "any-one", "any-three", "any-one-or-pair"]))
        t0 = draw(st.sampled_from([0.0, 0.1, 0.25]))
        d = {"case": case, "time": [t0, t0 + draw(st.sampled_from([0.0, 0.0, 0.1]))]}
        gap = draw(st.sampled_from([None, None, [0.0, 0.0], [0.05, 0.1], [0.1, 0.1]]))
        if gap is not None:
            d["gap"] = gap
        successive_only = False
        if case == "any" and draw(st.booleans()):
            d["weights"] = {"any-one": 0.0, "any-opposing-pair": 0.0, "any-three": 0.0}
            successive_only = True
        tag = VALUE if case == "successive" and gap is None else VALID
        return {"kind": "schedule", "via": via, "failures": d, "extra": extra, "tag": combine(tags + [tag], strict=True),
                "names": tuple(names), "draw": True, "no_gap": gap is None,
                "successive_only": successive_only or case == "successive", "seed0": draw(st.integers(0, 2 ** 32))}
    n = draw(st.sampled_from([1, 1, 2, 3, 4, 5, 6, 8, 9]))
    events = []
    for _ in range(n):
        t = draw(st.one_of(st.sampled_from(SCHEDULE_TIMES), st.integers(0, 40).map(lambda i: i / 100)))
        e = draw(st.sampled_from([0.0, 0.0, 0.0, 1.0, 1.0, 0.3, 0.5])) if draw(st.integers(0, 4)) else draw(st.floats(0.0, 1.0))
        events.append({"time": t, "propeller": draw(st.integers(1, 4)), "effectiveness": e})
    if draw(st.booleans()):  # each propeller's effectiveness only falls (failures that accumulate)
        for p in range(1, 5):
            mine = sorted((e for e in events if e["propeller"] == p), key=lambda e: e["time"])
            for a, b in zip(mine, mine[1:]):
                b["effectiveness"] = min(b["effectiveness"], a["effectiveness"])
    if draw(st.integers(0, 3)) == 0:  # a loss and a restore of one propeller, then a loss again
        p, t = draw(st.integers(1, 4)), draw(st.sampled_from([0.0, 0.05, 0.1]))
        events[: 0] = [{"time": t, "propeller": p, "effectiveness": 0.0},
                       {"time": t + 0.1, "propeller": p, "effectiveness": 1.0}]
        if draw(st.booleans()):  # lose-4 / restore-4 / lose the other three
            events += [{"time": t + 0.2, "propeller": q, "effectiveness": 0.0} for q in range(1, 5) if q != p]
    events = events[:10]
    after, losses_first, ambiguous = schedule_counts(events)
    if len(events) > 8 or after > 3:
        tag = VALUE
    elif losses_first > 3 or ambiguous:
        tag = MAYBE
    else:
        tag = VALID
    form = draw(st.sampled_from(["list", "list", "tuple", "iter", "generator", "repeat", "chain_repeat", "bad_item"]))
    if form in ("repeat", "chain_repeat"):
        tag = VALUE  # endless: more than 8 events, must be refused without reading it all
    if form == "bad_item":
        tag = TYPE if tag != VALUE else ERROR
    return {"kind": "schedule", "via": via, "failures": ("__events__", form, events), "extra": extra,
            "tag": combine(tags + [tag], strict=True), "names": tuple(names), "draw": False, "ambiguous": ambiguous,
            "events": events, "seed0": draw(st.integers(0, 2 ** 32))}


def randomisation_keywords() -> list[str]:
    """The keywords drawn at random per episode, from EnvConfig.parameters(): a value or a range,
    the init_* spreads, random_yaw, com_offset_max."""
    import propfail

    out = []
    for name, _default, _unit, doc in propfail.EnvConfig.parameters():
        if "range" in doc or name.startswith("init_") or "random" in doc or name in ("com_offset_max", "random_yaw"):
            out.append(name)
    return sorted(set(out))


RANGED = ["f_max", "mass_scale", "inertia_scale", "motor_time_scale", "kappa_f_scale", "arm_length_scale", "start_yaw_rate"]
RAND_VALUES = [0.0, 1e-300, 1e-6, 0.01, 0.05, 0.1, 0.2, 0.5, 0.9, 1.0, 1.1, 1.5, 2.0, 3.0, 5.0, 10.0, 100.0, 1e6, 1e300,
               1.5707963, 1.5707964, 3.2, -0.0]


@st.composite
def rand_value(draw, key: str):
    """(value, tag) of one randomisation keyword: fixed or a (lo, hi) range, at and beyond the
    limits."""
    any_sign = key == "start_yaw_rate"
    if key == "random_yaw":
        return draw(bool_kw())

    def scalar():
        return draw(st.one_of(st.sampled_from(RAND_VALUES), st.floats(0.0, 10.0), st.floats(0.0, 1e3)))

    kind = draw(st.sampled_from(["fixed"] * 4 + ["range"] * (4 if key in RANGED else 0) + ["neg", "nonfinite", "wrong"]))
    if kind == "neg":
        v = draw(st.sampled_from([-1e-9, -0.5, -1.0, -1e300]))
        return (v, VALID) if any_sign else (v, VALUE)
    if kind == "nonfinite":
        v = draw(st.sampled_from(NONFINITE))
        if key in RANGED and draw(st.booleans()):
            return (1.0, v), VALUE
        return v, VALUE
    if kind == "wrong":
        return draw(st.sampled_from(["1.0", None, [1.0], (1.0, "x"), True, 1 + 0j] if key not in ("f_max",) else
                                    ["1.0", [1.0, 2.0, 3.0], (1.0, "x"), True, 1 + 0j])), ERROR
    if kind == "fixed":
        v = scalar()
        if any_sign and draw(st.booleans()):
            v = -v
        return draw(st.sampled_from([v, np.float64(v)])), VALID
    lo, hi = sorted([scalar(), scalar()])
    if any_sign and draw(st.booleans()):
        lo, hi = -hi, -lo
    if draw(st.integers(0, 5)) == 0 and lo != hi:
        return (hi, lo), VALUE
    return draw(st.sampled_from([(lo, hi), [lo, hi]])), VALID


@st.composite
def randomisation_case(draw):
    keys = randomisation_keywords()
    chosen = draw(st.lists(st.sampled_from(keys), min_size=1, max_size=2, unique=True))
    kw, tags = {}, []
    for k in chosen:
        v, t = draw(rand_value(k))
        kw[k] = v
        tags.append(t)
    if draw(st.integers(0, 2)) == 0:  # the path where some other option draws at random
        kw["sensors"] = draw(st.sampled_from(["mocap", "onboard"]))
    return {"kind": "randomisation", "kwargs": kw, "keys": chosen, "tag": combine(tags, strict=True),
            "names": tuple(chosen), "seed0": draw(st.integers(0, 2 ** 32))}


# (control_hz, physics_dt) pairs for the delay cases
DELAY_RATES = [(100.0, 1e-3), (1000.0, 1e-3), (500.0, 1e-4), (1000.0, 1e-4), (200.0, 5e-4)]
MAX_DELAY_STEPS = 10_000


@st.composite
def delay_case(draw):
    """obs_delay / action_delay up to their maximum (and beyond) at high control rates, and a
    num_envs either small enough that the batch stays under ~200 MB or so large that it must be
    refused (MemoryError / ValueError) before anything is allocated."""
    hz, dt = draw(st.sampled_from(DELAY_RATES))
    tags = []

    def delay():
        k = draw(st.one_of(st.sampled_from([0, 1, 2, 10, 100, 1000, 9999, MAX_DELAY_STEPS, MAX_DELAY_STEPS]),
                           st.integers(0, MAX_DELAY_STEPS), st.sampled_from([MAX_DELAY_STEPS + 1, 2 * MAX_DELAY_STEPS, -1])))
        tags.append(VALID if 0 <= k <= MAX_DELAY_STEPS else VALUE)
        return k

    ko, ka = delay(), delay()
    steps = max(ko, ka, 1)
    # an upper bound of one env's bytes (state, outputs and both delay lines) and a lower bound
    upper = 8192 + (ko + ka + 2) * 200
    lower = max(ko, ka) * 8
    if draw(st.integers(0, 2)) == 0 and lower > 0:
        ne = draw(st.sampled_from([2 ** 17, 2 ** 18, 2 ** 20, 2 ** 20 + 1, 2 ** 40]))
        huge = True
        if ne * lower < 16 << 30 and ne <= 2 ** 20:
            ne, huge = draw(st.integers(1, max(1, (200 << 20) // upper))), False
    else:
        ne, huge = draw(st.integers(1, max(1, min(64, (200 << 20) // upper)))), False
    via = draw(st.sampled_from(["gym", "gym", "vector"]))
    return {"kind": "delay", "via": via, "num_envs": ne, "huge": huge, "control_hz": hz, "physics_dt": dt,
            "obs_delay": ko * dt, "action_delay": ka * dt, "steps_delay": steps, "tag": combine(tags),
            "seed0": draw(st.integers(0, 2 ** 32))}


RENDER_SIZE_VALID = [16, 17, 64, 100, 4096, np.int64(32), np.int32(48), (40, 30), [16, 64], (np.int64(20), 24)]
RENDER_SIZE_BAD = [(0, VALUE), (15, VALUE), (4097, VALUE), (-1, VALUE), (10 ** 6, VALUE), (2 ** 64, VALUE), ((15, 40), VALUE),
                   ((40, 4097), VALUE), ((40,), VALUE), ((40, 30, 3), VALUE), ((), VALUE),
                   (64.0, ERROR), (64.5, ERROR), (INF, ERROR), (NAN, ERROR), (-INF, ERROR), ((INF, 100), ERROR),
                   ((40.9, 30.9), ERROR), ((40, 30.0), ERROR), ((NAN, 40), ERROR),
                   ("64", TYPE), (("40", "30"), TYPE), ((40, "30"), TYPE), (True, TYPE), (False, TYPE), ((True, 40), TYPE),
                   (None, TYPE), (b"64", TYPE), ({"w": 40}, ERROR), (1 + 0j, TYPE), ((40, None), TYPE)]
RENDER_MODE = [(None, VALID), ("rgb_array", VALID), ("rgb_array", VALID), ("bogus", VALUE), ("RGB_ARRAY", VALUE), ("", VALUE),
               ("ansi", VALUE), (5, TYPE), (True, TYPE), (b"rgb_array", TYPE), (["rgb_array"], TYPE), (1.0, TYPE),
               ({"mode": "rgb_array"}, TYPE)]


@st.composite
def render_case(draw):
    """render_size of any type (ints, floats, strings, bools, mixed tuples, inf / nan) and
    render_mode of any type, through gym.make, gym.make_vec and the envs themselves; a frame of
    the asked size, and render() after close() raises."""
    via = draw(st.sampled_from(["gym", "gym", "gym_vec", "single", "vector"]))
    kw, tags = {}, []
    if draw(st.integers(0, 5)):
        m, t = draw(st.sampled_from(RENDER_MODE))
        kw["render_mode"] = m
        tags.append(t)
    if draw(st.integers(0, 3)):
        if draw(st.booleans()):
            kw["render_size"], t = draw(st.sampled_from(RENDER_SIZE_VALID)), VALID
        else:
            kw["render_size"], t = draw(st.sampled_from(RENDER_SIZE_BAD))
        tags.append(t)
    return {"kind": "render", "via": via, "env_id": draw(st.sampled_from(["propfail/LoseOne-v0", "propfail/LoseThree-v0"])),
            "kwargs": kw, "tag": combine(tags, strict=True), "names": ("render_mode", "render_size"),
            "seed0": draw(st.integers(0, 2 ** 32)), "after_close": draw(st.booleans())}


POLICY_IDS_OK = ["propfail/LoseOne-v0", "propfail/LoseThree-v0"]
POLICY_FILES = ["config.yml", "args.yml", "model.zip", "vecnormalize.npz", "policy.json", "summary.json", "selection.json",
                "command.txt"]


@st.composite
def policy_folder_case(draw):
    """load_policy(env_id, path=folder): a copy of a shipped folder with files removed,
    truncated, replaced by random bytes or wrong YAML / JSON, NaN statistics, a crafted
    vecnormalize.pkl; env ids of any type and length."""
    source = draw(st.sampled_from(["LoseOne-v0", "LoseOne-v0", "LoseThree-v0", "MidFlightOne-v0"]))
    env_id, tid = draw(st.one_of(
        st.just((f"propfail/{source}", VALID)), st.just((f"propfail/{source}", VALID)),
        st.sampled_from(["propfail/LoseTwo-v0", "propfail/LoseThree-v0", "propfail/LoseOne-v0"]).map(lambda s: (s, MAYBE)),
        st.sampled_from(["propfail/Nope-v0", "", "../x", "propfail/../../etc", "a" * 5000, "x\x00y", "propfail/LoseFour-v0",
                         "propfail/LoseOne-v0 ", "\u00e9\u00e9"]).map(lambda s: (s, MAYBE)),
        st.sampled_from([None, 5, 1.5, b"propfail/LoseOne-v0", ["propfail/LoseOne-v0"], True]).map(lambda s: (s, TYPE)),
        st.text(max_size=30).map(lambda s: (s, MAYBE)),
    ))
    ops = []
    for _ in range(draw(st.integers(0 if tid == VALID else 0, 3))):
        f = draw(st.sampled_from(POLICY_FILES))
        how = draw(st.sampled_from(["remove", "truncate", "random", "yaml", "json", "empty", "nan_stats", "shape_stats",
                                    "crafted_pkl", "crafted_pkl_only", "dir"]))
        ops.append((f, how, draw(st.integers(0, 2 ** 32 - 1))))
    use_path = draw(st.integers(0, 9)) > 0
    return {"kind": "policy_folder", "source": source, "env_id": env_id, "id_tag": tid, "ops": ops, "use_path": use_path,
            "path_kind": draw(st.sampled_from(["folder"] * 8 + ["missing", "file"])) if use_path else "folder"}


CLI_OK = {
    "evaluate": {"--episodes": ["1", "2"], "--seed": ["0", "2026"], "--tasks": ["LoseOne-v0"], "--no-learned": None,
                 "--no-plots": None, "--quiet": None, "--env-kwargs": ['{"physics_dt": 0.0005}', "{}"],
                 "--policy": ["propfail/LoseOne-v0=DIR"], "--out": ["OUT"]},
    "train": {"--env-id": ["propfail/LoseOne-v0", "propfail/LoseThree-v0"], "--algo": ["ppo", "sac", "cmaes", "dagger"],
              "--total-steps": ["10", "1"], "--num-envs": ["2"], "--seed": ["0", "7"], "--out": ["OUT"],
              "--hyperparams": ["GARBAGE"], "--env-kwargs": ["{}"], "--params": ["{}", '{"n_steps": 16}'],
              "--trained-agent": ["DIR"], "--device": ["cpu", "auto", "cuda:0", "mps"], "--torch-threads": ["1"],
              "--env-threads": ["1", "2"], "--checkpoint-steps": ["0", "100"], "--progress-bar": None, "--no-progress-bar": None,
              "--log-interval": ["1"], "--verbose": ["0", "2"], "--ship": None, "--no-ship": None},
    "sweep": {"--env-id": ["propfail/LoseThree-v0"], "--algo": ["cmaes", "ppo"], "--seeds": ["0", "1"],
              "--grid": ['{"sigma0": [0.1]}'], "--out": ["OUT"], "--address": ["auto", "localhost:1"], "--cpus": ["1"],
              "--cpus-per-trial": ["1", "0.5"], "--gpus-per-trial": ["0"], "--resume": None, "--ray-verbose": ["0"],
              "--total-steps": ["10"]},
    "bench": {"--env-id": ["propfail/LoseOne-v0"], "--sizes": ["1", "4"], "--repeats": ["1"], "--min-time": ["0.01"],
              "--control-hz": ["100"], "--physics-dt": ["0.001"], "--pool": ["1"], "--no-numpy": None, "--no-numba": None,
              "--no-single": None, "--seed": ["0"], "--out": ["OUT"], "--json": ["OUT"], "--quiet": None, "-q": None},
    "animate": {"--env-id": ["propfail/LoseThree-v0"], "--policy": ["lqr", "learned", "both"], "--seed": ["0"],
                "--seconds": ["0.1"], "--fps": ["15", "1"], "--size": ["16", "64"], "--out": ["OUT"]},
    "paper": {"--out": ["OUT"], "--markdown": None, "--no-plot": None},
}
# a flag value every command refuses before it runs anything: appended last (argparse keeps the last)
CLI_BAD = {"evaluate": [["--episodes", "0"], ["--seed", "-1"], ["--env-kwargs", "[1]"], ["--tasks", "Nope"]],
           "train": [["--total-steps", "0"], ["--torch-threads", "0"], ["--device", "tpu9"], ["--seed", "-1"]],
           "sweep": [["--cpus", "0"], ["--ray-verbose", "9"], ["--seeds", "-1"]],
           "bench": [["--repeats", "0"], ["--pool", "0"], ["--min-time", "nan"], ["--sizes", "0"]],
           "animate": [["--size", "5"], ["--fps", "1e9"], ["--seed", "-1"]],
           "paper": [["--out", "fig.txt"]]}
CLI_GARBAGE = ["-1", "0", "-5", str(2 ** 63), str(2 ** 70), "1e309", "nan", "inf", "-inf", "1.5", "x", "", " ", "{", "[1]", "null",
               '{"nope": 1}', '{"physics_dt": "x"}', '{"reward": {"zz": 1}}', '{"failures": 3}', '{"obs_delay": 1e300}',
               '{"num_envs": 1}', '"str"', "/dev/null/x", "no/such/path", "NOFILE", "--", "\u00e9", "a" * 300, "1,000",
               "0x10", "propfail/Nope-v0", "LoseOne-v0=DIR", "propfail/LoseOne-v0=no/such", "tpu", "cuda:99"]


@st.composite
def cli_case(draw):
    """`propfail <command> <flags>`: every flag with drawn values (valid ones, numbers of every
    size, strings, JSON garbage, paths that do not exist or cannot be written), then one flag
    value the command must refuse, or --help."""
    cmd = draw(st.sampled_from(sorted(CLI_OK)))
    flags = CLI_OK[cmd]
    argv = [cmd]
    for flag in draw(st.lists(st.sampled_from(sorted(flags)), max_size=6)):
        argv.append(flag)
        if flags[flag] is None:
            continue
        k = draw(st.integers(0, 2))
        vals = [draw(st.sampled_from(flags[flag]))] if k == 0 else \
            [draw(st.one_of(st.sampled_from(CLI_GARBAGE), st.integers(-2 ** 70, 2 ** 70).map(str),
                            st.floats(allow_nan=True, allow_infinity=True).map(repr),
                            st.text(alphabet=st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"),
                                    max_size=12).filter(lambda s: not s.startswith("-"))))]
        if flag in ("--tasks", "--sizes", "--seeds") and draw(st.booleans()):
            vals.append(draw(st.sampled_from(flags[flag])))
        argv += vals
    end = draw(st.sampled_from(["bad"] * 6 + ["help", "bogus"]))
    if end == "help":
        argv.append("--help")
    elif end == "bogus":
        argv.append("--bogus-flag")
    elif cmd == "paper" and "--no-plot" in argv:  # (no plot: --out is not used, any path may pass)
        argv.append("--bogus-flag")
        end = "bogus"
    else:
        argv += draw(st.sampled_from(CLI_BAD[cmd]))
    return {"kind": "cli", "argv": argv, "end": end}
