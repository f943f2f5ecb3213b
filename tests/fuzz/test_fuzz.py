"""Property-based fuzzing of the envs, the core bindings, the analysis and the policies.

Hypothesis generates plain-data case descriptions here; a long-lived worker process
(`_fuzz_harness`, `_fuzz_worker`) builds the objects and checks the properties under a
watchdog, so that a hang (a Rust loop holding the GIL) or a crash fails the test instead of
stalling the run. Properties (see `_fuzz_worker`): (a) a call succeeds with finite outputs or
raises TypeError / ValueError naming the argument; (b) a rejected call leaves the object
bit-identical to an untouched twin; (c) twins, pickles and copies continue bit-identically.

About 10^4 cases per run (`PROPFAIL_FUZZ_SCALE` scales the counts); `CI=true` fixes the seed.

    CI=true python -m pytest tests/fuzz -q                      # what CI runs (~1.5 min, 2 cores)
    PROPFAIL_FUZZ_SURVEY=survey.txt python -m pytest tests/fuzz  # every failing case, one line each,
                                                                 # instead of stopping at the first
    cd tests/fuzz && python -c "import _fuzz_harness as h; print(h.worker().run(CASE))"
                                                                 # one case (CASE: the dict printed
                                                                 # after `case` in a failure)

The cross-process determinism test compares two worker processes: rebuilding the extension while
it runs makes the two load different builds.
"""

from __future__ import annotations

import math
import os

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import _fuzz_strategies as S
from _fuzz_harness import Worker, check
from _fuzz_worker import ERROR, TYPE, VALUE

pytestmark = pytest.mark.fuzz

SCALE = float(os.environ.get("PROPFAIL_FUZZ_SCALE", "1"))
_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")
BASE = settings.get_profile("propfail-fuzz-ci" if _CI else "propfail-fuzz-dev")  # registered in conftest.py


def n(examples: int) -> int:
    return max(1, int(examples * SCALE))


TASKS = S.task_ids()


def _env_spec(draw, vector: bool, max_keys: int):
    env_id = draw(st.sampled_from(TASKS))
    via_gym = draw(st.integers(0, 4)) == 0
    kw, tag, bad = draw(S.mutations(max_keys, gym_make=via_gym and not vector))
    from propfail.envs.tasks import TASKS as BASE

    spec = {"vector": vector, "env_id": env_id, "via_gym": via_gym,
            "kwargs": kw if via_gym else {**BASE[env_id], **kw}, "tag": tag, "names": bad,
            "label": f"{env_id} {'vector' if vector else 'single'}{' via gymnasium' if via_gym else ''}",
            # combinations may be reported under the keyword they resolve into
            # a combination may be reported under any keyword it involves (also a task default's):
            # the message must name some keyword, never nothing ("float() argument must be ...")
            "others": tuple(k2 for k in kw for k2 in (k,) + S.SUBNAMES.get(k, ())) + tuple(S.KEYWORDS)}
    rextra, rtags, rnames = draw(S.render_extra(via_gym))
    if not vector:
        spec["render_kwargs"] = rextra
        spec["tag"] = S.combine([tag] + rtags, strict=True)
        spec["names"] = tuple(bad) + tuple(nm for nm, t in zip(rnames, rtags) if t in (TYPE, VALUE, ERROR))
        spec["others"] = spec["others"] + tuple(rnames)
        if len([t for t in [tag] + rtags if t in (TYPE, VALUE, ERROR)]) > 1:
            spec["tag"] = ERROR
    if vector:
        (ne, tn) = draw(S.num_envs())
        extra, tags, names = draw(S.vector_extra())
        extra, tags, names = {**extra, **rextra}, tags + rtags, names + rnames
        spec["num_envs"] = ne
        spec["vector_kwargs"] = extra
        all_tags = [tag, tn] + tags
        spec["tag"] = S.combine(all_tags, strict=True)
        bad_names = list(bad) + (["num_envs"] if tn in (TYPE, VALUE, ERROR) else []) + \
            [nm for nm, t in zip(names, tags) if t in (TYPE, VALUE, ERROR)]
        spec["names"] = tuple(bad_names)
        spec["others"] = spec["others"] + ("num_envs",) + tuple(names)
        if len([t for t in all_tags if t in (TYPE, VALUE, ERROR)]) > 1:
            spec["tag"] = ERROR
    return spec


