"""The spin-up in the Rust core (`propfail._core.control.SpinUpController`) against the numpy
`SpinUpPolicy` it replaced (`tests/reference/spinup_numpy.py`): the same actions to float32
rounding and the same hand-over steps over whole LoseThree-v0 episodes (hover, the yawing starts
and the vehicle spread of the evaluation), at batch 1 and 16, for the shipped schedule, its
"arrest" hold and a population of two different laws; the detected spin-up on top of either;
and the core type's own checks."""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import propfail
from propfail._core.control import SpinUpController
from propfail.policies.spinup import DetectedSpinUp
from propfail.policies.spinup.law import SpinUpPolicy, nominal_thrust_reading
from propfail.policies.recovery import RecoveryController

# by path: a module named `reference` is also the benchmarks' (benchmarks/reference.py)
_spec = importlib.util.spec_from_file_location("spinup_numpy", Path(__file__).parent / "reference" / "spinup_numpy.py")
assert _spec is not None and _spec.loader is not None
_reference = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_reference)
NumpySpinUpPolicy = _reference.NumpySpinUpPolicy

#: The evaluation's LoseThree-v0 rows (`propfail.envs.scenario`): hover, the yawing starts, the spread.
STARTS = {"hover": {}, "r0 10-20": {"start_yaw_rate": (10.0, 20.0)}, "r0 20-35": {"start_yaw_rate": (20.0, 35.0)},
          "spread": {"mass_scale": (0.9, 1.1), "inertia_scale": (0.9, 1.1), "f_max": (7.0, 8.0)}}
TOL = 1e-5


def _shipped() -> SpinUpPolicy:
    return propfail.load_policy("propfail/LoseThree-v0")


