"""Hardening, case by case: caps checked before allocation, plausibility checks at
construction, strict types, nothing changed by a rejected call, and the env lifecycle (close,
pickle, copy, concurrent use, gym.make's max_episode_steps). The property-based sweep over the
same ground is tests/fuzz/."""

from __future__ import annotations

import copy
import pickle
import threading
import time

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ClosedEnvironmentError

import propfail
from propfail import EnvConfig, Vehicle
from propfail import analysis as an
from propfail._core import LqrController

ONE = "propfail/LoseOne-v0"


def _raises(exc, match, fn, *args, **kwargs):
    with pytest.raises(exc, match=match):
        fn(*args, **kwargs)


@pytest.mark.parametrize("kwargs, field", [
    ({"physics_dt": 1e-9}, "physics_dt"),           # 10^7 substeps per step
    ({"control_hz": 1e6}, "control_hz"),
    ({"max_body_rate": float("inf")}, "max_body_rate"),
    ({"max_body_rate": 1e5}, "max_body_rate"),
    ({"vehicle": {"f_max": 1e300}}, "f_max"),
    ({"vehicle": {"gravity": 1e300}}, "gravity"),
    ({"linear_drag": 3e4}, "linear_drag"),           # RK4 at 1 ms would overflow
    ({"inertia_scale": 0.01}, "inertia_scale"),      # negative body inertia
    ({"start_offset": (0.0, 0.0, 20.0)}, "bounds"),  # starts outside the box
    ({"start_yaw_rate": 2000.0}, "start_yaw_rate"),  # above max_body_rate
    ({"setpoint": (0.0, 0.0, 1e30)}, "setpoint"),    # beyond float32's useful range
    ({"init_vel_max": 1e20}, "init_vel_max"),
    ({"reward": {"pos": 1e300}}, "reward_pos"),
])
def test_nonphysical_settings_are_rejected_at_construction(kwargs, field):
    _raises(ValueError, field, EnvConfig, lost=(4,), **kwargs)


@pytest.mark.parametrize("kwargs, field", [
    ({"lost": "24"}, "lost"), ({"lost": [4.9]}, "lost"), ({"lost": (3.13, 1.02)}, "lost"),
    ({"control_hz": True}, "control_hz"), ({"random_yaw": "no"}, "random_yaw"),
    ({"random_yaw": 1}, "random_yaw"), ({"failure_time": "1"}, "failure_time"),
    ({"max_episode_steps": 15.7}, "max_episode_steps"), ({"start": 1}, "start"),
    ({"bounds": "xyz"}, "bounds"), ({"reward": [1.0]}, "reward"), ({"mass_scale": 1 + 2j}, "mass_scale"),
])
def test_wrong_types_are_type_errors_naming_the_keyword(kwargs, field):
    _raises(TypeError, field, EnvConfig, **kwargs)


def test_numpy_scalars_are_numbers_and_unknown_keywords_are_named():
    cfg = EnvConfig(control_hz=np.int64(100), episode_seconds=np.float32(2.0), max_episode_steps=np.int32(50))
    assert (cfg.control_hz, cfg.max_episode_steps) == (100.0, 50)
    _raises(TypeError, "unexpected keyword argument 'contol_hz'", EnvConfig, contol_hz=100)
    _raises(ValueError, "max_episode_steps", EnvConfig, max_episode_steps=0)


def test_caps_are_checked_before_anything_is_allocated():
    cfg = EnvConfig(lost=(4,))
    t = time.perf_counter()
    for n in (10**9, 2**63, 2**70):
        _raises(ValueError, "num_envs", propfail.BatchEnv, cfg, n, 0)
    _raises(TypeError, "num_envs", propfail.BatchEnv, cfg, True, 0)
    _raises(ValueError, "num_envs", gym.make_vec, ONE, num_envs=10**9)
    _raises(ValueError, "control_hz", LqrController, Vehicle.paper(), (4,), 1e-9)
    _raises(ValueError, "num_envs", LqrController, Vehicle.paper(), (4,), 0.01, 10**9)
    assert time.perf_counter() - t < 5.0


def test_analysis_terminates_with_value_errors_on_extreme_inputs():
    # These used to hang with the GIL held or panic (PanicException).
    t = time.perf_counter()
    _raises(ValueError, "overflow", an.controllability_rank, np.eye(4) * 1e110, np.ones((4, 1)), tol=1.0)
    assert an.controllability_rank(np.eye(3) * 1e-200, np.eye(3, 1) * 1e-200) in range(4)
    _raises(ValueError, "tol", an.controllability_rank, np.eye(3), np.eye(3, 1), tol=float("nan"))
    _raises(ValueError, "dt", an.discretize, np.eye(4), np.ones((4, 1)), 1e300)
    _raises(ValueError, "dt", an.lqr, -np.eye(2), np.ones((2, 1)), np.eye(2), np.eye(1), dt=1e300)
    _raises(ValueError, "gravity", Vehicle.paper, gravity=1e300)
    _raises(TypeError, "complex", an.controllability_rank, np.eye(2) * (1 + 1j), np.ones((2, 1)))
    # The largest gravity allowed still gives an answer (a solution far outside the limits).
    assert not an.periodic_solution(Vehicle.paper(gravity=1e3), (4,)).within_limits
    assert time.perf_counter() - t < 10.0
    assert issubclass(propfail.ConvergenceError, ValueError) and issubclass(propfail.InternalError, RuntimeError)