@st.composite
def construction_case(draw):
    vector = draw(st.integers(0, 3)) == 0
    return {"kind": "env", "env": _env_spec(draw, vector, 3), "ops": [], "tail": 1, "seed0": draw(st.integers(0, 2 ** 32))}


@st.composite
def single_case(draw):
    spec = _env_spec(draw, False, draw(st.sampled_from([0, 0, 1])))
    ops = draw(st.lists(S.env_op(None), max_size=6))
    if draw(st.integers(0, 12)) == 0:
        ops.append(("close",))
    return {"kind": "env", "env": spec, "ops": ops, "seed0": draw(st.integers(0, 2 ** 32))}


@st.composite
def vector_case(draw):
    spec = _env_spec(draw, True, draw(st.sampled_from([0, 0, 1])))
    ne = spec["num_envs"]
    k = int(ne) if isinstance(ne, (int,)) or hasattr(ne, "dtype") else 1
    k = k if 1 <= k <= 4 else 1
    ops = draw(st.lists(S.env_op(k), max_size=6))
    if draw(st.integers(0, 12)) == 0:
        ops.append(("close",))
    return {"kind": "env", "env": spec, "ops": ops, "seed0": draw(st.integers(0, 2 ** 32))}


@st.composite
def policy_case(draw):
    spec = draw(S.policy_spec())
    k = draw(st.integers(1, 3))
    spec["single"] = k == 1 and draw(st.booleans())
    first = ("predict", ("real", k, 0, None), "__absent__", "__absent__", "valid")
    ops = [first] + draw(st.lists(S.policy_op(k, spec["single"]), max_size=6))
    return {"kind": "policy", "policy": spec, "ops": ops}


@settings(BASE, max_examples=n(4000))
@given(construction_case())
def test_env_construction(case):
    """Any keyword values: the env builds and runs with finite outputs, or the constructor
    raises TypeError / ValueError naming the keyword."""
    check(case)


@settings(BASE, max_examples=n(1800))
@given(single_case())
def test_single_env_calls(case):
    """Steps, resets, setpoint and state changes, pickle / copy on one env, against its twin."""
    check(case)


@settings(BASE, max_examples=n(1800))
@given(vector_case())
def test_vector_env_calls(case):
    """The same on the native vector env, with num_envs (huge too), autoreset modes and
    seed lists."""
    check(case)


@settings(BASE, max_examples=n(1800))
@given(S.analysis_case())
def test_analysis_functions(case):
    """The analysis functions on matrices of extreme scales, complex, NaN, wrong shapes, and on
    vehicles with extreme parameters: finite results or TypeError / ValueError."""
    check(case)


@settings(BASE, max_examples=n(600))
@given(S.core_case())
def test_core_dynamics_functions(case):
    """propfail._core.derivative / rk4 (the bindings' own entry points) on states at extreme
    scales, non-unit quaternions, NaN, wrong lengths and types, extreme dt: finite results or
    TypeError / ValueError."""
    check(case)


@settings(BASE, max_examples=n(1500))
@given(policy_case())
def test_policies(case):
    """LqrPolicy, SpinUpPolicy and LearnedPolicy (stand-in model): construction, predict with bad
    observations / episode_start, reset masks, pickle and deepcopy, against a twin."""
    check(case)


@st.composite
def long_case(draw):
    env_id = draw(st.sampled_from(TASKS))
    from propfail.envs.tasks import TASKS as BASE

    kw = draw(S.valid_mutations())
    mode = draw(st.sampled_from(["next_step", "same_step"]))
    spec = {"vector": True, "env_id": env_id, "via_gym": False, "kwargs": {**BASE[env_id], **kw}, "num_envs": 4,
            "vector_kwargs": {"autoreset_mode": mode}, "tag": "valid", "names": (),
            "others": tuple(kw) + ("physics_dt", "max_episode_steps", "bounds")}
    return {"kind": "long", "env": spec, "steps": draw(st.sampled_from([50, 200])), "seed0": draw(st.integers(0, 2 ** 32))}


@settings(BASE, max_examples=n(800))
@given(long_case())
def test_accepted_settings_simulate_cleanly(case):
    """Settings the validator accepts, flown for 50-200 steps with random actions and autoreset:
    observations and rewards stay finite and inside the space, twins stay identical."""
    check(case)


