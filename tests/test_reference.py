"""The numpy reference model (`benchmarks/reference.py`) against the Rust core, and both against the
paper's equations (12)-(14) written out literally."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import propfail
from propfail import _core
from propfail._benchmarks import load_bench

load_bench()  # puts the checkout's benchmarks/ (reference.py) on sys.path
from reference import Params, Reference, derivative, lost_mask, rk4_step  # noqa: E402

# A vehicle with every term switched on: unequal I_xx/I_yy, non-zero I_xx^P, different numbers.
ODD = dict(mass=0.7, arm_length=0.2, inertia_total=(3.0e-3, 3.7e-3, 6.1e-3), prop_inertia=(2.0e-6, 2.0e-5),
           kappa_f=7.0e-6, kappa_tau=1.5e-2, gamma=3.0e-3, f_min=0.1, f_max=4.5, sigma_mot=0.02, gravity=9.8)


def random_states(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    X = np.empty((n, 17))
    X[:, 0:3] = rng.uniform(-50, 50, (n, 3))
    X[:, 3:6] = rng.uniform(-10, 10, (n, 3))
    q = rng.normal(size=(n, 4))
    X[:, 6:10] = q / np.linalg.norm(q, axis=1, keepdims=True)
    X[:, 10:13] = rng.uniform(-40, 40, (n, 3))
    X[:, 13:17] = rng.uniform(-900, 900, (n, 4))
    cmd = rng.uniform(-900, 900, (n, 4))
    return X, cmd


def assert_close(a: np.ndarray, b: np.ndarray, rtol: float) -> None:
    """Relative to each component's scale across the batch (a quantity that passes through 0
    cannot be compared relatively on its own)."""
    scale = np.maximum(np.abs(b).max(axis=0), 1e-300)
    err = np.abs(a - b) / scale
    assert err.max() <= rtol, f"max scaled error {err.max():.3e} at {np.unravel_index(err.argmax(), err.shape)}"


@pytest.mark.parametrize("vehicle", [propfail.Vehicle.paper(), propfail.Vehicle(**ODD)], ids=["paper", "odd"])
def test_derivative_matches_core(vehicle):
    rng = np.random.default_rng(1)
    X, cmd = random_states(rng, 200)
    cmd[:20, 3] = 0.0
    X[:20, 16] = 0.0  # a lost propeller
    ref = derivative(Params.from_vehicle(vehicle), X, cmd)
    core = np.array([_core.derivative(vehicle, list(x), list(c)) for x, c in zip(X, cmd)])
    np.testing.assert_allclose(ref, core, rtol=1e-12, atol=0)
    # One RK4 step (quaternion renormalised) too.
    ref1 = rk4_step(Params.from_vehicle(vehicle), X, cmd, 1e-3)
    core1 = np.array([_core.rk4(vehicle, list(x), list(c), 1e-3) for x, c in zip(X, cmd)])
    assert_close(ref1, core1, 1e-13)


def test_reference_is_the_paper_equations():
    """(1) and (12)-(14) for the paper vehicle (I_xx = I_yy, I_xx^P = 0), written out."""
    v = propfail.Vehicle.paper()
    rng = np.random.default_rng(2)
    X, cmd = random_states(rng, 100)
    d = derivative(Params.from_vehicle(v), X, cmd)
    p, q, r = X[:, 10], X[:, 11], X[:, 12]
    w = X[:, 13:17]
    w_sum = w.sum(axis=1)
    kf, l, kt, g = v.kappa_f, v.arm_length, v.kappa_tau, v.gamma
    ixx_t, _, izz_t = v.inertia_total
    izz_p = v.prop_inertia[1]
    ixx_b, izz_b = ixx_t, izz_t - 4 * izz_p
    p_dot = (kf * (w[:, 1] ** 2 - w[:, 3] ** 2) * l - (izz_t - ixx_t) * q * r - izz_p * q * w_sum) / ixx_b
    q_dot = (kf * (w[:, 2] ** 2 - w[:, 0] ** 2) * l + (izz_t - ixx_t) * p * r + izz_p * p * w_sum) / ixx_b
    r_dot = (-g * r + kt * kf * (w[:, 0] ** 2 - w[:, 1] ** 2 + w[:, 2] ** 2 - w[:, 3] ** 2)) / izz_b
    assert_close(d[:, 10:13], np.stack([p_dot, q_dot, r_dot], axis=1), 1e-12)
    # (1): m d'' = R z sum f + m g, R from the quaternion.
    qw, qx, qy, qz = X[:, 6:10].T
    rz = np.stack([2 * (qx * qz + qw * qy), 2 * (qy * qz - qw * qx), qw**2 - qx**2 - qy**2 + qz**2], axis=1)
    acc = rz * (kf * (w**2).sum(axis=1) / v.mass)[:, None] - np.array([0, 0, 9.81])
    assert_close(d[:, 3:6], acc, 1e-12)
    # Motors: first-order lag on speed.
    np.testing.assert_allclose(d[:, 13:17], (cmd - w) / v.sigma_mot, rtol=1e-14)


def test_hover_is_an_equilibrium():
    ref = Reference(propfail.Vehicle.paper())
    X = ref.hover_state(3)
    f = 0.5 * 9.81 / 4
    a = np.full((3, 4), 2 * (f - 0.2) / (3.8 - 0.2) - 1)
    X1 = ref.step(X, a, 10)
    np.testing.assert_allclose(X1, X, atol=1e-9)


def _compare_env_trajectory(vec, steps, failure_step=None, lost=()):
    """Steps the vector env and the reference from the same start with the same actions."""
    vec.reset(seed=123)
    batch = vec.unwrapped.batch
    n = batch.num_envs
    ref = Reference(batch.vehicles(), lost=() if failure_step is not None else lost, physics_dt=vec.unwrapped.config.physics_dt)
    substeps = int(round(vec.unwrapped.config.control_dt / ref.physics_dt))
    X = batch.states().copy()
    rng = np.random.default_rng(7)
    actions = rng.uniform(-1, 1, (steps, n, 4)).astype(np.float32)
    max_err = 0.0
    for k in range(steps):
        if k == failure_step:
            ref.lost = lost_mask(lost)
            X[:, 13:17][:, ref.lost] = 0.0
        _, _, term, trunc, _ = vec.step(actions[k])
        assert not (term.any() or trunc.any()), f"an episode ended at step {k}; the comparison needs none"
        X = ref.step(X, actions[k].astype(np.float64), substeps)
        S = batch.states()
        scale = np.maximum(np.abs(S).max(axis=0), 1.0)
        max_err = max(max_err, float((np.abs(S - X) / scale).max()))
    return max_err


def test_trajectory_matches_vector_env_lose_one():
    """1 s of propfail/LoseOne-v0 (randomised start and vehicle, propeller 4 lost at t = 0) with
    random actions. Bounds and height are enlarged so that no episode ends."""
    vec = gym.make_vec("propfail/LoseOne-v0", num_envs=16, start_height=1000.0, bounds=(1e4, 1e4, 1e4))
    err = _compare_env_trajectory(vec, 100, lost=(4,))
    assert err < 1e-9, err


def test_trajectory_matches_single_env_adjacent_failure_mid_flight():
    """Single env via gymnasium.make, propellers 2 and 3 (adjacent) lost at t = 0.3 s."""
    env = gym.make("propfail/Quadrocopter-v0", lost=(2, 3), failure_time=0.3, start_height=1000.0,
                   bounds=(1e4, 1e4, 1e4), init_tilt_max=0.1, init_rate_max=1.0, start_yaw_rate=2.0)

    class One:  # the single env with the vector env's call shape
        unwrapped = env.unwrapped

        def reset(self, seed):
            env.reset(seed=seed)

        def step(self, a):
            _, r, te, tr, i = env.step(a[0])
            return None, r, np.array([te]), np.array([tr]), i

    err = _compare_env_trajectory(One(), 100, failure_step=30, lost=(2, 3))
    assert err < 1e-9, err
