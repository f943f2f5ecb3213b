"""The native vector env: make_vec, shapes, autoreset against gymnasium's own SyncVectorEnv,
env i == single env, determinism across batch sizes and thread counts."""

from __future__ import annotations

from functools import partial

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import propfail
from propfail.envs import QuadrocopterEnv, QuadrocopterVectorEnv

IDS = ["propfail/Quadrocopter-v0", "propfail/LoseOne-v0", "propfail/LoseTwo-v0", "propfail/LoseThree-v0"]

# Episodes that end both ways within 20 steps: from 0.3 m with a random vertical speed and low
# thrust some envs crash, the others are truncated at 20 steps.
ENDING = dict(start_height=0.3, init_vel_max=2.0, init_tilt_max=0.1, max_episode_steps=20)


def hover_action():
    v = propfail.Vehicle.paper()
    f = v.mass * v.gravity / 4.0
    return 2.0 * (f - v.f_min) / (v.f_max - v.f_min) - 1.0


def low_thrust_actions(rng, n):
    return rng.uniform(-1.0, -0.8, (n, 4)).astype(np.float32)


# ---------------------------------------------------------------- make_vec, shapes


@pytest.mark.parametrize("env_id", IDS)
def test_make_vec_is_native_with_batched_spaces(env_id):
    n = 5
    env = gym.make_vec(env_id, num_envs=n)
    assert type(env) is QuadrocopterVectorEnv
    assert env.num_envs == n
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert env.single_action_space == gym.spaces.Box(-1.0, 1.0, (4,), dtype=np.float32)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (n, 4), dtype=np.float32)
    assert env.single_observation_space == gym.make(env_id).observation_space
    assert env.observation_space.shape == (n, 26) and env.observation_space.dtype == np.float32
    obs, info = env.reset(seed=0)
    assert obs.shape == (n, 26) and obs.dtype == np.float32 and isinstance(info, dict)
    assert env.observation_space.contains(obs)
    env.action_space.seed(0)
    for _ in range(20):
        obs, r, te, tr, info = env.step(env.action_space.sample())
        assert obs.shape == (n, 26) and obs.dtype == np.float32
        assert r.shape == (n,) and r.dtype == np.float64
        assert te.shape == (n,) and te.dtype == np.bool_
        assert tr.shape == (n,) and tr.dtype == np.bool_
        assert isinstance(info, dict)
        assert env.observation_space.contains(obs)


def test_make_vec_passes_kwargs():
    env = gym.make_vec(IDS[0], num_envs=2, lost=(1, 2), num_threads=1, autoreset_mode=AutoresetMode.SAME_STEP)
    assert env.config.lost == (1, 2)
    assert env.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    obs, _ = env.reset(seed=0)
    assert np.array_equal(obs[:, 22:26], [[1, 1, 0, 0]] * 2)


def test_spec_max_episode_steps_truncates():
    env = gym.make_vec(IDS[0], num_envs=3)
    assert env.spec.max_episode_steps in (None, 1000)  # registered default: 10 s at 100 Hz
    env.reset(seed=0)
    a = np.full((3, 4), hover_action())
    for k in range(1, 1001):
        _, r, te, tr, _ = env.step(a)
        assert not te.any()
        if k < 1000:
            assert not tr.any(), k
    assert tr.all()
    # NEXT_STEP: the step after the truncation resets, reward 0.
    obs, r, te, tr, _ = env.step(a)
    assert np.array_equal(r, np.zeros(3)) and not te.any() and not tr.any()
    assert np.max(np.abs(obs[:, 0:6])) < 1e-6


def test_make_vec_max_episode_steps_kwarg():
    env = gym.make_vec(IDS[1], num_envs=2, max_episode_steps=5)
    env.reset(seed=0)
    flags = [env.step(np.zeros((2, 4), np.float32))[3].copy() for _ in range(5)]
    assert not np.any(flags[:4]) and flags[4].all()


def test_make_vec_honours_episode_seconds():
    """make_vec(id, episode_seconds=...) must give episodes of that length (as gym.make's env
    does), not the spec's max_episode_steps of the registered default."""
    env = gym.make_vec(IDS[0], num_envs=2, episode_seconds=0.05)
    env.reset(seed=0)
    a = np.full((2, 4), hover_action())
    flags = [env.step(a)[3].copy() for _ in range(5)]
    assert not np.any(flags[:4]) and flags[4].all()