def _pair(kind: str, n: int) -> tuple[SpinUpPolicy, NumpySpinUpPolicy]:
    """The core-backed policy and the numpy reference of the same laws, for a batch of n."""
    p = _shipped()
    hz = 1.0 / p.dt
    if kind == "shipped":
        return p, NumpySpinUpPolicy(p.schedule, p.vehicle, hz)
    if kind == "arrest":
        return p.with_hold("arrest"), NumpySpinUpPolicy(p.schedule, p.vehicle, hz, hold="arrest")
    # a population of two: the hover law (adaptive, reading the inertia) beside a law whose
    # weights vary in time over four knots (as the planner's do), so the batch mixes 1 and 4 knots
    hover = p.schedule.regimes[0][1]
    w = np.asarray(hover.weights)
    rows = np.tile(w, (4, 1)) + np.linspace(0.0, 0.6, 4)[:, None] * np.sign(w)
    timed = dataclasses.replace(hover, adapt=(), adapt_inertia=(), knots_s=(0.0, 0.4, 0.9, 1.6), weights=tuple(rows.ravel()),
                                handover_rate_error=15.0)
    return (SpinUpPolicy.population([hover, timed], n // 2, p.vehicle, hz),
            NumpySpinUpPolicy.population([hover, timed], n // 2, p.vehicle, hz))


def _fly_both(core, ref, n: int, start: dict, seed: int, steps: int = 2000) -> tuple[int, int]:
    """Both policies on the same observations (the reference's actions step the env): every
    step's actions within TOL and the same envs handed over. Returns (steps flown, envs handed over)."""
    env = gym.make_vec("propfail/LoseThree-v0", num_envs=n, vectorization_mode="vector_entry_point",
                       autoreset_mode=gym.vector.AutoresetMode.DISABLED, **start)
    obs, _ = env.reset(seed=seed)
    first = np.ones(n, dtype=bool)
    alive = np.ones(n, dtype=bool)
    k = 0
    for k in range(steps):
        a, _ = core.predict(obs, episode_start=first)
        b, _ = ref.predict(obs, episode_start=first)
        first[:] = False
        assert a.dtype == np.float32 and a.shape == (n, 4)
        diff = np.abs(a - b).max(axis=1)
        assert (diff[alive] <= TOL).all(), f"step {k}: actions differ by {diff.max()} (env {int(np.argmax(diff))})"
        np.testing.assert_array_equal(core.handed_over, ref.handed_over, err_msg=f"hand-over at step {k}")
        obs, _, term, trunc, _ = env.step(b)
        alive &= ~(term | trunc)
        if not alive.any():
            break
    handed = int(core.handed_over.sum())
    env.close()
    return k + 1, handed


@pytest.mark.parametrize("start", list(STARTS))
@pytest.mark.parametrize("kind", ["shipped", "arrest", "population"])
def test_the_core_flies_as_the_numpy_policy_at_batch_16(kind, start):
    core, ref = _pair(kind, 16)
    flown, handed = _fly_both(core, ref, 16, STARTS[start], seed=2026)
    assert flown >= 1000 and handed >= 1  # whole episodes, and the hand-over was compared too


@pytest.mark.parametrize("kind, start", [("shipped", "hover"), ("shipped", "r0 10-20"), ("shipped", "r0 20-35"),
                                         ("arrest", "hover"), ("population", "hover")])
def test_the_core_flies_as_the_numpy_policy_at_batch_1(kind, start):
    n = 2 if kind == "population" else 1  # (two laws: the smallest population)
    core, ref = _pair(kind, n)
    _fly_both(core, ref, n, STARTS[start], seed=7)


def test_the_regime_hold_and_readings_match_the_reference():
    core, ref = _pair("shipped", 4)
    env = gym.make_vec("propfail/LoseThree-v0", num_envs=16, **STARTS["spread"])
    obs, _ = env.reset(seed=11)
    for _ in range(300):
        a, _ = core.predict(obs)
        ref.predict(obs)
        obs, *_ = env.step(a)
    np.testing.assert_array_equal(core.regime, ref.regime)
    np.testing.assert_array_equal(core.hold_position, ref.hold_position)
    assert (core.regime >= 3).any()  # a band was switched to
    env.close()


def test_the_detected_spin_up_flies_the_core_as_the_reference():
    """DetectedSpinUp hands canonicalised observations to the schedule: with the core-backed one
    and the numpy one (each without the thrust-to-weight shift, as it flies) it gives the same
    actions and hand-over steps."""
    env = gym.make_vec("propfail/MidFlightThree-v0", num_envs=8, vectorization_mode="vector_entry_point",
                       autoreset_mode=gym.vector.AutoresetMode.DISABLED)
    p = _shipped()
    core = DetectedSpinUp.for_env(env)
    ref = DetectedSpinUp(RecoveryController.for_env(env), NumpySpinUpPolicy(p.schedule, p.vehicle, 1.0 / p.dt).without_adaptation(inertia=False))
    obs, _ = env.reset(seed=3)
    first = np.ones(8, dtype=bool)
    for k in range(1500):
        a, _ = core.predict(obs, episode_start=first)
        b, _ = ref.predict(obs, episode_start=first)
        first[:] = False
        assert np.abs(a - b).max() <= TOL, f"step {k}"
        obs, *_ = env.step(b)
    np.testing.assert_array_equal(core.handover_step, ref.handover_step)
    assert (core.handover_step >= 0).any()
    env.close()


def test_a_rejected_step_leaves_the_core_as_it_was():
    core, _ = _pair("shipped", 4)
    twin, _ = _pair("shipped", 4)
    env = gym.make_vec("propfail/LoseThree-v0", num_envs=4)
    obs, _ = env.reset(seed=1)
    for _ in range(20):
        a, _ = core.predict(obs)
        twin.predict(obs)
        obs, *_ = env.step(a)
    bad = obs.copy()
    bad[2, 6] = 2.0  # a rotation entry outside [-1, 1]
    with pytest.raises(ValueError, match="rot"):
        core.predict(bad)
    np.testing.assert_array_equal(core.predict(obs)[0], twin.predict(obs)[0])
    env.close()


def test_the_core_type_checks_its_arguments():
    p = _shipped()
    law = p.schedule.regimes[1][1].to_dict()
    reading = nominal_thrust_reading(p.vehicle)
    with pytest.raises(ValueError, match="handover_up"):
        SpinUpController(p.vehicle, p.dt, [{**law, "handover_up": 2.0}], reading, each=1)
    with pytest.raises(ValueError, match="regimes"):
        SpinUpController(p.vehicle, p.dt, [law, law], reading, yaw_rate_bounds=[5.0, 1.0])
    with pytest.raises(ValueError, match="hold"):
        SpinUpController(p.vehicle, p.dt, [law], reading, each=1, hold="altitude")
    with pytest.raises(TypeError, match="laws"):
        SpinUpController(p.vehicle, p.dt, [1.0], reading, each=1)
    c = SpinUpController(p.vehicle, p.dt, [law, law], reading, each=2)
    assert c.num_envs == 4
    with pytest.raises(ValueError, match="num_envs"):
        c.start(3)
    with pytest.raises(ValueError, match="observation"):
        c.act(np.zeros((3, 26), dtype=np.float32))
    model = propfail._core.BatchEnv(propfail._core.EnvConfig(lost=[2, 3, 4]), 3, 0)
    with pytest.raises(ValueError, match="env"):
        c.fly(model, 10, 5, 0.5, 1.0)


def test_a_copy_flies_on_from_the_same_memory():
    """copy.deepcopy and pickle carry the core's memory (the schedule's band, shifts and latch)."""
    import copy
    import pickle

    core, _ = _pair("shipped", 4)
    env = gym.make_vec("propfail/LoseThree-v0", num_envs=4, **STARTS["spread"])
    obs, _ = env.reset(seed=4)
    for _ in range(15):  # past the reading at ADAPT_S
        obs, *_ = env.step(core.predict(obs)[0])
    twins = [copy.deepcopy(core), pickle.loads(pickle.dumps(core))]
    for _ in range(200):
        a, _ = core.predict(obs)
        for t in twins:
            np.testing.assert_array_equal(t.predict(obs)[0], a)
        obs, *_ = env.step(a)
    np.testing.assert_array_equal(twins[1].regime, core.regime)
    env.close()


def test_a_hidden_layer_law_flies_as_the_reference():
    """A law with a hidden layer (the core sums its layer in plain order, numpy's einsum in its
    own: float64 rounding apart, within TOL)."""
    from propfail.policies.spinup.law import SpinUpLaw, n_weights

    rng = np.random.default_rng(0)
    law = SpinUpLaw(full_thrust_s=0.3, coast_s=0.1, hidden=8, weights=tuple(rng.normal(size=n_weights(8)) * 0.5))
    v = propfail.Vehicle.paper(f_max=7.6)
    _fly_both(SpinUpPolicy(law, v, 100.0), NumpySpinUpPolicy(law, v, 100.0), 4, {}, seed=0, steps=400)