_SECOND: list[Worker] = []


def _second() -> Worker:
    if not _SECOND:
        _SECOND.append(Worker())
    return _SECOND[0]


@settings(BASE, max_examples=n(300))
@given(st.one_of(single_case(), vector_case(), long_case()))
def test_same_case_in_another_process_is_bit_identical(case):
    """Determinism beyond one process: a second long-lived worker runs the same case; every
    output (observations, rewards, flags, infos) must hash the same."""
    check(case, other=_second())


@st.composite
def sb3_case(draw):
    (ne, tn) = draw(st.one_of(st.integers(1, 3).map(lambda i: (i, "valid")), S.num_envs()))
    seed, ts = draw(st.one_of(st.just((None, "valid")), st.integers(0, 2 ** 32).map(lambda i: (i, "valid")),
                              st.sampled_from([(-1, VALUE), ("7", TYPE), (1.5, ERROR)])))
    k = ne if isinstance(ne, int) and not isinstance(ne, bool) and 1 <= ne <= 4 else 1
    ops = []
    for _ in range(draw(st.integers(0, 5))):
        kind = draw(st.sampled_from(["step"] * 4 + ["seed", "reset"]))
        if kind == "step":
            a, t = draw(S.action(k))
            ops.append(("step", a, t))
        elif kind == "seed":
            sd, t = draw(st.one_of(st.integers(0, 2 ** 32).map(lambda i: (i, "valid")),
                                   st.sampled_from([(-1, VALUE), ("x", TYPE), (2 ** 70, "maybe"), (None, "valid")])))
            ops.append(("seed", sd, t))
        else:
            ops.append(("reset", "valid"))
    if draw(st.integers(0, 8)) == 0:
        ops.append(("close",))
    tags = [tn, ts]
    names = [nm for nm, t in (("num_envs", tn), ("seed", ts)) if t in (TYPE, VALUE, ERROR)]
    return {"kind": "sb3", "env_id": draw(st.sampled_from(["propfail/LoseOne-v0", "propfail/LoseThree-v0"])), "num_envs": ne,
            "seed": seed, "kwargs": {}, "tag": S.combine(tags, strict=True), "names": names, "ops": ops}


@settings(BASE, max_examples=n(300))
@given(sb3_case())
def test_sb3_adapter(case):
    """propfail.sb3.PropfailVecEnv (SB3's VecEnv over the native batch): construction, step,
    seed, reset and close obey the same properties (skipped inside the worker without SB3)."""
    check(case)


@st.composite
def vehicle_case(draw):
    how = draw(st.sampled_from(["new", "paper", "replace", "preset"]))
    if how == "preset":
        name, tag = draw(st.sampled_from([("paper", "valid"), ("Paper", VALUE), ("", VALUE), ("hummingbird", VALUE)]))
        return {"kind": "vehicle", "how": how, "name": name, "fields": {}, "tag": tag, "names": ("preset", "name")}
    d, tag = draw(S.vehicle_dict())
    return {"kind": "vehicle", "how": how, "fields": d, "tag": tag, "names": tuple(k for k in d) + ("vehicle",)}


@settings(BASE, max_examples=n(600))
@given(vehicle_case())
def test_vehicle_parameters(case):
    """propfail.Vehicle with extreme / wrong parameters: finite, round-tripping vehicles or
    TypeError / ValueError naming the field."""
    check(case)


#: An airframe file's quantities (`propfail._airframe.FIELDS`) and the either-or pairs among them.
_AIRFRAME_PAIRS = {"torque_coefficient": "kappa_tau", "kappa_tau": "torque_coefficient", "thrust_max": "rotor_speed_max",
                   "rotor_speed_max": "thrust_max"}
_YAML_WRONG = [w for w in S.WRONG_TYPES if isinstance(w, (str, list, dict))]  # (YAML writes no complex or bytes)


