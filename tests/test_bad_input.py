"""Bad input raises clear errors and leaves the simulation untouched."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import propfail
from propfail.envs import QuadrocopterEnv, QuadrocopterVectorEnv

ONE = "propfail/LoseOne-v0"


@pytest.fixture
def single():
    env = gym.make(ONE)
    env.reset(seed=0)
    return env


@pytest.fixture
def vector():
    env = gym.make_vec(ONE, num_envs=3)
    env.reset(seed=0)
    return env


def _unchanged(env, fn, error=ValueError):
    """Runs fn (which must raise `error`) and checks state and time did not move."""
    b = env.unwrapped.batch
    s0, t0 = b.states().copy(), b.time().copy()
    with pytest.raises(error) as exc:
        fn()
    assert np.array_equal(b.states(), s0) and np.array_equal(b.time(), t0)
    return str(exc.value)


# ---------------------------------------------------------------- actions


@pytest.mark.parametrize("shape", [(3,), (5,), (1, 4), (4, 1), (2, 4), ()])
def test_single_wrong_action_shape(single, shape):
    msg = _unchanged(single, lambda: single.step(np.zeros(shape, np.float32)))
    assert "(4,)" in msg


@pytest.mark.parametrize("shape", [(4,), (2, 4), (4, 4), (3, 3), (3, 4, 1), (12,)])
def test_vector_wrong_action_shape(vector, shape):
    msg = _unchanged(vector, lambda: vector.step(np.zeros(shape, np.float32)))
    assert "(3, 4)" in msg


@pytest.mark.parametrize("dtype", [np.int64, np.int32, np.uint8, object, np.bool_])
def test_single_bad_action_dtype(single, dtype):
    assert "dtype" in _unchanged(single, lambda: single.step(np.zeros(4, dtype=dtype)), TypeError)


@pytest.mark.parametrize("dtype", [np.int64, object])
def test_vector_bad_action_dtype(vector, dtype):
    assert "dtype" in _unchanged(vector, lambda: vector.step(np.zeros((3, 4), dtype=dtype)), TypeError)


def test_single_list_of_wrong_length(single):
    msg = _unchanged(single, lambda: single.step([0.0, 0.0, 0.0]))
    assert "(4,)" in msg


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_single_non_finite_action(single, bad, dtype):
    a = np.zeros(4, dtype)
    a[2] = bad
    _unchanged(single, lambda: single.step(a))
    # The env still works afterwards.
    single.step(np.zeros(4, np.float32))


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_vector_non_finite_action_leaves_every_env_unchanged(vector, bad):
    a = np.zeros((3, 4), np.float32)
    a[2, 1] = bad  # only the last env's action is bad: the first two must not be stepped either
    _unchanged(vector, lambda: vector.step(a))


def test_non_finite_action_in_a_parallel_batch():
    env = QuadrocopterVectorEnv(100, lost=(4,))
    env.reset(seed=0)
    a = np.zeros((100, 4))
    a[99, 3] = np.nan
    _unchanged(env, lambda: env.step(a))


# ---------------------------------------------------------------- construction


@pytest.mark.parametrize("make", [gym.make, lambda i, **kw: gym.make_vec(i, num_envs=2, **kw)])
def test_unknown_kwarg(make):
    with pytest.raises(TypeError):
        make(ONE, not_a_setting=1)
    with pytest.raises(TypeError):
        make(ONE, lost_props=(1,))


def test_unknown_kwarg_direct():
    with pytest.raises(TypeError):
        QuadrocopterEnv(hieght=3.0)
    with pytest.raises(TypeError):
        QuadrocopterVectorEnv(2, hieght=3.0)


@pytest.mark.parametrize("env_id", ["propfail/LoseFour-v0", "propfail/LoseOne-v1", "LoseOne-v0"])
def test_unknown_id(env_id):
    with pytest.raises(gym.error.Error):
        gym.make(env_id)
    with pytest.raises(gym.error.Error):
        gym.make_vec(env_id, num_envs=2)


@pytest.mark.parametrize("lost", [(5,), (0,), (1, 1), (-1,), 7])
def test_bad_lost_set(lost):
    with pytest.raises(ValueError, match="lost"):
        gym.make("propfail/Quadrocopter-v0", lost=lost)
    with pytest.raises(ValueError, match="lost"):
        gym.make_vec("propfail/Quadrocopter-v0", num_envs=2, lost=lost)


def test_adjacent_lost_is_allowed():
    env = QuadrocopterEnv(lost=(1, 2))
    obs, _ = env.reset(seed=0)
    assert np.array_equal(obs[22:26], [1, 1, 0, 0])


@pytest.mark.parametrize(
    "overrides, field",
    [
        ({"mass": -1.0}, "mass"),
        ({"mass": 0.0}, "mass"),
        ({"arm_length": 0.0}, "arm_length"),
        ({"inertia_total": (0.0032, -0.0032, 0.0055)}, "inertia_total"),
        ({"f_min": 5.0}, "f_min"),  # > f_max = 3.8
        ({"sigma_mot": -0.01}, "sigma_mot"),
        ({"mass": float("nan")}, "mass"),
    ],
)
def test_nonphysical_vehicle(overrides, field):
    with pytest.raises(ValueError, match=field):
        propfail.Vehicle(**overrides)
    with pytest.raises(ValueError, match=field):
        propfail.Vehicle.paper(**overrides)
    with pytest.raises(ValueError, match=field):
        QuadrocopterEnv(vehicle=overrides)


def test_f_max_override_below_f_min():
    with pytest.raises(ValueError, match="f_m"):
        QuadrocopterEnv(f_max=0.1)  # f_min = 0.2


def test_unknown_vehicle_preset_or_field():
    with pytest.raises(ValueError, match="vehicle"):
        QuadrocopterEnv(vehicle="no-such-preset")
    with pytest.raises(ValueError, match="vehicle"):
        QuadrocopterEnv(vehicle={"mas": 0.5})


@pytest.mark.parametrize("dt", [0.003, 0.0015, 0.02, 0.0, -0.001])
def test_physics_dt_must_divide_the_control_period(dt):
    with pytest.raises(ValueError, match="physics_dt"):
        QuadrocopterEnv(physics_dt=dt)
    with pytest.raises(ValueError, match="physics_dt"):
        gym.make_vec(ONE, num_envs=2, physics_dt=dt)


def test_physics_dt_that_divides_is_fine():
    QuadrocopterEnv(physics_dt=0.0005)
    QuadrocopterEnv(physics_dt=0.002, control_hz=50.0)


def test_periodic_start_needs_a_lost_set():
    with pytest.raises(ValueError, match="periodic"):
        QuadrocopterEnv(start="periodic")
    with pytest.raises(ValueError, match="start"):
        QuadrocopterEnv(start="upside-down")


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"control_hz": 0.0}, "control_hz"),
        ({"episode_seconds": -1.0}, "episode_seconds"),
        ({"failure_time": -0.5}, "failure_time"),
        ({"start_height": -1.0}, "start_height"),
        ({"bounds": (1.0, 1.0)}, "bounds"),
        ({"bounds": (1.0, 0.0, 1.0)}, "bounds"),
        ({"mass_scale": (1.1, 0.9)}, "mass_scale"),
        ({"init_tilt_max": 2.0}, "init_tilt_max"),
        ({"setpoint": (0.0, float("nan"), 1.0)}, "setpoint"),
        ({"reward": {"alive": 1.0, "bogus": 1.0}}, "reward"),
        ({"max_body_rate": 0.0}, "max_body_rate"),
    ],
)
def test_bad_task_settings_name_the_field(kw, field):
    with pytest.raises(ValueError, match=field):
        QuadrocopterEnv(**kw)


def test_bad_num_envs_and_render_mode():
    with pytest.raises(ValueError, match="num_envs"):
        QuadrocopterVectorEnv(0)
    with pytest.raises(ValueError, match="num_threads"):
        QuadrocopterVectorEnv(2, num_threads=0)
    with pytest.raises(ValueError):
        QuadrocopterVectorEnv(2, autoreset_mode="sometimes")
    with pytest.raises(ValueError, match="render_mode"):
        QuadrocopterEnv(render_mode="ansi")
    with pytest.raises(ValueError, match="render_mode"):
        QuadrocopterVectorEnv(2, render_mode="ansi")


# ---------------------------------------------------------------- reset


@pytest.mark.parametrize("mask", [np.ones(2, bool), np.ones(4, bool), np.ones((3, 1), bool)])
def test_bad_reset_mask_shape(mask):
    env = QuadrocopterVectorEnv(3, autoreset_mode=AutoresetMode.DISABLED, lost=(4,))
    env.reset(seed=0)
    env.step(np.zeros((3, 4), np.float32))
    b = env.batch
    s0, t0 = b.states().copy(), b.time().copy()
    with pytest.raises(ValueError, match="reset_mask"):
        env.reset(options={"reset_mask": mask})
    assert np.array_equal(b.states(), s0) and np.array_equal(b.time(), t0)


def test_bad_seed_list_length():
    env = QuadrocopterVectorEnv(3)
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=[1, 2])


def test_seed_list_with_empty_reset_mask():
    """An all-False mask resets nothing: either the current observations come back (as with an
    int seed) or a ValueError says so (as gymnasium's SyncVectorEnv does), never a crash."""
    env = QuadrocopterVectorEnv(3, autoreset_mode=AutoresetMode.DISABLED, lost=(4,))
    obs0, _ = env.reset(seed=0)
    none = np.zeros(3, bool)
    obs_int, _ = env.reset(seed=5, options={"reset_mask": none})
    assert np.array_equal(obs_int, obs0)
    try:
        obs_list, _ = env.reset(seed=[1, 2, 3], options={"reset_mask": none})
    except ValueError:
        return
    assert np.array_equal(obs_list, obs0)
