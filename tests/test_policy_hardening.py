"""Hardening of the policies: strict argument checks before any memory change, pickle and deepcopy
(the fuzz suite in tests/fuzz covers the same at random; these are the named cases)."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

import propfail
from propfail.baselines import LqrPolicy

V = propfail.Vehicle.paper()


def _obs(n: int, seed: int = 0, steps: int = 4) -> list[np.ndarray]:
    env = gym.make_vec("propfail/LoseOne-v0", num_envs=n)
    rng = np.random.default_rng(seed)
    out = [env.reset(seed=seed)[0]]
    for _ in range(steps - 1):
        out.append(env.step(rng.uniform(-1, 1, (n, 4)).astype(np.float32))[0])
    return out


def _trajectory(policy, obs):
    return [policy.predict(o)[0].copy() for o in obs]


@pytest.mark.parametrize("hz, exc", [(0.0, ValueError), (-0.0, ValueError), (-100.0, ValueError), (float("nan"), ValueError),
                                     (float("inf"), ValueError), (1e9, ValueError), (1e-320, ValueError), (2 ** 2000, ValueError),
                                     ("100", TypeError), (None, TypeError), (True, TypeError), ([100.0], TypeError),
                                     (1 + 0j, TypeError)])
def test_control_hz_is_checked(hz, exc):
    with pytest.raises(exc, match="control_hz"):
        LqrPolicy(V, (4,), hz)


@pytest.mark.parametrize("vehicle", ["paper", {}, None, V.to_dict()])
def test_vehicle_must_be_a_vehicle(vehicle):
    with pytest.raises(TypeError, match="vehicle"):
        LqrPolicy(vehicle, (4,), 100.0)


@pytest.mark.parametrize("lost, exc", [(None, TypeError), ("4", TypeError), ((1.5,), TypeError), ((True,), TypeError),
                                       ((), ValueError), ((5,), ValueError), ((1, 2), ValueError)])
def test_lost_is_checked(lost, exc):
    with pytest.raises(exc, match="lost"):
        LqrPolicy(V, lost, 100.0)


def test_numpy_scalars_and_an_int_lost_are_accepted():
    p = LqrPolicy(V, np.int64(4), np.float32(100.0))
    assert p.lost == (4,) and p.control_hz == 100.0


BAD_OBS = [
    (None, TypeError), ("abc", TypeError), ({"obs": 1}, TypeError), (np.zeros((2, 26), complex), TypeError),
    (np.zeros((2, 26), bool), TypeError), (np.zeros((2, 25)), ValueError), (np.zeros((0, 26)), ValueError),
    (np.zeros((2, 26, 1)), ValueError), (5.0, ValueError),
]


@pytest.mark.parametrize("bad, exc", BAD_OBS)
def test_bad_observation_raises_and_changes_nothing(bad, exc):
    obs = _obs(2)
    a, b = LqrPolicy(V, (4,), 100.0), LqrPolicy(V, (4,), 100.0)
    a.predict(obs[0]), b.predict(obs[0])
    with pytest.raises(exc, match="observation"):
        a.predict(bad, episode_start=[True, True])
    for x, y in zip(_trajectory(a, obs[1:]), _trajectory(b, obs[1:])):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("where, value", [(3, np.nan), (4, np.inf), (8, 100.0), (20, 1e8)])
def test_rejected_observation_values_leave_the_memory_as_it_was(where, value):
    """NaN / inf, and finite values outside the controller's range (the rotation entry 100, a
    thrust of 1e8 N), are rejected before `episode_start` restarts anything."""
    obs = _obs(2)
    a, b = LqrPolicy(V, (4,), 100.0), LqrPolicy(V, (4,), 100.0)
    for o in obs[:2]:
        a.predict(o), b.predict(o)
    bad = obs[2].copy()
    bad[1, where] = value
    with pytest.raises(ValueError, match="observation"):
        a.predict(bad, episode_start=[True, True])
    with pytest.raises(ValueError, match="observation"):
        a.predict(bad[1:])  # a new batch size would have reallocated the memory
    assert a.num_envs == 2
    for x, y in zip(_trajectory(a, obs[2:]), _trajectory(b, obs[2:])):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("flags, exc", [([0.5, 1.0], ValueError), ([np.nan, 0.0], ValueError), (["a", "b"], TypeError),
                                        ("yes", TypeError), ([True], ValueError), ([True, False, True], ValueError),
                                        (np.ones((2, 1), bool), ValueError)])
def test_bad_episode_start_raises_and_changes_nothing(flags, exc):
    obs = _obs(2)
    a, b = LqrPolicy(V, (4,), 100.0), LqrPolicy(V, (4,), 100.0)
    for o in obs[:2]:
        a.predict(o), b.predict(o)
    with pytest.raises(exc, match="episode_start"):
        a.predict(obs[2], episode_start=flags)
    with pytest.raises(exc, match="mask"):
        a.reset(flags)
    for x, y in zip(_trajectory(a, obs[2:]), _trajectory(b, obs[2:])):
        np.testing.assert_array_equal(x, y)


def test_zero_one_numbers_are_flags():
    obs = _obs(2)
    a, b = LqrPolicy(V, (4,), 100.0), LqrPolicy(V, (4,), 100.0)
    a.predict(obs[0]), b.predict(obs[0])
    np.testing.assert_array_equal(a.predict(obs[1], episode_start=np.array([1.0, 0.0]))[0],
                                  b.predict(obs[1], episode_start=[True, False])[0])


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_lqr_policy_pickles_and_deepcopies_with_its_memory(how):
    obs = _obs(3, steps=6)
    p = LqrPolicy(V, (4,), 100.0)
    for o in obs[:3]:
        p.predict(o)
    q = pickle.loads(pickle.dumps(p)) if how == "pickle" else copy.deepcopy(p)
    assert q.num_envs == 3
    np.testing.assert_array_equal(q.spinning_up, p.spinning_up)
    qa = _trajectory(q, obs[3:])  # the copy runs first: the original must not move with it
    pa = _trajectory(p, obs[3:])
    for x, y in zip(pa, qa):
        np.testing.assert_array_equal(x, y)


def test_spin_up_policy_pickles_with_its_memory():
    from propfail.policies.spinup.law import SpinUpLaw, SpinUpPolicy, n_weights

    law = SpinUpLaw(full_thrust_s=0.02, coast_s=0.03, weights=tuple(np.linspace(-0.5, 0.5, n_weights(0))))
    env = gym.make_vec("propfail/LoseThree-v0", num_envs=2)
    p = SpinUpPolicy.for_env(law, env)
    obs = [env.reset(seed=1)[0]]
    for _ in range(8):
        obs.append(env.step(p.predict(obs[-1])[0])[0])
    p2 = SpinUpPolicy.for_env(law, env)
    for o in obs[:5]:
        p2.predict(o)
    q = pickle.loads(pickle.dumps(p2))
    for x, y in zip(_trajectory(q, obs[5:]), _trajectory(p2, obs[5:])):
        np.testing.assert_array_equal(x, y)


@pytest.mark.train
@pytest.mark.parametrize("env_id", ["propfail/LoseOne-v0", "propfail/LoseTwo-v0", "propfail/MidFlightThree-v0"])
def test_shipped_learned_policy_pickles_with_its_memory(env_id):
    pytest.importorskip("stable_baselines3")
    p = propfail.load_policy(env_id)
    env = gym.make_vec(env_id, num_envs=2)
    obs = [env.reset(seed=0)[0]]
    for _ in range(6):
        obs.append(env.step(np.zeros((2, 4), np.float32))[0])
    for o in obs[:3]:
        p.predict(o)
    q, r = pickle.loads(pickle.dumps(p)), copy.deepcopy(p)
    for x, y, z in zip(_trajectory(q, obs[3:]), _trajectory(r, obs[3:]), _trajectory(p, obs[3:])):
        np.testing.assert_array_equal(x, z)
        np.testing.assert_array_equal(y, z)


@pytest.mark.parametrize("det", ["yes", 1, None, 0.0])
def test_deterministic_must_be_a_bool(det):
    p = LqrPolicy(V, (4,), 100.0)
    with pytest.raises(TypeError, match="deterministic"):
        p.predict(_obs(1)[0], deterministic=det)
    assert p.num_envs is None  # nothing allocated by the rejected call


@pytest.mark.parametrize("handover, exc", [({"hold": 0.5}, ValueError), ({"hold_s": "0.5"}, TypeError), ({"min_up": None}, TypeError),
                                           ({"hold_s": float("nan")}, ValueError), ({"hold_s": -1.0}, ValueError),
                                           ({"max_speed": -1.0}, ValueError), (1.0, TypeError)])
def test_residual_handover_settings_are_checked(handover, exc):
    from propfail.policies import ResidualLqr

    with pytest.raises(exc, match="handover"):
        ResidualLqr({"lost": (4,)}, handover=handover)


def test_residual_handover_accepts_known_settings_and_a_huge_hold():
    from propfail.policies import ResidualLqr

    r = ResidualLqr({"lost": (4,)}, handover={"hold_s": 1e300, "max_speed": float("inf"), "min_up": 0.9})
    assert r.handover == {"hold_s": 1e300, "max_speed": float("inf"), "min_up": 0.9}


@pytest.mark.parametrize("scale, exc", [("2", TypeError), (float("nan"), ValueError), (-1.0, ValueError)])
def test_residual_scale_is_checked(scale, exc):
    from propfail.policies import ResidualLqr

    with pytest.raises(exc, match="scale"):
        ResidualLqr({"lost": (4,)}, scale=scale)


@pytest.mark.parametrize("each, exc", [(2.5, TypeError), ("2", TypeError), (True, TypeError), (0, ValueError)])
def test_population_each_is_checked(each, exc):
    from propfail.policies.spinup.law import SpinUpLaw, SpinUpPolicy, n_weights

    law = SpinUpLaw(full_thrust_s=0.02, coast_s=0.03, weights=tuple(np.zeros(n_weights(0))))
    with pytest.raises(exc, match="each"):
        SpinUpPolicy.population([law], each, propfail.Vehicle.paper(f_max=7.6), 100.0)


@pytest.mark.parametrize("mask, exc", [("x", TypeError), (["a"], TypeError), ([0.5], ValueError), (np.ones((2, 2), bool), ValueError)])
def test_reset_mask_is_checked_before_the_first_batch_too(mask, exc):
    with pytest.raises(exc, match="mask"):
        LqrPolicy(V, (4,), 100.0).reset(mask)


def test_concurrent_predict_on_one_policy_is_a_clear_error():
    import threading

    obs = _obs(4096, steps=1)[0]
    p = LqrPolicy(V, (4,), 100.0)
    p.predict(obs)
    errors: list[BaseException] = []

    def work():
        for _ in range(30):
            try:
                p.predict(obs)
            except BaseException as e:  # noqa: BLE001
                errors.append(e)

    threads = [threading.Thread(target=work) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for e in errors:
        assert isinstance(e, RuntimeError) and "another thread" in str(e), repr(e)
    assert p.predict(obs)[0].shape == (4096, 4)  # and it works again afterwards
    q = pickle.loads(pickle.dumps(p))  # the lock does not travel
    assert q.predict(obs)[0].shape == (4096, 4)


def test_a_model_with_non_finite_output_is_an_error_not_nan_actions():
    from pathlib import Path

    from propfail.policies import LearnedPolicy, ObsNormalizer

    class NanModel:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.full((len(obs), 4), np.nan, dtype=np.float32), state

    norm = ObsNormalizer(mean=np.zeros(26), var=np.ones(26), clip_obs=10.0, epsilon=1e-8)
    p = LearnedPolicy(NanModel(), norm, {"env_id": "propfail/LoseOne-v0", "algo": "ppo"}, Path("nan-model"))
    with pytest.raises(RuntimeError, match="model"):
        p.predict(_obs(2)[0])