def test_returned_arrays_are_not_aliased():
    env = QuadrocopterVectorEnv(2, lost=(4,))
    obs0, _ = env.reset(seed=0)
    keep = obs0.copy()
    out1 = env.step(np.zeros((2, 4), np.float32))
    keep1 = [x.copy() for x in out1[:4]]
    env.step(np.ones((2, 4), np.float32))
    assert np.array_equal(obs0, keep)
    assert all(np.array_equal(x, y) for x, y in zip(out1[:4], keep1))


def test_non_contiguous_actions():
    rng = np.random.default_rng(0)
    wide = rng.uniform(-1, 1, (4, 8))
    a = QuadrocopterVectorEnv(4, lost=(4,))
    b = QuadrocopterVectorEnv(4, lost=(4,))
    a.reset(seed=0)
    b.reset(seed=0)
    oa = a.step(wide[:, ::2])[0]
    ob = b.step(np.ascontiguousarray(wide[:, ::2]))[0]
    assert np.array_equal(oa, ob)


# ---------------------------------------------------------------- autoreset vs SyncVectorEnv


def _pair(n, mode, kw):
    native = QuadrocopterVectorEnv(n, autoreset_mode=mode, **kw)
    sync = SyncVectorEnv([partial(QuadrocopterEnv, **kw) for _ in range(n)], autoreset_mode=mode)
    return native, sync


def _same_reasons(ni, si):
    # Termination reasons: the native env codes them (propfail.REASONS), the Python env names them.
    assert np.array_equal(ni["_termination"], si["_termination"])
    for i in np.flatnonzero(si["_termination"]):
        assert propfail.REASONS[ni["termination"][i]] == si["termination"][i]


def _same_infos(ni, si, n, mode):
    if mode == AutoresetMode.SAME_STEP:
        assert ("_final_obs" in ni) == ("_final_obs" in si)
        if "_final_obs" in si:
            assert np.array_equal(ni["_final_obs"], si["_final_obs"])
            assert np.array_equal(ni["_final_info"], si["_final_info"])
            for i in range(n):
                if si["_final_obs"][i]:
                    assert ni["final_obs"][i].dtype == np.float32
                    assert np.array_equal(ni["final_obs"][i], si["final_obs"][i])
            if "_termination" in si["final_info"]:
                _same_reasons(ni["final_info"], si["final_info"])
            else:
                assert not ni["final_info"].get("_termination", np.zeros(n, bool)).any()
        # The native env also reports `termination` at the top level (documented); gymnasium's
        # SyncVectorEnv has only the reset's (empty) info there.
    else:
        assert "final_obs" not in ni
        assert ("_termination" in ni) == ("_termination" in si)
        if "_termination" in si:
            _same_reasons(ni, si)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_autoreset_matches_sync_vector_env(mode):
    n = 6
    native, sync = _pair(n, mode, ENDING)
    on, _ = native.reset(seed=0)
    os_, _ = sync.reset(seed=0)
    assert np.array_equal(on, os_)
    rng = np.random.default_rng(7)
    seen_term = seen_trunc = seen_reset = 0
    done_prev = np.zeros(n, bool)
    for _ in range(100):
        a = low_thrust_actions(rng, n)
        on, rn, ten, trn, ni = native.step(a)
        os_, rs, tes, trs, si = sync.step(a)
        assert np.array_equal(on, os_)
        assert np.array_equal(rn, rs)
        assert np.array_equal(ten, tes) and np.array_equal(trn, trs)
        _same_infos(ni, si, n, mode)
        seen_term += ten.sum()
        seen_trunc += trn.sum()
        seen_reset += ni["_final_obs"].sum() if "_final_obs" in ni else done_prev.sum()
        done_prev = ten | trn
    # The comparison covered both ways to end an episode and the resets after them.
    assert seen_term >= 3 and seen_trunc >= 3 and seen_reset >= 3


