"""`propfail.policies.spinup.planner.PlannedSpinUp`: the state read back from an observation, the vehicle
identified in the burst, the plan on its model, and the planner as a policy (determinism,
yawing starts, bad input). Small plans (a few generations on a short horizon) keep it fast;
RESULTS.md section 6 has the full-size figures."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("cma")

import propfail  # noqa: E402
from propfail.policies.spinup.planner import PlanConfig, PlannedSpinUp, states_from_obs  # noqa: E402
from propfail.policies.spinup.law import SpinUpPolicy  # noqa: E402
from propfail.training.evaluation import true_obs  # noqa: E402

SPREAD = {"mass_scale": (0.9, 1.1), "inertia_scale": (0.9, 1.1), "f_max": (7.0, 8.0)}
SMALL = PlanConfig(generations=2, popsize=4, horizon_s=4.0)


def _venv(n: int, **kw):
    return gym.make_vec("propfail/LoseThree-v0", num_envs=n, vectorization_mode="vector_entry_point",
                        autoreset_mode=gym.vector.AutoresetMode.DISABLED, **kw)


def _fly(policy, venv, seeds, steps: int) -> np.ndarray:
    obs, _ = venv.reset(seed=list(seeds))
    start = np.ones(venv.num_envs, dtype=bool)
    acts = []
    for _ in range(steps):
        a, _ = policy.predict(obs, episode_start=start)
        start[:] = False
        acts.append(a.copy())
        obs, *_ = venv.step(a)
    return np.stack(acts)


def test_states_from_obs_inverts_the_observation():
    rng = np.random.default_rng(3)
    n = 200
    q = rng.normal(size=(n, 4))
    q[:50] = [1e-9, 1.0, 0.0, 0.0]  # half turns: the trace branch would divide by ~0
    q[50:60] = [0.0, 0.0, 1.0, 1e-9]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q *= np.sign(q[:, :1] + 1e-12)  # w >= 0: the sign the inverse returns
    speeds = np.abs(rng.uniform(100.0, 900.0, size=(n, 4))) * np.array([-1.0, 1.0, -1.0, 1.0])
    x = np.concatenate([rng.normal(size=(n, 6)) * 10.0 + [0, 0, 250, 0, 0, 0], q, rng.normal(size=(n, 3)) * 30.0, speeds], axis=1)
    setpoint, kf = np.array([0.0, 0.0, 250.0]), 6.41e-6
    obs = true_obs(x, setpoint, kf, np.ones((n, 4)))
    back = states_from_obs(obs, setpoint, kf)
    sign = np.sign(back[:, 6:7] + 1e-12)  # q and -q are the same rotation
    np.testing.assert_allclose(back[:, :6], x[:, :6], atol=1e-4)
    np.testing.assert_allclose(back[:, 6:10] * sign, x[:, 6:10], atol=2e-6)
    np.testing.assert_allclose(back[:, 10:], x[:, 10:], rtol=1e-6, atol=1e-5)


def test_identifies_mass_thrust_limit_inertias_and_motor_in_the_burst():
    venv = _venv(6, **SPREAD, motor_time_scale=(0.8, 1.2))
    # built for the nominal task, flown on vehicles and motors it has to read
    policy = PlannedSpinUp.for_env(gym.make("propfail/LoseThree-v0"), plan=PlanConfig(generations=0, popsize=2, horizon_s=3.0))
    _fly(policy, venv, range(40, 46), 11)
    nominal = venv.config.vehicle
    truth = np.array([(v.mass, v.f_max, v.inertia_total[0] / nominal.inertia_total[0], v.inertia_total[2] / nominal.inertia_total[2],
                       v.sigma_mot) for v in venv.batch.vehicles()])
    assert np.ptp(truth[:, 4]) > 1e-3  # (the motors differ)
    np.testing.assert_allclose(policy.identified, truth, rtol=1e-5)
    venv.close()


def test_the_plan_is_never_worse_than_the_schedule_on_the_model_and_flies_as_planned():
    venv = _venv(3, **SPREAD)
    policy = PlannedSpinUp.for_env(venv, plan=PlanConfig(generations=3, popsize=6, horizon_s=20.0))
    obs, _ = venv.reset(seed=[7, 8, 9])
    z0 = venv.batch.states()[:, propfail.STATE["pos"]][:, 2].copy()
    zmin = z0.copy()
    start = np.ones(3, dtype=bool)
    for _ in range(2000):
        a, _ = policy.predict(obs, episode_start=start)
        start[:] = False
        obs, _, term, trunc, _ = venv.step(a)
        zmin = np.minimum(zmin, venv.batch.states()[:, propfail.STATE["pos"]][:, 2])
    plans = [policy.plans[e] for e in range(3)]
    assert all(p["cost"] <= p["schedule_cost"] for p in plans)
    assert any(p["cost"] < p["schedule_cost"] for p in plans)  # three generations find something
    # the env flies what the model flew, from the start read back from a float32 observation
    np.testing.assert_allclose(z0 - zmin, [p["altitude_loss_m"] for p in plans], atol=0.5)
    venv.close()


def test_same_episode_same_plan_alone_or_in_a_batch():
    alone = _venv(1)
    a1 = _fly(PlannedSpinUp.for_env(alone, plan=SMALL), alone, [5], 40)
    batch = _venv(3)
    a3 = _fly(PlannedSpinUp.for_env(batch, plan=SMALL), batch, [11, 5, 12], 40)
    np.testing.assert_array_equal(a1[:, 0], a3[:, 1])
    assert not np.array_equal(a3[:, 0], a3[:, 1])
    alone.close(), batch.close()


def test_yawing_starts_fly_the_schedule_unchanged():
    venv = _venv(4, start_yaw_rate=(20.0, 35.0))
    planned = _fly(PlannedSpinUp.for_env(venv, plan=SMALL), venv, range(4), 60)
    schedule = _fly(propfail.load_policy("propfail/LoseThree-v0", kind="searched"), venv, range(4), 60)
    np.testing.assert_array_equal(planned, schedule)
    venv.close()


def test_load_policy_kind_planned():
    policy = propfail.load_policy("propfail/LoseThree-v0", kind="planned")
    assert isinstance(policy, PlannedSpinUp) and isinstance(policy, SpinUpPolicy)
    assert policy.plan == PlanConfig()
    with pytest.raises(ValueError, match="kind"):
        propfail.load_policy("propfail/LoseThree-v0", kind="plan")


@pytest.mark.parametrize("field, value, exc", [("generations", -1, ValueError), ("popsize", 1, ValueError),
                                               ("popsize", 2.5, TypeError), ("sigma_weight", 0.0, ValueError),
                                               ("sigma_up", float("nan"), ValueError), ("horizon_s", 1.0, ValueError),
                                               ("horizon_s", float("inf"), ValueError), ("identify_iterations", True, TypeError)])
def test_plan_config_rejects_bad_values(field, value, exc):
    with pytest.raises(exc, match=field):
        PlanConfig(**{field: value})


@pytest.mark.parametrize("env_id, kw, field", [
    ("propfail/LoseThree-v0", {"sensors": "mocap"}, "sensors"),
    ("propfail/LoseThree-v0", {"action_delay": 0.01}, "action_delay"),
    ("propfail/LoseThree-v0", {"failure_time": 1.0}, "failure_time"),
    ("propfail/LoseThree-v0", {"kappa_f_scale": (0.9, 1.1)}, "kappa_f_scale"),
    ("propfail/LoseTwo-v0", {}, "lost"),
])
def test_for_env_rejects_what_the_model_does_not_cover(env_id, kw, field):
    env = gym.make(env_id, **kw)
    with pytest.raises(ValueError, match=field):
        PlannedSpinUp.for_env(env)
    env.close()
    with pytest.raises(TypeError, match="plan"):
        PlannedSpinUp.for_env(gym.make("propfail/LoseThree-v0"), plan={"generations": 2})


def test_a_start_that_is_no_hover_keeps_the_schedule():
    """Finite observations no vehicle of the model gives (propeller 1 reading no thrust at the
    first step): nothing is planned, the schedule's law flies, actions stay in [-1, 1]."""
    venv = _venv(2)
    obs, _ = venv.reset(seed=[3, 4])
    planned, schedule = PlannedSpinUp.for_env(venv, plan=SMALL), propfail.load_policy("propfail/LoseThree-v0", kind="searched")
    start = np.ones(2, dtype=bool)
    for k in range(15):
        o = obs.copy()
        if k == 0:
            o[0, propfail.OBS["thrust"]] = 0.0
        a, _ = planned.predict(o, episode_start=start)
        b, _ = schedule.predict(o, episode_start=start)
        start[:] = False
        assert np.isfinite(a).all() and (np.abs(a) <= 1).all()
        obs, *_ = venv.step(a)
    assert 0 not in planned.plans and 1 in planned.plans
    assert np.isnan(planned.identified[0, 0])
    venv.close()