@st.composite
def airframe_case(draw):
    import copy

    import yaml
    from propfail._airframe import AIRFRAMES, FIELDS

    preset = draw(st.sampled_from(sorted(AIRFRAMES)))
    doc = yaml.safe_load(AIRFRAMES[preset].read_text())
    keys = [k for k in FIELDS if k in doc]
    op = draw(st.sampled_from(["value", "value", "entry", "drop", "unit", "unknown", "rotor", "spin"]))
    doc = copy.deepcopy(doc)
    key = draw(st.sampled_from(keys))
    names: tuple[str, ...] = (key,)
    if op in ("value", "entry"):
        new = draw(st.sampled_from(S.SPECIAL + S.NONFINITE + _YAML_WRONG))
        vector = isinstance(doc[key]["value"], list)
        if op == "entry" and vector:
            doc[key]["value"][draw(st.integers(0, len(doc[key]["value"]) - 1))] = new
        else:
            doc[key]["value"] = new
        finite = isinstance(new, float) and math.isfinite(new)
        tag = VALUE if not finite or (vector and op == "value") else "maybe"
    elif op == "drop":
        del doc[key]
        names, tag = (key, _AIRFRAME_PAIRS.get(key, key)), VALUE if FIELDS[key][1] else "maybe"
    elif op == "unit":
        doc[key]["unit"] = draw(st.sampled_from(["", "g", "kg m", "mm", "N", "rad", "deg", "SI", "kg mm^2"]))
        tag = VALUE if doc[key]["unit"] not in FIELDS[key][0] else "maybe"
    elif op == "unknown":
        name = draw(st.sampled_from(["colour", "Mass", "mass_kg", "inertia_total", "drag"]))
        doc[name], names, tag = {"value": 1.0, "unit": "kg", "source": "x"}, (name,), VALUE
    elif op == "rotor":
        i, j = draw(st.integers(0, 3)), draw(st.integers(0, 1))
        doc["rotors"]["positions"][i][j] = draw(st.sampled_from(S.SPECIAL + S.NONFINITE + _YAML_WRONG))
        names, tag = ("rotors",), "maybe"
    else:
        doc["rotors"]["spin"][draw(st.integers(0, 3))] = draw(st.sampled_from([1, -1, 0, 2, 1.5, "1", True]))
        names, tag = ("rotors",), "maybe"
    return {"kind": "airframe", "doc": doc, "tag": tag, "names": names}


@settings(BASE, max_examples=n(300))
@given(airframe_case())
def test_airframe_files(case):
    """Airframe files with one field broken: a finite vehicle or ValueError naming the field."""
    check(case)


@st.composite
def lanes_case(draw):
    env_id = draw(st.sampled_from(TASKS))
    from propfail.envs.tasks import TASKS as BASE

    kw = draw(S.valid_mutations(2))
    return {"kind": "lanes", "kwargs": {**BASE[env_id], **kw}, "num_envs": draw(st.sampled_from([2, 3, 4, 5, 8, 9, 16, 17])),
            "num_threads": draw(st.sampled_from([None, 1, 2])), "steps": draw(st.sampled_from([20, 60])),
            "seed0": draw(st.integers(0, 2 ** 32)), "others": tuple(kw) + ("physics_dt", "max_episode_steps", "bounds")}


@settings(BASE, max_examples=n(800))
@given(lanes_case())
def test_vector_env_i_is_the_single_env_seeded_seed_plus_i(case):
    """Bit-identity across batch sizes and thread counts: env i of a batch (stepped in SIMD
    lanes or scalar) equals the single env seeded seed + i, step by step, until it ends."""
    check(case)


def test_every_readme_keyword_is_fuzzed():
    import propfail

    assert sorted(S.KEYWORDS) == sorted(name for name, *_ in propfail.EnvConfig.parameters())


@settings(BASE, max_examples=n(12))
@given(st.integers(1, 2500), st.sampled_from([None, 5.0, 30.0]))
def test_gym_make_max_episode_steps(m, episode_seconds):
    """gym.make(id, max_episode_steps=M) truncates at step M, whatever episode_seconds says."""
    check({"kind": "truncation", "max_episode_steps": m, "episode_seconds": episode_seconds})


@settings(BASE, max_examples=n(8))
@given(st.sampled_from([256, 2048]), st.booleans(), st.sampled_from(["env", "policy"]))
def test_two_threads_on_one_vector_env_or_policy(num_envs, mix, target):
    """Two threads on one vector env (or one LqrPolicy): the calls work or raise an error naming
    the concurrent use, never pyo3's bare 'Already borrowed' or a crash."""
    check({"kind": "threads", "num_envs": num_envs, "steps": 30, "mix": mix, "target": target})