def test_next_step_semantics():
    n = 4
    env = QuadrocopterVectorEnv(n, **ENDING)
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    done_prev = np.zeros(n, bool)
    checked = 0
    for _ in range(80):
        obs, r, te, tr, info = env.step(low_thrust_actions(rng, n))
        for i in np.flatnonzero(done_prev):
            # The step after an episode's end is the reset: first obs, reward 0, no flags.
            assert r[i] == 0.0 and not te[i] and not tr[i]
            assert env.batch.time()[i] == 0.0
            checked += 1
        if te.any():
            assert np.array_equal(info["_termination"], te)
            assert all(propfail.REASONS[c] == "crash" for c in info["termination"][te])
        done_prev = te | tr
    assert checked >= 4


def test_same_step_semantics():
    n = 4
    env = QuadrocopterVectorEnv(n, autoreset_mode=AutoresetMode.SAME_STEP, **ENDING)
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    checked = 0
    for _ in range(80):
        obs, r, te, tr, info = env.step(low_thrust_actions(rng, n))
        done = te | tr
        if done.any():
            assert np.array_equal(info["_final_obs"], done)
            for i in np.flatnonzero(done):
                fo = info["final_obs"][i]
                assert fo.shape == (26,) and not np.array_equal(fo, obs[i])
                assert env.batch.time()[i] == 0.0  # obs[i] is the new episode's first
                if te[i]:  # crashed: the final observation is at or below the ground
                    assert fo[2] <= -ENDING["start_height"]
                checked += 1
            assert all(info["final_obs"][i] is None for i in np.flatnonzero(~done))
        else:
            assert "final_obs" not in info
    assert checked >= 4


def test_disabled_mode_with_reset_mask_matches_sync():
    n = 5
    mode = AutoresetMode.DISABLED
    native, sync = _pair(n, mode, ENDING)
    assert np.array_equal(native.reset(seed=9)[0], sync.reset(seed=9)[0])
    rng = np.random.default_rng(3)
    resets = 0
    for _ in range(90):
        a = low_thrust_actions(rng, n)
        on, rn, ten, trn, _ = native.step(a)
        os_, rs, tes, trs, _ = sync.step(a)
        assert np.array_equal(on, os_) and np.array_equal(rn, rs)
        assert np.array_equal(ten, tes) and np.array_equal(trn, trs)
        done = ten | trn
        if done.any():
            t_before = native.batch.time().copy()
            on, _ = native.reset(options={"reset_mask": done.copy()})
            os_, _ = sync.reset(options={"reset_mask": done.copy()})
            assert np.array_equal(on, os_)
            t_after = native.batch.time()
            assert np.all(t_after[done] == 0.0)
            assert np.array_equal(t_after[~done], t_before[~done])  # others untouched
            resets += 1
    assert resets >= 3


def test_disabled_mode_does_not_reset_by_itself():
    env = QuadrocopterVectorEnv(2, autoreset_mode=AutoresetMode.DISABLED, max_episode_steps=3)
    env.reset(seed=0)
    a = np.full((2, 4), hover_action())
    for _ in range(3):
        *_, info = env.step(a)
    t = env.batch.time().copy()
    assert np.allclose(t, 0.03)
    obs, r, te, tr, info = env.step(a)
    assert "final_obs" not in info and np.all(env.batch.time() > t)


def test_reset_mask_with_seed_matches_single_env():
    env = QuadrocopterVectorEnv(3, **propfail.envs.TASKS["propfail/LoseOne-v0"])
    obs0, _ = env.reset(seed=0)
    obs, _ = env.reset(seed=50, options={"reset_mask": np.array([False, True, False])})
    single = gym.make(IDS[1]).unwrapped
    assert np.array_equal(obs[1], single.reset(seed=51)[0])
    assert np.array_equal(obs[0], obs0[0]) and np.array_equal(obs[2], obs0[2])


def test_seed_list():
    env = QuadrocopterVectorEnv(3, **propfail.envs.TASKS["propfail/LoseOne-v0"])
    obs, _ = env.reset(seed=[10, 20, 30])
    single = gym.make(IDS[1]).unwrapped
    for i, s in enumerate([10, 20, 30]):
        assert np.array_equal(obs[i], single.reset(seed=s)[0])


# ---------------------------------------------------------------- env i == single env


