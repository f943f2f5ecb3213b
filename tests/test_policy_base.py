"""propfail.policies.base: the one memory-per-env base every policy is built on (no torch)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import propfail  # noqa: F401  (registers the ids)
from propfail.policies import EnvMemory, LatchedHandover, LqrPolicy, Policy


class Counter(Policy):
    """Remembers the steps flown per env; action 0 is that count (before this step)."""

    def __init__(self):
        super().__init__()
        self.allocations = 0

    def _allocate(self, n):
        self.allocations += 1
        self.steps = np.zeros(n, dtype=np.int64)

    def _restart(self, mask):
        self.steps[mask] = 0

    def _act(self, obs, state, starts, deterministic):
        a = np.zeros((len(obs), 4), dtype=np.float32)
        a[:, 0] = self.steps
        self.steps += 1
        return a, state


class Recurrent(Policy):
    """SB3-style recurrent state: a per-env sum of the observations' first entry, zeroed at an
    episode start; the action is the state before this step."""

    def _act(self, obs, state, starts, deterministic):
        h = np.zeros(len(obs)) if state is None else np.array(state, dtype=np.float64)
        h[starts] = 0.0
        a = np.zeros((len(obs), 4), dtype=np.float32)
        a[:, 0] = h
        return a, h + obs[:, 0]


def _obs(n, value=0.0):
    return np.full((n, 26), value, dtype=np.float32)


def test_batch_size_change_starts_every_env_afresh():
    p = Counter()
    assert p.num_envs is None
    for _ in range(3):
        p.predict(_obs(4))
    a, _ = p.predict(_obs(4))
    np.testing.assert_array_equal(a[:, 0], 3)
    a, _ = p.predict(_obs(2))
    assert p.num_envs == 2 and p.allocations == 2
    np.testing.assert_array_equal(a[:, 0], 0)
    a, _ = p.predict(_obs(1)[0])  # one observation is a batch of one
    assert a.shape == (4,) and a[0] == 0 and p.num_envs == 1


def test_episode_start_restarts_only_the_flagged_envs():
    p = Counter()
    for _ in range(3):
        p.predict(_obs(4))
    a, _ = p.predict(_obs(4), episode_start=np.array([True, False, True, False]))
    np.testing.assert_array_equal(a[:, 0], [0, 3, 0, 3])
    a, _ = p.predict(_obs(4), episode_start=[0, 0, 0, 0])  # SB3 may pass numbers
    np.testing.assert_array_equal(a[:, 0], [1, 4, 1, 4])
    p.reset(np.array([False, True, False, False]))
    a, _ = p.predict(_obs(4))
    np.testing.assert_array_equal(a[:, 0], [2, 0, 2, 5])
    p.reset()
    a, _ = p.predict(_obs(4))
    np.testing.assert_array_equal(a[:, 0], 0)
    assert p.allocations == 1


def test_bad_arguments_leave_the_memory_as_it_was():
    p = Counter()
    for _ in range(2):
        p.predict(_obs(3))
    before = p.steps.copy()
    with pytest.raises(ValueError, match="episode_start: expected 3 flags"):
        p.predict(_obs(3), episode_start=np.ones(2, dtype=bool))
    with pytest.raises(ValueError, match="episode_start: expected 5 flags"):
        p.predict(_obs(5), episode_start=np.ones(3, dtype=bool))  # not even re-laid out for 5
    with pytest.raises(TypeError, match="episode_start"):
        p.predict(_obs(3), episode_start=np.array(["yes"] * 3))
    with pytest.raises(ValueError, match="observation: expected shape"):
        p.predict(np.zeros((3, 25)))
    with pytest.raises(ValueError, match="observation: must be finite"):
        p.predict(np.full((3, 26), np.nan), episode_start=np.ones(3, dtype=bool))
    with pytest.raises(ValueError, match="mask: expected 3 flags"):
        p.reset(np.ones(4, dtype=bool))
    assert p.num_envs == 3 and p.allocations == 1
    np.testing.assert_array_equal(p.steps, before)


def test_fixed_batch_size_is_checked_before_the_memory_changes():
    p = Counter()
    p.fixed_num_envs = 3
    p.predict(_obs(3))
    with pytest.raises(ValueError, match="flies 3 envs, got 4"):
        p.predict(_obs(4))
    assert p.num_envs == 3 and p.allocations == 1 and p.steps.tolist() == [1, 1, 1]


def test_state_passes_through_a_memoryless_policy():
    token = object()
    _, state = Counter().predict(_obs(2), state=token)
    assert state is token
    lqr = LqrPolicy.for_env(gym.make("propfail/LoseOne-v0"))
    obs, _ = gym.make("propfail/LoseOne-v0").reset(seed=0)
    _, state = lqr.predict(obs, state=token)
    assert state is token
    assert lqr.predict(obs)[1] is None


def test_a_subclass_returns_a_recurrent_state():
    p = Recurrent()
    a, h = p.predict(_obs(3, 1.0))  # first batch: every env starts
    np.testing.assert_array_equal(a[:, 0], 0)
    np.testing.assert_array_equal(h, [1, 1, 1])
    a, h = p.predict(_obs(3, 2.0), state=h)
    np.testing.assert_array_equal(a[:, 0], [1, 1, 1])
    a, h = p.predict(_obs(3, 1.0), state=h, episode_start=np.array([False, True, False]))
    np.testing.assert_array_equal(a[:, 0], [3, 0, 3])  # the flagged env's state starts afresh
    np.testing.assert_array_equal(h, [4, 1, 4])


def test_the_base_alone_does_not_act():
    with pytest.raises(NotImplementedError):
        Policy().predict(_obs(1))


def test_latched_handover_latches_after_the_hold_and_stays():
    latch = LatchedHandover()
    assert latch.latched.shape == (0,)
    latch.start(3)
    seq = [[True, True, False], [True, False, True], [False, True, True], [False, False, True]]
    out = [latch.update(np.array(s), 2).copy() for s in seq]
    np.testing.assert_array_equal(out[0], [False, False, False])
    np.testing.assert_array_equal(out[1], [True, False, False])  # env 0: two steps in a row
    np.testing.assert_array_equal(out[2], [True, False, True])  # env 1's run was broken
    np.testing.assert_array_equal(out[3], [True, False, True])  # latched for the episode
    latch.reset(np.array([True, False, False]))
    np.testing.assert_array_equal(latch.latched, [False, False, True])
    np.testing.assert_array_equal(latch.update(np.array([True, True, True]), np.array([1, 5, 5])), [True, False, True])
    with pytest.raises(ValueError, match="inside"):
        latch.update(np.ones(2, dtype=bool), 2)


def test_lqr_restart_matches_a_fresh_controller():
    """An env flagged in `episode_start` gets the action a fresh LQR gives; the others keep
    their memory (the outer loop's filter has moved, so their actions differ)."""
    env = gym.make_vec("propfail/LoseOne-v0", num_envs=3, vectorization_mode="vector_entry_point")
    obs, _ = env.reset(seed=1)
    first = obs.copy()
    lqr = LqrPolicy.for_env(env)
    for _ in range(50):
        a, _ = lqr.predict(obs)
        obs = env.step(a)[0]
    assert lqr.spinning_up.shape == (3,)
    again, _ = lqr.predict(first, episode_start=np.array([True, False, False]))
    fresh, _ = LqrPolicy.for_env(env).predict(first)
    np.testing.assert_array_equal(again[0], fresh[0])
    assert not np.array_equal(again[1:], fresh[1:])


def test_env_memory_parts_follow_their_holder():
    class Holder(EnvMemory):
        def __init__(self):
            super().__init__()
            self.part = Counter()

        def _allocate(self, n):
            self.part.start(n)

        def _restart(self, mask):
            self.part.reset(mask)

    h = Holder()
    h.begin(2)
    assert h.part.num_envs == 2
    h.part.predict(_obs(2))
    h.begin(2, np.array([False, True]))
    np.testing.assert_array_equal(h.part.steps, [1, 0])
    h.begin(5)
    assert h.part.num_envs == 5 and h.part.allocations == 2


def test_residual_map_holds_the_lqr_memory_per_env():
    """ResidualLqr with a zero correction flies exactly the LQR, restarts it with
    `episode_start`, and its hand-over latches (silencing the correction) in the LQR's basin."""
    from propfail.policies import ResidualLqr

    kwargs = gym.spec("propfail/LoseOne-v0").kwargs
    env = gym.make_vec("propfail/LoseOne-v0", num_envs=2, vectorization_mode="vector_entry_point", start="periodic")
    obs, _ = env.reset(seed=4)
    first = obs.copy()
    res = ResidualLqr(kwargs, scale=2.0, handover={"min_yaw_rate": 5.0, "min_up": 0.5, "hold_s": 0.05})
    lqr = LqrPolicy.for_env(env)
    zero = np.zeros((2, 4), dtype=np.float32)
    for _ in range(20):
        a = res(obs, zero)
        np.testing.assert_array_equal(a, lqr.predict(obs)[0])
        obs = env.step(a)[0]
    assert res.handed_over.all()  # on the periodic solution: in the basin from the start
    np.testing.assert_array_equal(res(obs, np.ones((2, 4), dtype=np.float32)), lqr.predict(obs)[0])  # latched: no correction
    again = res(first, zero, episode_start=np.array([True, False]))
    fresh, _ = LqrPolicy.for_env(env).predict(first)
    np.testing.assert_array_equal(again[0], fresh[0])
    assert res.handed_over.tolist() == [False, True]
    with pytest.raises(ValueError, match="residual"):
        res(obs, np.zeros((3, 4)))