# ----------------------------------------------------------------------------- the newer surfaces


@settings(BASE, max_examples=n(700))
@given(S.schedule_case())
def test_failure_schedules(case):
    """failures= as lists, tuples, iterators, generators and endless iterators (refused quickly),
    events that restore a propeller, more than three lost at once, with failure_time or lost
    beside it, draws with and without gap: TypeError / ValueError naming it, or a schedule whose
    info['effectiveness'] is truth(), follows the events, keeps at most three lost and matches
    the physics (a twin with those effectivenesses from the start lands in the same state)."""
    check(case)


def test_every_randomisation_keyword_is_fuzzed():
    names = S.randomisation_keywords()
    for k in ("mass_scale", "inertia_scale", "f_max", "motor_time_scale", "kappa_f_scale", "arm_length_scale",
              "com_offset_max", "start_yaw_rate", "init_pos_max", "init_tilt_max", "init_rate_max", "init_vel_max",
              "random_yaw"):
        assert k in names, k
    assert set(S.RANGED) <= set(names)


@settings(BASE, max_examples=n(600))
@given(S.randomisation_case())
def test_randomisation_keywords(case):
    """Every randomisation keyword fixed and as a (lo, hi) range, at and beyond its limits (with
    and without another option drawing at random): refused naming it, or applied (each episode's
    vehicle and start inside what was asked) and flown finitely; a range passes only where its
    ends pass as fixed values."""
    check(case)


@settings(BASE, max_examples=n(250))
@given(S.delay_case())
def test_delays_against_the_memory_cap(case):
    """obs_delay / action_delay up to 10^4 physics steps (and beyond) at high control rates, via
    gym.make_vec and the vector env: a batch within ~200 MB builds and steps; one whose delay lines
    need more than 16 GB raises MemoryError / ValueError before allocating (never an abort)."""
    check(case)


@settings(BASE, max_examples=n(400))
@given(S.render_case())
def test_render_arguments(case):
    """render_size of ints, floats, strings, bools, mixed tuples, inf / nan and render_mode of any
    type, through gym.make, gym.make_vec and the envs: TypeError / ValueError naming it, or frames
    of the asked size; render() after close() raises."""
    check(case)


@settings(BASE, max_examples=n(250))
@given(S.policy_folder_case())
def test_corrupt_policy_folders(case):
    """load_policy over copies of the shipped folders with files removed, truncated, random,
    wrong YAML / JSON, NaN statistics, a crafted vecnormalize.pkl (never unpickled: its marker
    file must not appear), and env ids of any type and length: a working policy or
    FileNotFoundError / PolicyFolderError / TypeError / ValueError."""
    check(case)


@settings(BASE, max_examples=n(300))
@given(S.cli_case())
def test_command_line_flags(case):
    """propfail.cli.main([command, flags...]) with drawn values for every flag of evaluate, train,
    sweep, bench, animate and paper, ending in a refused value, an unknown flag or --help: exit
    status 2 with one line `propfail <cmd>: error: ...` (0 for --help), no uncaught exception,
    nothing written."""
    check(case)


@pytest.fixture(scope="module", autouse=True)
def _close_second_worker():
    yield
    for w in _SECOND:
        w.close()
    _SECOND.clear()


def test_watchdog_catches_a_hang_and_a_crash():
    """The harness itself: a case that never answers is killed after the timeout and reported,
    a worker that aborts is reported with its signal, and the next case gets a fresh worker."""
    w = Worker(timeout=2.0)
    try:
        assert "hang" in w.run({"kind": "selftest", "what": "hang"})
        crash = w.run({"kind": "selftest", "what": "abort"})
        assert "crash" in crash and "SIGABRT" in crash["crash"]
        res = w.run({"kind": "truncation", "max_episode_steps": 3, "episode_seconds": None})
        assert res["violations"] == [] and res["calls"] == 3
    finally:
        w.close()


if _CI:  # the same cases on every machine and at every checkout path (conftest.py)
    from hypothesis import seed as _seed

    for _name, _fn in list(globals().items()):
        if _name.startswith("test_") and hasattr(_fn, "hypothesis"):
            globals()[_name] = _seed(20261215)(_fn)