@pytest.mark.parametrize("env_id", ["propfail/LoseOne-v0", "propfail/LoseThree-v0"])
def test_env_i_equals_single_env(env_id):
    n, seed, steps = 4, 1000, 200
    vec = gym.make_vec(env_id, num_envs=n)
    singles = [gym.make(env_id).unwrapped for _ in range(n)]
    obs = vec.reset(seed=seed)[0]
    for i, e in enumerate(singles):
        assert np.array_equal(obs[i], e.reset(seed=seed + i)[0])
    # Randomisation is on: the envs start differently.
    assert len({obs[i].tobytes() for i in range(n)}) == n
    rng = np.random.default_rng(0)
    done = np.zeros(n, bool)
    for _ in range(steps):
        a = rng.uniform(-1, 1, (n, 4)).astype(np.float32)
        obs, r, te, tr, _ = vec.step(a)
        for i, e in enumerate(singles):
            if done[i]:  # NEXT_STEP: the vector env resets it now
                so, _ = e.reset()
                sr, ste, str_ = 0.0, False, False
            else:
                so, sr, ste, str_, _ = e.step(a[i])
            assert np.array_equal(obs[i], so) and r[i] == sr and te[i] == ste and tr[i] == str_
            assert np.array_equal(vec.unwrapped.batch.states()[i], e.batch.states()[0])
        done = te | tr


# ---------------------------------------------------------------- determinism


def _trajectory(env, seed, steps, n, action_seed=0):
    rng = np.random.default_rng(action_seed)
    obs, _ = env.reset(seed=seed)
    out = [np.concatenate([obs, np.zeros((n, 3))], axis=1)]
    for _ in range(steps):
        a = rng.uniform(-1, 1, (n, 4)).astype(np.float32)
        obs, r, te, tr, _ = env.step(a)
        out.append(np.concatenate([obs, r[:, None], te[:, None], tr[:, None]], axis=1))
    return np.stack(out)


def test_batch_size_and_thread_count_do_not_matter():
    kw = dict(propfail.envs.TASKS["propfail/LoseOne-v0"], max_episode_steps=60)
    steps = 100
    # Same actions for env i in every batch: draw for the largest batch, slice.
    rng = np.random.default_rng(5)
    acts = rng.uniform(-1, 1, (steps, 70, 4)).astype(np.float32)

    def run(n, threads):
        env = QuadrocopterVectorEnv(n, num_threads=threads, **kw)
        obs, _ = env.reset(seed=77)
        out = [np.concatenate([obs, np.zeros((n, 3))], axis=1)]
        for k in range(steps):
            obs, r, te, tr, _ = env.step(acts[k, :n])
            out.append(np.concatenate([obs, r[:, None], te[:, None], tr[:, None]], axis=1))
        return np.stack(out)

    small = run(3, None)
    big1 = run(70, 1)  # 70 > 64: the parallel path
    big2 = run(70, 2)
    big_default = run(70, None)
    assert np.array_equal(big1, big2) and np.array_equal(big1, big_default)
    assert np.array_equal(small, big1[:, :3])
    # Not trivially equal: envs differ from each other.
    assert not np.array_equal(big1[:, 0], big1[:, 1])


def test_same_seed_same_vector_trajectory():
    a = _trajectory(gym.make_vec(IDS[2], num_envs=4), 3, 120, 4)
    b = _trajectory(gym.make_vec(IDS[2], num_envs=4), 3, 120, 4)
    c = _trajectory(gym.make_vec(IDS[2], num_envs=4), 4, 120, 4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_vector_seeding_through_np_random_only():
    def first_obs(s):
        env = gym.make_vec(IDS[1], num_envs=3)
        env.np_random, _ = seeding.np_random(s)
        obs, _ = env.reset()
        nxt = env.step(np.zeros((3, 4), np.float32))[0]
        return np.concatenate([obs, nxt])

    assert np.array_equal(first_obs(8), first_obs(8))
    assert not np.array_equal(first_obs(8), first_obs(9))


def test_vector_autoreset_continues_the_seeded_stream():
    """Episodes after an autoreset are fixed by the first seed too (no fresh entropy)."""
    a = _trajectory(QuadrocopterVectorEnv(3, **ENDING), 5, 90, 3)
    b = _trajectory(QuadrocopterVectorEnv(3, **ENDING), 5, 90, 3)
    assert np.array_equal(a, b)
    assert a[:, :, 28].any()  # at least one episode truncated and was reset
