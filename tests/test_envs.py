"""The single environment's contract: gymnasium API, seeding, physics through the env,
failures, termination reasons."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding
from gymnasium.utils.env_checker import check_env

import propfail
from propfail.envs import DEFAULT_REWARD, QuadrocopterEnv

IDS = ["propfail/Quadrocopter-v0", "propfail/LoseOne-v0", "propfail/LoseTwo-v0", "propfail/LoseThree-v0"]


def hover_action(vehicle=None) -> np.ndarray:
    """The float64 action that commands m g / 4 on every motor."""
    v = vehicle if vehicle is not None else propfail.Vehicle.paper()
    f = v.mass * v.gravity / 4.0
    return np.full(4, 2.0 * (f - v.f_min) / (v.f_max - v.f_min) - 1.0)


def rollout(env, seed, n_steps, action_seed=0):
    """Observations, rewards, flags of a seeded random-action rollout (stops at the episode end)."""
    rng = np.random.default_rng(action_seed)
    obs, _ = env.reset(seed=seed)
    out = [obs.copy()]
    for _ in range(n_steps):
        obs, r, te, tr, _ = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
        out.append(np.concatenate([obs, [r, te, tr]]))
        if te or tr:
            break
    return out


# ---------------------------------------------------------------- gymnasium API


def _check(env):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # The observation space is unbounded in position, velocity and rates on purpose.
        warnings.filterwarnings("ignore", message=r".*Box observation space (minimum|maximum) value is -?infinity")
        # check_env itself warns when handed a wrapped env (the second call below).
        warnings.filterwarnings("ignore", message=r".*is different from the unwrapped version")
        check_env(env)


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_unwrapped(env_id):
    env = gym.make(env_id)
    assert isinstance(env.unwrapped, QuadrocopterEnv)
    _check(env.unwrapped)


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_wrapped(env_id):
    _check(gym.make(env_id))


@pytest.mark.parametrize("env_id", IDS)
def test_spaces_and_step_types(env_id):
    env = gym.make(env_id)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (4,), dtype=np.float32)
    assert env.observation_space.shape == (26,) and env.observation_space.dtype == np.float32
    obs, info = env.reset(seed=3)
    assert obs.shape == (26,) and obs.dtype == np.float32 and isinstance(info, dict)
    rng = np.random.default_rng(0)
    for _ in range(100):
        obs, r, te, tr, info = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
        assert obs.dtype == np.float32 and obs.shape == (26,)
        assert env.observation_space.contains(obs), obs
        assert isinstance(r, float) and isinstance(te, bool) and isinstance(tr, bool)
        if te or tr:
            obs, _ = env.reset()


def test_registered_ids_have_native_vector_entry_point():
    for env_id in IDS:
        spec = gym.spec(env_id)
        assert spec.entry_point == "propfail.envs.quadrocopter:QuadrocopterEnv"
        assert spec.vector_entry_point == "propfail.envs.vector:QuadrocopterVectorEnv"
        # None is fine too: the env truncates by itself at episode_seconds * control_hz.
        assert spec.max_episode_steps in (None, int(round(spec.kwargs.get("episode_seconds", 10.0) * 100)))
        assert gym.make(env_id).unwrapped.config.max_episode_steps == int(round(spec.kwargs.get("episode_seconds", 10.0) * 100))


def test_task_presets():
    lost = {IDS[0]: (), IDS[1]: (4,), IDS[2]: (2, 4), IDS[3]: (2, 3, 4)}
    for env_id, expected in lost.items():
        env = gym.make(env_id).unwrapped
        assert env.config.lost == expected
        obs, _ = env.reset(seed=0)
        assert np.array_equal(obs[22:26], [1.0 if p in expected else 0.0 for p in (1, 2, 3, 4)])
    three = gym.make(IDS[3]).unwrapped
    assert three.config.vehicle.f_max == 7.6
    assert three.config.start_height >= 200.0 and three.config.max_episode_steps * three.config.control_dt >= 15.0


def test_returned_observations_are_not_aliased():
    env = QuadrocopterEnv(lost=(4,))
    obs0, _ = env.reset(seed=0)
    keep = obs0.copy()
    obs1, *_ = env.step(np.zeros(4, np.float32))
    env.step(np.ones(4, np.float32))
    assert np.array_equal(obs0, keep)
    assert not np.array_equal(obs1, keep)


def test_float32_and_float64_and_list_actions_agree():
    a = np.array([0.1, -0.3, 0.5, -0.7], dtype=np.float32)
    results = []
    for act in (a, a.astype(np.float64), [float(x) for x in a]):
        env = QuadrocopterEnv()
        env.reset(seed=1)
        results.append(env.step(act)[0])
    assert np.array_equal(results[0], results[1]) and np.array_equal(results[0], results[2])


def test_out_of_range_actions_are_clipped():
    outs = []
    for scale in (1.0, 5.0):
        env = QuadrocopterEnv()
        env.reset(seed=1)
        outs.append(env.step(np.array([1.0, -1.0, 1.0, -1.0]) * scale)[0])
    assert np.array_equal(outs[0], outs[1])


# ---------------------------------------------------------------- determinism and seeding


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_trajectory(env_id):
    a = rollout(gym.make(env_id), seed=11, n_steps=150)
    b = rollout(gym.make(env_id), seed=11, n_steps=150)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))


def test_different_seed_different_start():
    # LoseOne randomises tilt, rates, velocity, heading, mass and inertia.
    o1, _ = gym.make(IDS[1]).reset(seed=1)
    o2, _ = gym.make(IDS[1]).reset(seed=2)
    assert not np.array_equal(o1, o2)


def test_reset_with_same_seed_restarts_the_stream():
    env = gym.make(IDS[1])
    first = [env.reset(seed=5)[0], env.reset()[0]]
    again = [env.reset(seed=5)[0], env.reset()[0]]
    assert np.array_equal(first[0], again[0]) and np.array_equal(first[1], again[1])
    assert not np.array_equal(first[0], first[1])


def test_randomised_vehicle_follows_the_seed():
    env = gym.make(IDS[1]).unwrapped
    env.reset(seed=3)
    m1 = env.batch.vehicles()[0].mass
    env.reset(seed=4)
    m2 = env.batch.vehicles()[0].mass
    env.reset(seed=3)
    assert env.batch.vehicles()[0].mass == m1 and m1 != m2
    assert 0.95 * 0.5 <= m1 <= 1.05 * 0.5


def test_seeding_through_np_random_only():
    """Seeding gymnasium's generator alone fixes the first unseeded reset's episode."""

    def run(s):
        env = gym.make(IDS[1])
        env.unwrapped.np_random, _ = seeding.np_random(s)
        env.unwrapped.action_space.seed(0)
        obs, _ = env.reset()
        traj = [obs]
        for _ in range(20):
            traj.append(env.step(env.unwrapped.action_space.sample())[0])
        return np.array(traj)

    assert np.array_equal(run(42), run(42))
    assert not np.array_equal(run(42)[0], run(43)[0])


def test_unseeded_first_resets_differ():
    o1, _ = gym.make(IDS[1]).reset()
    o2, _ = gym.make(IDS[1]).reset()
    assert not np.array_equal(o1, o2)


# ---------------------------------------------------------------- physics through the env


def test_hover_is_an_equilibrium():
    env = QuadrocopterEnv()  # no loss, no randomisation
    obs0, _ = env.reset(seed=0)
    s0 = env.batch.states()[0].copy()
    a = hover_action()
    for _ in range(100):  # 1 s at 100 Hz
        obs, r, te, tr, _ = env.step(a)
        assert not (te or tr)
    s1 = env.batch.states()[0]
    assert np.max(np.abs(s1[0:3] - s0[0:3])) < 1e-9
    assert np.max(np.abs(s1[3:6])) < 1e-9
    assert np.max(np.abs(obs[0:6])) < 1e-6
    assert np.allclose(obs[6:15], np.eye(3).ravel(), atol=1e-9)
    assert np.allclose(obs[18:22], 0.5 * 9.81 / 4, rtol=1e-6)
    # Reward of a perfect hover: dt * alive.
    assert r == pytest.approx(0.01 * DEFAULT_REWARD["alive"], abs=1e-9)


def test_min_thrust_falls_and_max_thrust_climbs():
    env = QuadrocopterEnv(bounds=(10.0, 10.0, 100.0))
    env.reset(seed=0)
    for _ in range(30):
        obs, *_ = env.step(-np.ones(4))
    assert obs[2] < -0.3 and obs[5] < -1.0
    env.reset(seed=0)
    for _ in range(30):
        obs, *_ = env.step(np.ones(4))
    assert obs[2] > 0.3 and obs[5] > 1.0


def test_failure_mid_episode_sets_lost_mask_and_zero_thrust():
    kw = dict(lost=(2, 4), failure_time=0.5)
    env = QuadrocopterEnv(**kw)
    ref = QuadrocopterEnv()  # same start, no failure
    obs, _ = env.reset(seed=0)
    robs, _ = ref.reset(seed=0)
    a = hover_action()
    assert np.array_equal(obs[22:26], [0, 0, 0, 0])
    for k in range(1, 101):
        obs, *_ = env.step(a)
        robs, *_ = ref.step(a)
        t = env.batch.time()[0]
        assert t == pytest.approx(0.01 * k)
        if t < 0.5 - 1e-9:
            assert np.array_equal(obs[22:26], [0, 0, 0, 0]), t
            assert np.all(obs[18:22] > 1.0), t
            assert np.array_equal(obs, robs), t  # nothing differs before the failure
        elif t > 0.5 + 1e-9:
            assert np.array_equal(obs[22:26], [0, 1, 0, 1]), t
            assert obs[19] == 0.0 and obs[21] == 0.0, t
            assert obs[18] > 0.0 and obs[20] > 0.0, t
    # Losing two propellers at 0.5 s makes the vehicle drop by now.
    assert obs[2] < robs[2] - 0.5


def test_single_step_info_follows_the_truth_and_obs_is_fresh():
    """`info` has the truth of that step (the core's `truth()`), before and after a failure at
    0.5 s; each step's dict and observation are the caller's own: changing one changes no
    later step's."""
    env = QuadrocopterEnv(lost=(2, 4), failure_time=0.5)
    env.reset(seed=0)
    a = hover_action()
    kept = []
    for _ in range(100):
        obs, _, _, _, info = env.step(a)
        eff, times = env.batch.truth()
        assert info["effectiveness"] == tuple(eff[0]) and info["failure_time"] == tuple(times[0])
        assert isinstance(info["failure_time"], tuple) and all(type(v) is float for v in info["failure_time"])
        kept.append((obs, obs.copy(), info))
        info["mine"] = 1
        obs[:] = 99.0
    assert kept[0][2]["failure_time"] == (np.inf,) * 4
    last = kept[-1][2]
    assert last["failure_time"] == pytest.approx((np.inf, 0.5, np.inf, 0.5)) and last["effectiveness"] == (1.0, 0.0, 1.0, 0.0)
    assert len({id(o) for o, _, _ in kept}) == len(kept) and len({id(i) for _, _, i in kept}) == len(kept)
    env.reset(seed=0)
    for obs, before, _ in kept[:3]:
        again, *_ = env.step(a)
        assert np.array_equal(again, before) and not np.array_equal(again, obs)


def test_failure_at_reset_and_commands_to_lost_motors_ignored():
    results = []
    for cmd in (-1.0, 1.0):
        env = QuadrocopterEnv(lost=(3,))
        obs, _ = env.reset(seed=0)
        assert np.array_equal(obs[22:26], [0, 0, 1, 0]) and obs[20] == 0.0
        a = hover_action()
        a[2] = cmd
        for _ in range(20):
            obs, *_ = env.step(a)
        assert obs[20] == 0.0
        results.append(obs)
    assert np.array_equal(results[0], results[1])


def test_motor_lag():
    """Thrust follows a command step with the first-order lag sigma_mot (not instantly)."""
    env = QuadrocopterEnv(bounds=(10.0, 10.0, 100.0))
    env.reset(seed=0)
    obs, *_ = env.step(np.ones(4))
    f_hover = 0.5 * 9.81 / 4
    assert f_hover < obs[18] < 3.8 - 0.1  # 10 ms < sigma_mot = 15 ms: far from f_max yet
    for _ in range(20):
        obs, *_ = env.step(np.ones(4))
    assert obs[18] == pytest.approx(3.8, rel=1e-3)


def test_setpoint_kwarg():
    env = QuadrocopterEnv(setpoint=(1.0, -2.0, 12.0), start_height=10.0)
    obs, _ = env.reset(seed=0)
    # Start at (setpoint x, setpoint y, start_height): error (0, 0, -2).
    assert np.allclose(obs[0:3], [0.0, 0.0, -2.0])


# ---------------------------------------------------------------- termination


def test_crash_on_ground():
    env = gym.make(IDS[0], start_height=1.0)
    env.reset(seed=0)
    for k in range(200):
        obs, r, te, tr, info = env.step(-np.ones(4, np.float32))
        if te or tr:
            break
    assert te and not tr and info["termination"] == "crash"
    assert k < 100
    assert r < -5.0  # the crash penalty
    assert not np.any(np.isnan(obs))


def test_out_of_bounds():
    env = gym.make(IDS[0], bounds=(1.0, 1.0, 1.0))
    env.reset(seed=0)
    for _ in range(200):
        obs, r, te, tr, info = env.step(np.ones(4, np.float32))
        if te or tr:
            break
    assert te and info["termination"] == "out_of_bounds"
    assert obs[2] > 1.0


def test_no_termination_info_on_normal_steps():
    env = gym.make(IDS[0])
    env.reset(seed=0)
    _, _, te, tr, info = env.step(hover_action().astype(np.float32))
    assert not te and not tr and "termination" not in info


def test_diverged_keeps_the_last_sane_state():
    env = gym.make(IDS[0], lost=(4,), max_body_rate=2.0)
    env.reset(seed=0)
    for _ in range(500):
        obs, r, te, tr, info = env.step(hover_action())
        assert not np.any(np.isnan(obs))
        if te or tr:
            break
    assert te and info["termination"] == "diverged"
    assert np.linalg.norm(env.unwrapped.batch.states()[0][10:13]) <= 2.0
    assert np.all(np.isfinite(obs))
    # Stepping on after divergence never produces NaN either.
    for _ in range(20):
        obs, *_ = env.step(hover_action())
        assert not np.any(np.isnan(obs))


def test_non_finite_state_is_diverged_and_state_kept():
    env = QuadrocopterEnv()
    env.reset(seed=0)
    s = env.batch.states()[0].copy()
    bad = s.copy()
    bad[13:17] = [-1e200, 1e200, -1e200, 1e200]  # would overflow kappa_f w^2: refused outright
    with pytest.raises(ValueError, match="state"):
        env.batch.set_state(0, list(bad))
    # The largest speeds set_state takes spin the body past max_body_rate within one substep.
    s[13:17] = [-1e6, 1e6, -1e6, -1e6]
    env.batch.set_state(0, list(s))
    obs, r, te, tr, info = env.step(hover_action())
    assert te and info["termination"] == "diverged"
    # The last sane state is kept: finite, with the body rate still below the limit.
    kept = env.batch.states()[0]
    assert np.all(np.isfinite(kept)) and np.linalg.norm(kept[10:13]) <= env.config.max_body_rate
    assert np.all(np.isfinite(obs)) and np.isfinite(r)


def test_truncation_at_episode_length():
    env = QuadrocopterEnv(episode_seconds=0.2)
    env.reset(seed=0)
    flags = [env.step(hover_action())[2:4] for _ in range(20)]
    assert flags[:19] == [(False, False)] * 19 and flags[19] == (False, True)
    env = QuadrocopterEnv(max_episode_steps=7)
    env.reset(seed=0)
    flags = [env.step(hover_action())[3] for _ in range(7)]
    assert flags == [False] * 6 + [True]


def test_make_honours_episode_seconds_longer_than_default():
    """gym.make(id, episode_seconds=...) must truncate at episode_seconds * control_hz steps,
    not at the spec's max_episode_steps computed from the registered default."""
    env = gym.make(IDS[0], episode_seconds=12.0)
    env.reset(seed=0)
    a = hover_action()
    for k in range(1, 1201):
        _, _, te, tr, _ = env.step(a)
        if te or tr:
            break
    assert (k, te, tr) == (1200, False, True)