@pytest.mark.parametrize("seed, exc", [(-1, ValueError), (2**64, ValueError), ("1.0", TypeError), (True, TypeError),
                                       (1.5, TypeError), ([7, 8, "x"], TypeError), ([1, 2], ValueError)])
def test_rejected_resets_change_nothing(seed, exc):
    env, twin = (gym.make_vec(ONE, num_envs=3) for _ in range(2))
    for e in (env, twin):
        e.reset(seed=5)
        e.step(np.full((3, 4), 0.2, dtype=np.float32))
    with pytest.raises(exc, match="seed"):
        env.reset(seed=seed)
    assert np.array_equal(env.batch.states(), twin.batch.states())
    assert env.np_random.bit_generator.state == twin.np_random.bit_generator.state
    a = np.full((3, 4), -0.1, dtype=np.float32)
    assert np.array_equal(env.step(a)[0], twin.step(a)[0])


def test_single_env_seeds_and_options_are_checked():
    env = gym.make(ONE).unwrapped
    for seed, exc in ((-1, ValueError), (2**64, ValueError), ("3", TypeError), (np.bool_(True), TypeError)):
        _raises(exc, "seed", env.reset, seed=seed)
    env.reset(seed=np.uint64(2**64 - 1))
    _raises(ValueError, "options", env.reset, options={"reset_mask": None})


def _roll(env, actions):
    return [env.step(a)[0] for a in actions]


@pytest.mark.parametrize("how", ["pickle", "copy", "deepcopy"])
def test_a_copied_env_continues_bit_identically_and_independently(how):
    env = gym.make("propfail/LoseThree-v0").unwrapped
    env.reset(seed=11)
    rng = np.random.default_rng(0)
    _roll(env, rng.uniform(-1, 1, (7, 4)).astype(np.float32))
    dup = {"pickle": lambda e: pickle.loads(pickle.dumps(e)), "copy": copy.copy, "deepcopy": copy.deepcopy}[how](env)
    assert dup.batch is not env.batch
    actions = rng.uniform(-1, 1, (40, 4)).astype(np.float32)
    ours, theirs = _roll(env, actions), _roll(dup, actions)
    assert all(np.array_equal(a, b) for a, b in zip(ours, theirs))
    # The copy's random stream is the original's: the next episodes match too.
    assert np.array_equal(env.reset()[0], dup.reset()[0])
    dup.step(actions[0])
    assert not np.array_equal(env.batch.states(), dup.batch.states())


def test_vector_env_pickles_with_its_autoreset_state():
    env = gym.make_vec(ONE, num_envs=4, autoreset_mode="same_step")
    env.reset(seed=2)
    a = np.ones((4, 4), dtype=np.float32)
    for _ in range(30):
        env.step(a)
    dup = pickle.loads(pickle.dumps(env))
    for _ in range(30):
        o1, r1, *_ = env.step(a)
        o2, r2, *_ = dup.step(a)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2)


def test_lqr_controller_pickles_with_its_memory():
    env = gym.make(ONE).unwrapped
    ctrl = LqrController(env.config.vehicle, (4,), env.config.control_dt, 2, omega_n=0.8)
    obs = np.repeat(env.reset(seed=0)[0][None], 2, axis=0)
    for _ in range(25):
        ctrl.act(obs)
    dup = pickle.loads(pickle.dumps(ctrl))
    assert dup.options()["omega_n"] == 0.8
    for _ in range(25):
        assert np.array_equal(ctrl.act(obs), dup.act(obs))
    with pytest.raises(ValueError, match="memory"):
        dup.__setstate__([[0.0]] * 2)


def test_use_after_close_raises():
    env = gym.make(ONE)
    env.reset(seed=0)
    env.close()
    _raises(ClosedEnvironmentError, "closed", env.step, env.action_space.sample())
    _raises(ClosedEnvironmentError, "closed", env.reset)
    venv = gym.make_vec(ONE, num_envs=2)
    venv.reset(seed=0)
    venv.close()
    _raises(ClosedEnvironmentError, "closed", venv.step, np.zeros((2, 4), dtype=np.float32))


def test_concurrent_use_of_one_env_is_a_clear_error():
    env = gym.make_vec(ONE, num_envs=8192)
    env.reset(seed=0)
    a = np.zeros((8192, 4), dtype=np.float32)
    errors: list[BaseException] = []

    def run():
        try:
            for _ in range(30):
                env.step(a)
        except BaseException as e:  # noqa: BLE001 - collected for the assertion
            errors.append(e)

    threads = [threading.Thread(target=run) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors, "two threads stepping one env never overlapped"
    assert all(isinstance(e, RuntimeError) and "another thread" in str(e) for e in errors)


def test_make_max_episode_steps_wins_over_episode_seconds():
    env = gym.make("propfail/Quadrocopter-v0", max_episode_steps=30, episode_seconds=0.1)
    assert env.unwrapped.config.max_episode_steps == 30
    env.reset(seed=0)
    hover = np.full(4, 2 * (0.5 * 9.81 / 4 - 0.2) / (3.8 - 0.2) - 1, dtype=np.float32)
    for k in range(1, 31):
        *_, truncated, _ = env.step(hover)
        assert truncated == (k == 30), k
    assert gym.make(env.spec).unwrapped.config.max_episode_steps == 30
    assert gym.make("propfail/LoseThree-v0").unwrapped.config.max_episode_steps == 2000
