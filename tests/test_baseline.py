"""The LQR baseline: call shape, closed loop on the nonlinear sim, bad input."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import propfail  # noqa: F401
from propfail.baselines import LqrPolicy
from propfail.envs import QuadrocopterEnv


def fly(env, policy, seconds):
    obs, _ = env.reset(seed=0)
    policy.reset()
    hz = env.config.control_hz
    zs, errs = [], []
    for _ in range(int(seconds * hz)):
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        zs.append(env.batch.states()[0][2])
        errs.append(np.linalg.norm(obs[:3]))
        if terminated:
            return False, np.array(zs), np.array(errs), info
    return True, np.array(zs), np.array(errs), {}


@pytest.mark.parametrize("hz", [100, 1000])
def test_one_lost_spin_up_hands_over_and_holds(hz):
    env = QuadrocopterEnv(lost=(4,), start_height=10.0, control_hz=hz, episode_seconds=12)
    policy = LqrPolicy.for_env(env)
    obs, _ = env.reset(seed=0)
    policy.reset()
    handover = None
    for k in range(int(12 * hz)):
        action, _ = policy.predict(obs)
        if handover is None and not policy.spinning_up[0]:
            handover = k / hz
        obs, _, terminated, _, info = env.step(action)
        assert not terminated, info
    assert handover is not None and handover < 1.0  # measured 0.43-0.45 s
    assert np.linalg.norm(obs[:3]) < 0.15  # measured ~1 cm after 12 s


def test_two_lost_from_hover_and_three_lost_from_periodic():
    env = QuadrocopterEnv(lost=(2, 4), start_height=10.0, episode_seconds=10)
    ok, zs, errs, info = fly(env, LqrPolicy.for_env(env), 10)
    assert ok, info
    assert 10.0 - zs.min() < 0.2 and errs[-1] < 0.05  # measured 0.04 m lost, ~0 m error
    env = QuadrocopterEnv(lost=(2, 3, 4), f_max=7.6, start="periodic", start_height=10.0, start_offset=(1, 0, 1))
    ok, zs, errs, info = fly(env, LqrPolicy.for_env(env), 15)
    assert ok, info
    assert errs[-100:].max() < 0.15  # no steady height offset with the orbit filter


def test_two_lost_takes_off_from_the_ground():
    weight = propfail.Vehicle.paper().weight
    env = QuadrocopterEnv(lost=(2, 4), start_height=0.0, ground="contact", setpoint=(0, 0, 2), episode_seconds=12)
    policy = LqrPolicy.for_env(env, spin_up_thrust_max=0.9 * weight)
    ok, zs, errs, info = fly(env, policy, 12)
    assert ok, info
    assert zs[:100].max() < 1e-9  # on the ground while spinning up
    assert errs[-1] < 0.05


def test_lqr_from_hover_fails_with_three_lost():
    env = QuadrocopterEnv(lost=(2, 3, 4), f_max=7.6, start_height=30.0, bounds=(100, 100, 100), episode_seconds=15)
    ok, *_ = fly(env, LqrPolicy.for_env(env), 15)
    assert not ok


def test_predict_call_shapes_single_and_batch():
    venv = gym.make_vec("propfail/LoseOne-v0", num_envs=5)
    policy = LqrPolicy.for_env(venv)
    obs, _ = venv.reset(seed=3)
    actions, state = policy.predict(obs, episode_start=np.ones(5, bool))
    assert actions.shape == (5, 4) and actions.dtype == np.float32 and state is None
    assert np.all(np.abs(actions) <= 1.0)
    assert actions[0, 3] == -1.0  # lost propeller 4
    single, _ = policy.predict(obs[0])
    assert single.shape == (4,)
    # The same controller memory gives the same action for the same first observation.
    p2 = LqrPolicy.for_env(gym.make("propfail/LoseOne-v0"))
    a2, _ = p2.predict(obs[0])
    np.testing.assert_array_equal(single, a2)


def test_bad_inputs():
    with pytest.raises(ValueError, match="lost"):
        LqrPolicy.for_env(gym.make("propfail/Quadrocopter-v0"))
    with pytest.raises(ValueError, match="lost"):
        LqrPolicy(propfail.Vehicle.paper(), (1, 2), 100.0)
    policy = LqrPolicy.for_env(gym.make("propfail/LoseTwo-v0"))
    with pytest.raises(ValueError, match="26"):
        policy.predict(np.zeros(25, np.float32))
    with pytest.raises(ValueError, match="finite"):
        policy.predict(np.full(26, np.nan, np.float32))
    with pytest.raises(TypeError, match="unknown LQR option"):
        LqrPolicy.for_env(gym.make("propfail/LoseTwo-v0"), bogus=1.0)
    with pytest.raises(ValueError, match="omega_n"):
        LqrPolicy.for_env(gym.make("propfail/LoseTwo-v0"), omega_n=-1.0)
    with pytest.raises(TypeError, match="propfail environment"):
        LqrPolicy.for_env(object())
