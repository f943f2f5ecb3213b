"""propfail.policies.spinup.law: the three-lost spin-up law, its schedule and its batched policy (no torch)."""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest

import propfail
from propfail.envs.vector import QuadrocopterVectorEnv
from propfail.policies.spinup.law import N_FEATURES, SpinUpLaw, SpinUpPolicy, SpinUpSchedule, n_weights, spin_up_features

THREE = gym.spec("propfail/LoseThree-v0").kwargs


def _law(**kw) -> SpinUpLaw:
    w = np.zeros(n_weights(kw.get("hidden", 0)))
    w[1] = 4.0
    fields = {"full_thrust_s": 0.3, "coast_s": 0.3, "weights": tuple(w), **kw}
    return SpinUpLaw(**fields)


def test_law_rejects_bad_numbers():
    with pytest.raises(ValueError, match="weights: expected 13"):
        SpinUpLaw(0.3, 0.3, (0.0,) * 12)
    with pytest.raises(ValueError, match="coast_s"):
        _law(coast_s=-0.1)
    with pytest.raises(ValueError, match="full_thrust_s"):
        _law(full_thrust_s=math.nan)
    with pytest.raises(ValueError, match="handover_up"):
        _law(handover_up=1.5)
    with pytest.raises(ValueError, match="weights: must all be finite"):
        SpinUpLaw(0.3, 0.3, (math.inf,) + (0.0,) * 12)
    with pytest.raises(ValueError, match="hidden"):
        SpinUpLaw(0.3, 0.3, (0.0,) * 13, hidden=-1)
    assert n_weights(8) == N_FEATURES * 8 + 2 * 8 + 1 + N_FEATURES
    _law(hidden=8, weights=(0.0,) * n_weights(8))


def test_schedule_validates_bounds_and_round_trips(tmp_path):
    a, b = _law(), _law(full_thrust_s=0.0, coast_s=0.0)
    with pytest.raises(ValueError, match="end with inf"):
        SpinUpSchedule(((8.0, a), (20.0, b)))
    with pytest.raises(ValueError, match="increase"):
        SpinUpSchedule(((8.0, a), (8.0, b), (math.inf, b)))
    with pytest.raises(ValueError, match="at least one"):
        SpinUpSchedule(())
    with pytest.raises(ValueError, match="hidden"):
        SpinUpSchedule(((8.0, a), (math.inf, _law(hidden=2, weights=(0.0,) * n_weights(2)))))
    s = SpinUpSchedule(((8.0, a), (math.inf, b)))
    s.save(tmp_path / "s.json")
    assert SpinUpSchedule.load(tmp_path / "s.json") == s
    a.save(tmp_path / "a.json")
    assert SpinUpLaw.load(tmp_path / "a.json") == a
    assert SpinUpSchedule.load(tmp_path / "a.json") == SpinUpSchedule.single(a)
    with pytest.raises(ValueError, match="not a spin-up law"):
        SpinUpLaw.load(tmp_path / "s.json")


def test_features_at_a_level_hover():
    v = propfail.Vehicle.paper(f_max=7.6)
    obs = np.zeros((1, 26), dtype=np.float64)
    obs[0, [6, 10, 14]] = 1.0  # R = I
    obs[0, 18] = 1.25
    phi = spin_up_features(obs, v)
    assert phi.shape == (1, N_FEATURES)
    np.testing.assert_allclose(phi[0, 3:6], [0, 0, 1])  # up in body axes
    # no body rates: the angular momentum is propeller 1's, which spins with omega_1 < 0
    np.testing.assert_allclose(phi[0, 7:11], [0, 0, -1, -1], atol=1e-6)
    assert phi[0, 12] == 1.0
    assert phi[0, 11] == np.float64(1.25) / 7.6
    # the thrust feature scales by the vehicle's own limit (not a fixed 7.6 N)
    assert spin_up_features(obs, propfail.Vehicle.paper(f_max=5.0))[0, 11] == 0.25


def _batch(n, seed, **kw):
    env = QuadrocopterVectorEnv(n, autoreset_mode="disabled", **{**THREE, **kw})
    obs, _ = env.reset(seed=seed)
    return env, obs


def _assert_population_flies_as_alone(laws, each: int, steps: int):
    """Flies `SpinUpPolicy.population(laws, each)` beside each law alone on `each` envs, law i's
    block of the population seeded as the alone batch (5, 6, ...): their actions must agree bit
    for bit at every step. Returns the population and its last observation."""
    v = propfail.Vehicle.paper(f_max=7.6)
    n = len(laws) * each
    pop = SpinUpPolicy.population(laws, each, v, 100.0)
    alone = [SpinUpPolicy(law, v, 100.0) for law in laws]
    env_p, _ = _batch(n, 5)
    for i in range(1, len(laws)):  # block i seeded 5.. like the alone batches
        env_p.batch.reset(seed=5 - i * each, mask=np.arange(n) >= i * each)
    obs_p = env_p.batch.observe()
    envs = [_batch(each, 5) for _ in laws]
    obs = [o for _, o in envs]
    for k in range(steps):
        a_p, _ = pop.predict(obs_p, episode_start=np.full(n, k == 0))
        for i, pol in enumerate(alone):
            a_i, _ = pol.predict(obs[i], episode_start=np.full(each, k == 0))
            np.testing.assert_array_equal(a_p[each * i:each * i + each], a_i)
            obs[i] = envs[i][0].step(a_i)[0]
        obs_p = env_p.step(a_p)[0]
    return pop, obs_p


def test_population_flies_each_law_as_alone():
    """Candidate i of a population gets bit-for-bit the actions SpinUpPolicy(law_i) gives."""
    laws = [_law(), _law(full_thrust_s=0.2, coast_s=0.1, handover_rate_error=9.0)]
    pop, obs_p = _assert_population_flies_as_alone(laws, 3, 120)
    with pytest.raises(ValueError, match="6 envs"):
        pop.predict(obs_p[:4])


def test_open_loop_phases_then_law():
    policy = SpinUpPolicy(_law(full_thrust_s=0.05, coast_s=0.03), propfail.Vehicle.paper(f_max=7.6), 100.0)
    env, obs = _batch(2, 1)
    a = []
    for _ in range(10):
        act, _ = policy.predict(obs)
        a.append(act)
        obs = env.step(act)[0]
    a = np.array(a)
    assert np.all(a[:5, :, 0] == 1.0) and np.all(a[5:8, :, 0] == -1.0)
    assert np.all(np.abs(a[8:, :, 0]) < 1.0)
    assert np.all(a[:, :, 1:] == -1.0)  # lost propellers: minimum
    # a new episode starts the phases again
    act, _ = policy.predict(obs, episode_start=np.array([True, False]))
    assert act[0, 0] == 1.0 and abs(act[1, 0]) < 1.0


def test_schedule_picks_the_law_by_the_first_yaw_rate():
    hover = _law(full_thrust_s=0.5)
    yawing = _law(full_thrust_s=0.0, coast_s=0.0)
    policy = SpinUpPolicy(SpinUpSchedule(((8.0, hover), (math.inf, yawing))), propfail.Vehicle.paper(f_max=7.6), 100.0)
    env, obs = _batch(4, 2, start_yaw_rate=(0.0, 16.0))
    r0 = obs[:, 17]
    assert (r0 < 8).any() and (r0 >= 8).any()
    act, _ = policy.predict(obs)
    np.testing.assert_array_equal(policy.regime, (r0 >= 8).astype(int))
    assert np.all(act[r0 < 8, 0] == 1.0) and np.all(act[r0 >= 8, 0] < 1.0)


def test_hands_over_to_the_lqr_and_holds_near_the_periodic_solution():
    """Started on the periodic solution, the policy hands over within the hold time and the
    LQR then holds where it took over (its slow outer loop, 0.5 rad/s, lets the altitude wander
    ~1.5 m in 5 s, as the LQR alone does from the periodic solution)."""
    law = _law(full_thrust_s=0.0, coast_s=0.0, handover_hold_s=0.05)
    env, obs = _batch(2, 3, start="periodic", init_tilt_max=0.0, init_rate_max=0.0, init_vel_max=0.0)
    policy = SpinUpPolicy.for_env(law, env)
    pos = []
    for k in range(500):
        act, _ = policy.predict(obs)
        obs, _, term, trunc, _ = env.step(act)
        assert not term.any()
        if k == 10:
            assert policy.handed_over.all()
        if k > 10:
            pos.append(obs[:, 0:3] - policy.hold_position)
    assert np.abs(np.array(pos)).max() < 2.5
    assert np.linalg.norm(obs[:, 3:6], axis=1).max() < 1.0


def test_for_env_checks_lost_set_and_predict_checks_shapes():
    with pytest.raises(ValueError, match="lost"):
        SpinUpPolicy.for_env(_law(), gym.make("propfail/LoseOne-v0"))
    with pytest.raises(ValueError, match="control_hz"):
        SpinUpPolicy(_law(), propfail.Vehicle.paper(), 0.0)
    policy = SpinUpPolicy.for_env(_law(), gym.make("propfail/LoseThree-v0"))
    with pytest.raises(ValueError, match="26"):
        policy.predict(np.zeros(25))
    obs, _ = gym.make("propfail/LoseThree-v0").reset(seed=0)
    a, state = policy.predict(obs)
    assert a.shape == (4,) and a.dtype == np.float32 and state is None
    with pytest.raises(ValueError, match="episode_start"):
        policy.predict(obs, episode_start=np.ones(3, dtype=bool))


# ---- vehicle-adaptive laws (the vehicle-spread row) -------------------------------------------

def _adaptive(**kw) -> SpinUpLaw:
    from propfail.policies.spinup.law import N_ADAPT

    adapt = kw.pop("adapt", (0.0,) * N_ADAPT)
    for name in ("adapt_inertia", "adapt_inertia_low"):
        if name in kw:
            kw[name] = tuple(float(a) for a in kw[name])
    return _law(**{"full_thrust_s": 0.3, "coast_s": 0.2, **kw}, adapt=tuple(adapt))


def _assert_fly_alike(law_a: SpinUpLaw, law_b: SpinUpLaw, **env_kw):
    """The two laws' actions agree bit for bit over 80 steps of the same 4 randomised envs."""
    v = propfail.Vehicle.paper(f_max=7.6)
    env_a, obs_a = _batch(4, 3, **env_kw)
    env_b, obs_b = _batch(4, 3, **env_kw)
    pa, pb = SpinUpPolicy(law_a, v, 100.0), SpinUpPolicy(law_b, v, 100.0)
    for _ in range(80):
        a, _ = pa.predict(obs_a)
        b, _ = pb.predict(obs_b)
        np.testing.assert_array_equal(a, b)
        obs_a, obs_b = env_a.step(a)[0], env_b.step(b)[0]


def _burst_steps(policy, episodes=1, **env_kw):
    """Control steps of full thrust at the start of each of `episodes` level-hover episodes of
    one env (`env_kw`: its vehicle and scales), flown by `policy` with a restart each."""
    level = dict(init_pos_max=0.0, init_vel_max=0.0, init_tilt_max=0.0, init_rate_max=0.0)
    out = []
    for _ in range(episodes):
        env, obs = _batch(1, 4, **{**level, **env_kw})
        full = 0
        for k in range(60):
            act, _ = policy.predict(obs, episode_start=np.array([k == 0]))
            full += int(act[0, 0] == 1.0 and full == k)
            obs = env.step(act)[0]
        out.append(full)
    return out


@pytest.mark.parametrize("name", ["adapt", "adapt_inertia", "adapt_inertia_low"])
def test_adaptive_law_rejects_bad_shifts(name):
    from propfail.policies.spinup.law import N_ADAPT

    with pytest.raises(ValueError, match=f"{name}: expected"):
        _law(**{name: (0.0,) * 3})
    with pytest.raises(ValueError, match=f"{name}: must all be finite"):
        _law(**{name: (math.nan,) * N_ADAPT})
    with pytest.raises(ValueError, match=f"{name}: an adaptive law reads the vehicle in its burst: full_thrust_s must be >= 0.1"):
        _law(full_thrust_s=0.05, **{name: (0.0,) * N_ADAPT})
    with pytest.raises(ValueError, match=f"{name}: expected"):
        _law(hidden=2, weights=(0.0,) * n_weights(2), **{name: (0.0,) * N_ADAPT})


def test_adaptive_law_round_trips(tmp_path):
    from propfail.policies.spinup.law import N_ADAPT

    a = _adaptive(adapt=np.linspace(-1, 1, N_ADAPT))
    a.save(tmp_path / "a.json")
    assert SpinUpLaw.load(tmp_path / "a.json") == a
    assert "adapt" not in _law().to_dict()  # a fixed law's file is unchanged


def test_vehicle_delta_reads_thrust_to_weight():
    from propfail.policies.spinup.law import vehicle_delta

    v = propfail.Vehicle.paper(f_max=7.6)
    hover = v.weight / 4.0
    # ideal motors: the burst reads f_max itself
    ideal = propfail.Vehicle.paper(f_max=7.6, sigma_mot=0.0)
    d = vehicle_delta(np.array([hover, 1.1 * hover, hover, 0.0]), np.array([7.6, 7.6, 7.0, 7.6]), ideal)
    np.testing.assert_allclose(d[:3], [0.0, (1 / 1.1 - 1) / 0.1, (7.0 / 7.6 - 1) / 0.1], rtol=1e-12, atol=1e-12)
    assert d[3] == 0.0  # unreadable (no hover thrust): no shift, not inf
    # the nominal vehicle's own reading ADAPT_S into the burst, in the env: delta ~ 0
    env, obs = _batch(1, 4, mass_scale=(1.0, 1.0), inertia_scale=(1.0, 1.0))
    f0 = obs[0, propfail.OBS["thrust"]][0]
    for _ in range(10):
        obs = env.step(np.array([[1.0, -1, -1, -1]], dtype=np.float32))[0]
    assert abs(vehicle_delta(np.array([f0]), np.array([obs[0, propfail.OBS["thrust"]][0]]), v)[0]) < 1e-3


def test_adaptive_law_without_shift_flies_as_the_fixed_law():
    """adapt all zero: the same actions, bit for bit, as the law without adapt."""
    _assert_fly_alike(_law(full_thrust_s=0.3, coast_s=0.2), _adaptive(), mass_scale=(0.9, 1.1), f_max=(7.0, 8.0))


def test_adaptive_law_lengthens_the_burst_of_a_heavier_vehicle():
    """d(full_thrust_s)/d(delta) = -0.1 s: a vehicle with 10 % less thrust-to-weight (delta ~ -0.9)
    keeps full thrust ~0.09 s longer; the nominal one as the law says; and a population of it
    flies each env as the law alone (restarted episodes get the unshifted law back)."""
    from propfail.policies.spinup.law import N_ADAPT

    shift = np.zeros(N_ADAPT)
    shift[0] = -0.1
    law = _adaptive(adapt=shift, full_thrust_s=0.305)
    v = propfail.Vehicle.paper(f_max=7.6)
    nominal, heavy = dict(mass_scale=(1.0, 1.0), inertia_scale=(1.0, 1.0)), dict(mass_scale=(1.1, 1.1), inertia_scale=(1.0, 1.0))
    policy = SpinUpPolicy(law, v, 100.0)
    assert _burst_steps(policy, **nominal) == [31]
    steps = _burst_steps(policy, episodes=2, **heavy)
    assert steps == [40, 40], steps  # 0.305 s + 0.1 s * 0.909, and again after a restart
    pop = SpinUpPolicy.population([law], 1, v, 100.0)
    assert _burst_steps(pop, episodes=2, **heavy) == [40, 40]


def test_search_space_adaptive_inverse():
    from propfail.policies.spinup.law import N_ADAPT
    from propfail.policies.spinup.space import SearchSpace

    space = SearchSpace(adaptive=True)
    assert space.dim == 4 + N_FEATURES + N_ADAPT
    law = _adaptive(adapt=np.linspace(-0.5, 0.5, N_ADAPT))
    back = space.law(space.theta(law))
    np.testing.assert_allclose(back.adapt, law.adapt, atol=1e-12)
    np.testing.assert_allclose(back.weights, law.weights, atol=1e-12)
    assert abs(back.full_thrust_s - law.full_thrust_s) < 1e-12
    # a fixed law starts an adaptive search unshifted
    assert space.law(space.theta(_law(full_thrust_s=0.3))).adapt == (0.0,) * N_ADAPT
    with pytest.raises(ValueError, match="adaptive"):
        SearchSpace(adaptive=True, open_loop=False)


def test_search_space_adapt_only_keeps_the_base_law():
    from propfail.policies.spinup.law import N_ADAPT
    from propfail.policies.spinup.space import SearchSpace

    base = _law(full_thrust_s=0.4, coast_s=0.0)
    space = SearchSpace(adaptive=True, base=base)
    assert space.dim == N_ADAPT
    np.testing.assert_array_equal(space.theta(base), np.zeros(N_ADAPT))
    law = space.law(np.arange(N_ADAPT, dtype=float))
    assert law.weights == base.weights and law.full_thrust_s == base.full_thrust_s
    assert law.adapt[:3] == (0.0, 0.1, 2.0)
    np.testing.assert_allclose(space.theta(law), np.arange(N_ADAPT), atol=1e-12)
    with pytest.raises(ValueError, match="base"):
        SearchSpace(base=base)
    with pytest.raises(ValueError, match="theta"):
        space.law(np.zeros(4))


def test_without_adaptation_drops_the_shifts_only():
    """The in-flight hand-over (DetectedSpinUp) flies an adaptive schedule's fixed part."""
    from propfail.policies.spinup.detected import DetectedSpinUp
    from propfail.policies.spinup.law import N_ADAPT

    shift = np.zeros(N_ADAPT)
    shift[0] = -0.1
    v = propfail.Vehicle.paper(f_max=7.6)
    adaptive = SpinUpPolicy(SpinUpSchedule(((8.0, _adaptive(adapt=shift)), (math.inf, _law(full_thrust_s=0.0, coast_s=0.0)))), v, 100.0)
    fixed = adaptive.without_adaptation()
    assert [law.adapt for law in fixed.laws] == [(), ()]
    assert [dataclasses.replace(law, adapt=()) for law in adaptive.laws] == fixed.laws
    assert fixed.without_adaptation() is fixed
    env = gym.make("propfail/MidFlightThree-v0")
    assert all(not law.adapt for law in DetectedSpinUp.for_env(env, spin_up=adaptive).spin_up.laws)


# ---------------------------------------------------------------------------------------------
# weights varying with time (knots_s)


def _knotted(knots=(0.0, 0.05), **kw) -> SpinUpLaw:
    """A tumble-damping law at the first knot, all zeros (a = 0 exactly) at the others."""
    rows = np.zeros((len(knots), n_weights(0)))
    rows[0, 1] = 4.0
    fields = {"full_thrust_s": 0.05, "coast_s": 0.03, "weights": tuple(rows.ravel()), "knots_s": tuple(knots), **kw}
    return SpinUpLaw(**fields)


def test_knots_validate_and_round_trip(tmp_path):
    law = _knotted((0.0, 0.2, 0.5))
    assert law.n_knots == 3 and law.weight_rows().shape == (3, n_weights(0))
    law.save(tmp_path / "k.json")
    assert SpinUpLaw.load(tmp_path / "k.json") == law
    assert "knots_s" not in _law().to_dict()  # a law constant in time writes its file as before
    for bad in ((0.2, 0.5), (0.0,), (0.0, 0.5, 0.5), (0.0, math.inf)):
        with pytest.raises(ValueError, match="knots_s"):
            SpinUpLaw(0.3, 0.3, (0.0,) * (len(bad) * n_weights(0)), knots_s=bad)
    with pytest.raises(ValueError, match="weights: expected 26 numbers for hidden=0 and 2 knot"):
        SpinUpLaw(0.3, 0.3, (0.0,) * 13, knots_s=(0.0, 1.0))


def test_weights_between_knots_are_linear_and_constant_outside():
    from propfail.policies.spinup.law import weights_at

    rng = np.random.default_rng(3)
    knots = np.array([[0.0, 0.4, 0.9, 1.6], [0.0, 0.1, 0.2, 0.3]])
    rows = rng.normal(size=(2, 4, 5))
    t = np.array([-0.2, 0.0, 0.25, 0.4, 0.77, 1.6, 3.0])
    for ti in t:
        got = weights_at(np.full(2, ti), knots, rows)
        want = [[np.interp(ti, knots[n], rows[n, :, i]) for i in range(5)] for n in range(2)]
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)
    one = rows[:, :1]
    np.testing.assert_array_equal(weights_at(np.full(2, 0.5), knots[:, :1], one), one[:, 0])


def test_knotted_law_flies_each_knots_weights():
    """Damping weights at 0 s, zeros from 0.05 s on: the law's thrust is exactly 0 (a = tanh 0)
    from 0.05 s after the open-loop phases until the hand-over, and not before."""
    policy = SpinUpPolicy(_knotted(), propfail.Vehicle.paper(f_max=7.6), 100.0)
    env, obs = _batch(2, 1)
    a = []
    for _ in range(30):
        act, _ = policy.predict(obs)
        a.append(act[:, 0])
        obs = env.step(act)[0]
    a = np.array(a)
    assert np.all(a[:5] == 1.0) and np.all(a[5:8] == -1.0)
    assert np.all(a[8:13] != 0.0)  # 0-0.04 s of the law: interpolating towards zero
    assert np.all(a[13:] == 0.0)


def test_schedule_mixes_a_knotted_law_with_fixed_ones():
    """A population of a knotted hover law and a fixed law flies each env as the law alone."""
    _assert_population_flies_as_alone([_knotted((0.0, 0.05, 0.1)), _law(full_thrust_s=0.2, coast_s=0.1)], 2, 60)


def test_search_space_with_knots():
    from propfail.policies.spinup.space import SearchSpace

    space = SearchSpace(knots_s=(0.0, 0.4, 0.9))
    assert space.dim == 4 + 3 * n_weights(0)
    fixed = _law(full_thrust_s=0.4)
    tiled = space.law(space.theta(fixed))  # a law constant in time starts every knot's row alike
    assert tiled.knots_s == (0.0, 0.4, 0.9)
    np.testing.assert_allclose(tiled.weight_rows(), np.repeat(fixed.weight_rows(), 3, axis=0), atol=1e-12)
    law = space.law(np.linspace(-1, 1, space.dim))
    np.testing.assert_allclose(space.theta(law), np.linspace(-1, 1, space.dim), atol=1e-12)
    with pytest.raises(ValueError, match="knots"):
        space.theta(_knotted((0.0, 0.5)))
    with pytest.raises(ValueError, match="theta"):
        space.law(np.zeros(4 + n_weights(0)))
    with pytest.raises(ValueError, match="knots_s"):
        SearchSpace(adaptive=True, base=fixed, knots_s=(0.0, 1.0))


def _hover_obs(z: float, v_z: float) -> np.ndarray:
    obs = np.zeros((1, 26), dtype=np.float32)
    obs[0, [6, 10, 14]] = 1.0
    obs[0, 18] = 1.2
    obs[0, 2], obs[0, 5] = z, v_z
    return obs


# a fall (v_z < -5 m/s), then arrested (v_z > -2 m/s) at z = -2 m, then on below it
FALL = [(0.0, 0.0), (-1.0, -6.0), (-2.0, -1.0), (-2.5, 0.5), (-3.0, -6.0), (-3.1, -1.0)]


def test_hold_modes_after_the_hand_over():
    """"position" (the default) holds where the LQR took over; "velocity" never holds a point;
    "arrest" holds where the first fall was arrested (`ArrestPoint`), observed values alone."""
    v = propfail.Vehicle.paper(f_max=7.6)
    law = _law()
    with pytest.raises(ValueError, match="hold"):
        SpinUpPolicy(law, v, 100.0, hold="altitude")
    base = SpinUpPolicy(law, v, 100.0)
    assert base.hold == "position" and base.with_hold("position") is base
    held = {}
    for hold in ("velocity", "arrest"):
        policy = base.with_hold(hold)
        assert policy.hold == hold and policy.without_adaptation().hold == hold
        held[hold] = []
        for z, vz in FALL:
            policy.predict(_hover_obs(z, vz))
            held[hold].append(policy.hold_position[0, 2])
    assert held["velocity"] == [np.float32(z) for z, _ in FALL]
    assert held["arrest"] == [0.0, -1.0, -2.0, -2.0, -2.0, -2.0]
    sched = SpinUpPolicy(SpinUpSchedule.single(law), v, 100.0, hold="arrest")
    pop = SpinUpPolicy.population([law], 1, v, 100.0, hold="arrest")
    for p in (sched, pop):
        for z, vz in FALL[:3]:
            p.predict(_hover_obs(z, vz))
        assert p.hold_position[0, 2] == -2.0
        p.predict(_hover_obs(-2.2, 0.0), episode_start=np.array([True]))
        assert p.hold_position[0, 2] == np.float32(-2.2)  # a new episode forgets the arrest


def test_handover_at_the_arrest():
    """handover="arrest": the LQR takes over at the latest at the step the fall is arrested (a
    hover far from the periodic solution never latches with the default "orbit"); it stays
    latched; a new episode starts on the law again; copies keep the setting."""
    v = propfail.Vehicle.paper(f_max=7.6)
    law = _law()
    with pytest.raises(ValueError, match="handover"):
        SpinUpPolicy(law, v, 100.0, handover="crash")
    with pytest.raises(ValueError, match="handover"):
        SpinUpPolicy(law, v, 100.0).with_hold("position", handover="never")
    orbit = SpinUpPolicy(law, v, 100.0)
    policy = orbit.with_hold("position", "arrest")
    assert orbit.handover == "orbit" and policy.handover == "arrest" and policy.hold == "position"
    assert policy.with_hold("position") is policy and policy.without_adaptation().handover == "arrest"
    assert SpinUpPolicy.population([law], 1, v, 100.0, handover="arrest").handover == "arrest"
    latched = {"orbit": [], "arrest": []}
    for name, p in (("orbit", orbit), ("arrest", policy)):
        for z, vz in FALL:
            p.predict(_hover_obs(z, vz))
            latched[name].append(bool(p.handed_over[0]))
    assert latched["orbit"] == [False] * len(FALL)
    assert latched["arrest"] == [False, False, True, True, True, True]
    p.predict(_hover_obs(0.0, 0.0), episode_start=np.array([True]))
    assert not p.handed_over[0]


def test_arrest_point_feature_reads_the_same_point():
    from propfail.policies.features import HistoryFeatures

    f = HistoryFeatures(100.0, arrest_point=True)
    assert f.size == 26 + 2 * 10 + 3 + 4 and f.settings()["arrest_point"] is True
    assert "arrest_point" not in HistoryFeatures(100.0).settings()
    got = [f(_hover_obs(z, vz), episode_start=np.array([k == 0]))[0, -4:] for k, (z, vz) in enumerate(FALL)]
    np.testing.assert_allclose(got, [[0, 0, 0, 0], [0, 0, 0, 0], [1, 0, 0, 0], [1, 0, 0, -0.5], [1, 0, 0, -1.0],
                                     [1, 0, 0, -1.1]], atol=1e-6)
    with pytest.raises(TypeError, match="arrest_point"):
        HistoryFeatures(100.0, arrest_point=1)


# ---- inertia-adaptive laws (the spread row's failures follow I_zz / I_xx) ------------------------

def test_inertia_adaptive_law_round_trips(tmp_path):
    from propfail.policies.spinup.law import N_ADAPT

    a = _adaptive(adapt=np.linspace(-1, 1, N_ADAPT), adapt_inertia=np.linspace(1, -1, N_ADAPT),
                  adapt_inertia_low=np.linspace(0.5, -2, N_ADAPT))
    a.save(tmp_path / "a.json")
    assert SpinUpLaw.load(tmp_path / "a.json") == a
    for name in ("adapt_inertia", "adapt_inertia_low"):  # a law without them: its file is unchanged
        assert name not in _adaptive().to_dict()


def _full_thrust_burst(n, seed, **kw):
    """Envs flown at full thrust on propeller 1 for ADAPT_S; (env, first obs, obs after)."""
    env, obs = _batch(n, seed, **kw)
    first = obs.copy()
    for _ in range(10):
        obs = env.step(np.tile(np.array([1.0, -1, -1, -1], dtype=np.float32), (n, 1)))[0]
    return env, first, obs


def test_inertia_delta_reads_the_inertia_ratio():
    """0 to the bit on the nominal start; about +-1 for I_zz / I_xx 10 % off whatever the mass,
    f_max and the inertias' common scale; within 0.25 of the truth over the spread."""
    from propfail.policies.spinup.law import inertia_delta, inertia_reading, nominal_inertia_reading

    v = propfail.Vehicle.paper(f_max=7.6)
    nominal = nominal_inertia_reading(v, 100.0)
    level = dict(init_pos_max=0.0, init_vel_max=0.0, init_tilt_max=0.0, init_rate_max=0.0, random_yaw=False)
    rates = lambda o: o[:, propfail.OBS["rates"]].astype(np.float64)  # noqa: E731

    def delta(vehicle, **kw):
        _, first, obs = _full_thrust_burst(1, 4, vehicle=vehicle, **{**level, **kw})
        return inertia_delta(inertia_reading(rates(first), rates(obs)), nominal)[0]

    ixx, _, izz = v.inertia_total
    with_inertia = lambda sx, sz: v.replace(inertia_total=(ixx * sx, ixx * sx, izz * sz))  # noqa: E731
    assert delta(v, mass_scale=1.0, inertia_scale=1.0) == 0.0
    assert abs(delta(with_inertia(1.0, 1.1), mass_scale=1.0, inertia_scale=1.0) - 1.0) < 0.15
    assert abs(delta(with_inertia(1.1, 1.0), mass_scale=1.1, inertia_scale=1.0, f_max=7.0) - (1 / 1.1 - 1) / 0.1) < 0.15
    assert abs(delta(with_inertia(1.1, 1.1), mass_scale=1.1, inertia_scale=1.0)) < 0.1
    env, first, obs = _full_thrust_burst(64, 9, mass_scale=(0.9, 1.1), inertia_scale=(0.9, 1.1), f_max=(7.0, 8.0))
    d = inertia_delta(inertia_reading(rates(first), rates(obs)), nominal)
    inertia = np.array([veh.inertia_total for veh in env.batch.vehicles()])
    truth = ((inertia[:, 2] / inertia[:, 0]) / (izz / ixx) - 1.0) / 0.1
    assert np.abs(d - truth).max() < 0.25, np.abs(d - truth).max()
    assert np.corrcoef(d, truth)[0, 1] > 0.98
    # unreadable (no change of the yaw rate): no shift
    assert inertia_delta(inertia_reading(np.zeros((1, 3)), np.zeros((1, 3))), nominal)[0] == 0.0
    # bad input: a clear error naming the argument
    with pytest.raises(ValueError, match="rates_now: expected \\(N, 3\\)"):
        inertia_reading(np.zeros((2, 3)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="rates_start"):
        inertia_reading(np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="control_hz"):
        nominal_inertia_reading(v, 0.0)
    with pytest.raises(TypeError, match="vehicle"):
        nominal_inertia_reading("paper", 100.0)


def test_inertia_adaptive_law_without_shift_flies_as_the_law_without_it():
    from propfail.policies.spinup.law import N_ADAPT

    shift = np.zeros(N_ADAPT)
    shift[0] = -0.1
    plain, zero = _adaptive(adapt=shift), _adaptive(adapt=shift, adapt_inertia=(0.0,) * N_ADAPT)
    _assert_fly_alike(plain, zero, mass_scale=(0.9, 1.1), inertia_scale=(0.9, 1.1))


def test_inertia_adaptive_law_lengthens_the_burst_by_the_inertia_ratio():
    """d(full_thrust_s)/d(inertia_delta) = +0.1 s: I_zz x 1.1 (delta ~ +1) keeps full thrust
    ~0.1 s longer, the mass and a common inertia scale do not; a restart and a population fly
    it the same."""
    from propfail.policies.spinup.law import N_ADAPT

    shift = np.zeros(N_ADAPT)
    shift[0] = 0.1
    law = _law(full_thrust_s=0.305, coast_s=0.2, adapt_inertia=tuple(shift))
    v = propfail.Vehicle.paper(f_max=7.6)
    ixx, _, izz = v.inertia_total
    scaled = lambda m, i: dict(mass_scale=(m, m), inertia_scale=(i, i))  # noqa: E731
    slow_yaw = dict(vehicle=v.replace(inertia_total=(ixx, ixx, 1.1 * izz)), **scaled(1.0, 1.0))
    policy = SpinUpPolicy(law, v, 100.0)
    assert _burst_steps(policy, **scaled(1.0, 1.0)) == [31]
    assert _burst_steps(policy, **scaled(1.1, 1.0)) == [31]
    assert _burst_steps(policy, **scaled(1.0, 1.1)) == [31]
    assert _burst_steps(policy, episodes=2, **slow_yaw) == [41, 41]
    assert _burst_steps(SpinUpPolicy.population([law], 1, v, 100.0), episodes=2, **slow_yaw) == [41, 41]


def test_inertia_low_shift_acts_below_the_nominal_ratio_only():
    """`adapt_inertia_low` adds its slope for I_zz / I_xx below the nominal's (delta ~ -1: the
    burst ~0.1 s longer here), nothing above it or at it; zero low shifts fly as none, bit for bit."""
    from propfail.policies.spinup.law import N_ADAPT

    shift = np.zeros(N_ADAPT)
    shift[0] = -0.1
    law = _law(full_thrust_s=0.305, coast_s=0.2, adapt_inertia_low=tuple(shift))
    v = propfail.Vehicle.paper(f_max=7.6)
    ixx, _, izz = v.inertia_total
    unscaled = dict(mass_scale=(1.0, 1.0), inertia_scale=(1.0, 1.0))
    yaw = lambda s: dict(vehicle=v.replace(inertia_total=(ixx, ixx, s * izz)), **unscaled)  # noqa: E731
    policy = SpinUpPolicy(law, v, 100.0)
    assert _burst_steps(policy, **unscaled) == [31]
    assert _burst_steps(policy, **yaw(1.1)) == [31]
    assert _burst_steps(policy, episodes=2, **yaw(0.9)) == [41, 41]
    both = _law(full_thrust_s=0.305, coast_s=0.2, adapt_inertia=tuple(shift), adapt_inertia_low=tuple(shift))
    assert _burst_steps(SpinUpPolicy(both, v, 100.0), **yaw(0.9)) == [51]  # the slopes add: 0.1 + 0.1 s
    assert _burst_steps(SpinUpPolicy(both, v, 100.0), **yaw(1.1)) == [21]  # the common slope alone
    plain = _adaptive(adapt_inertia=np.linspace(0.3, -0.3, N_ADAPT))
    _assert_fly_alike(plain, dataclasses.replace(plain, adapt_inertia_low=(0.0,) * N_ADAPT),
                      mass_scale=(0.9, 1.1), inertia_scale=(0.9, 1.1))
    assert [(l.adapt_inertia, l.adapt_inertia_low) for l in SpinUpPolicy(both, v, 100.0).without_adaptation().laws] == [((), ())]
    kept = SpinUpPolicy(both, v, 100.0).without_adaptation(inertia=False).laws[0]
    assert (kept.adapt_inertia, kept.adapt_inertia_low) == (both.adapt_inertia, both.adapt_inertia_low)


def test_search_space_moves_only_the_named_shifts():
    from propfail.policies.spinup.law import N_ADAPT
    from propfail.policies.spinup.space import SearchSpace

    base = _adaptive(adapt=np.linspace(-0.5, 0.5, N_ADAPT), adapt_inertia=np.linspace(0.3, -0.3, N_ADAPT))
    low = SearchSpace(adaptive=True, base=base, only=("adapt_inertia_low",))
    assert low.dim == N_ADAPT and low.shift_fields == ("adapt_inertia_low",)
    np.testing.assert_array_equal(low.theta(base), np.zeros(N_ADAPT))
    th = np.linspace(-1, 1, N_ADAPT)
    moved = low.law(th)
    assert (moved.adapt, moved.adapt_inertia, moved.weights) == (base.adapt, base.adapt_inertia, base.weights)
    np.testing.assert_allclose(low.theta(moved), th, atol=1e-12)
    every = SearchSpace(adaptive=True, inertia=True, inertia_low=True)
    assert every.dim == 4 + N_FEATURES + 3 * N_ADAPT
    np.testing.assert_allclose(every.law(every.theta(moved)).adapt_inertia_low, moved.adapt_inertia_low, atol=1e-12)
    for bad in [dict(only=("adapt_inertia_low",)), dict(base=base, only=("adapt_yaw",)),
                dict(base=base, only=("adapt", "adapt"))]:
        with pytest.raises(ValueError, match="only: distinct names"):
            SearchSpace(adaptive=True, **bad)
    with pytest.raises(ValueError, match="inertia_low"):
        SearchSpace(inertia_low=True)


def test_search_space_inertia_shifts():
    from propfail.policies.spinup.law import N_ADAPT
    from propfail.policies.spinup.space import SearchSpace

    space = SearchSpace(adaptive=True, inertia=True)
    assert space.dim == 4 + N_FEATURES + 2 * N_ADAPT
    law = _adaptive(adapt=np.linspace(-0.5, 0.5, N_ADAPT), adapt_inertia=np.linspace(0.3, -0.3, N_ADAPT))
    back = space.law(space.theta(law))
    np.testing.assert_allclose(back.adapt, law.adapt, atol=1e-12)
    np.testing.assert_allclose(back.adapt_inertia, law.adapt_inertia, atol=1e-12)
    # around a base law: its T/W shifts start where they are, the inertia shifts at 0
    base = _adaptive(adapt=np.linspace(-0.5, 0.5, N_ADAPT))
    only = SearchSpace(adaptive=True, base=base, inertia=True)
    assert only.dim == 2 * N_ADAPT
    th = only.theta(base)
    np.testing.assert_array_equal(th[N_ADAPT:], np.zeros(N_ADAPT))
    same = only.law(th)
    np.testing.assert_allclose(same.adapt, base.adapt, atol=1e-12)
    assert same.adapt_inertia == (0.0,) * N_ADAPT and same.weights == base.weights
    with pytest.raises(ValueError, match="inertia"):
        SearchSpace(inertia=True)
    with pytest.raises(ValueError, match="theta"):
        only.law(np.zeros(N_ADAPT))


def test_without_adaptation_can_keep_the_inertia_shifts():
    """In flight the first reading is no hover, so the T/W shift cannot be read; the inertia one can."""
    from propfail.policies.spinup.law import N_ADAPT

    v = propfail.Vehicle.paper(f_max=7.6)
    law = _adaptive(adapt=np.full(N_ADAPT, 0.01), adapt_inertia=np.full(N_ADAPT, 0.02))
    policy = SpinUpPolicy(law, v, 100.0)
    assert [(l.adapt, l.adapt_inertia) for l in policy.without_adaptation().laws] == [((), ())]
    kept = policy.without_adaptation(inertia=False)
    assert [(l.adapt, l.adapt_inertia) for l in kept.laws] == [((), law.adapt_inertia)]
    assert kept.without_adaptation(inertia=False) is kept
    from propfail.policies.spinup.detected import DetectedSpinUp

    flown = DetectedSpinUp.for_env(gym.make("propfail/MidFlightThree-v0"), spin_up=policy).spin_up
    assert [(l.adapt, l.adapt_inertia) for l in flown.laws] == [((), law.adapt_inertia)]


def test_schedule_inertia_bands_validate_and_round_trip(tmp_path):
    a, b = _adaptive(), _adaptive(full_thrust_s=0.4)
    yawing = _law(full_thrust_s=0.0, coast_s=0.0)
    s = SpinUpSchedule(((8.0, a), (math.inf, yawing)), ((-0.5, b),))
    assert s.laws == [a, yawing, b]
    s.save(tmp_path / "s.json")
    assert SpinUpSchedule.load(tmp_path / "s.json") == s
    SpinUpSchedule(s.regimes).save(tmp_path / "plain.json")
    assert "inertia_bands" not in (tmp_path / "plain.json").read_text()  # a schedule without bands: the file as before
    with pytest.raises(ValueError, match="inertia_bands: bounds"):
        SpinUpSchedule(s.regimes, ((-0.5, b), (-0.5, b)))
    for bad in (((math.nan, b),), ((-math.inf, b),), ((math.inf, b), (math.inf, b)), ((math.inf, a), (1.0, b))):
        with pytest.raises(ValueError, match="inertia_bands: bounds"):
            SpinUpSchedule(s.regimes, bad)
    every = SpinUpSchedule(s.regimes, ((-0.5, b), (1.0, a), (math.inf, b)))  # a band on each side of the regime's law
    every.save(tmp_path / "every.json")
    assert SpinUpSchedule.load(tmp_path / "every.json") == every
    assert "Infinity" not in (tmp_path / "every.json").read_text()  # (plain JSON: null, as the regimes' last bound)
    with pytest.raises(ValueError, match="inertia_bands: the first regime's law"):
        SpinUpSchedule(s.regimes, ((-0.5, _law(full_thrust_s=0.05)),))
    with pytest.raises(ValueError, match="inertia_bands: the first regime's law"):
        SpinUpSchedule(((8.0, _law(full_thrust_s=0.05)), (math.inf, yawing)), ((-0.5, b),))
    with pytest.raises(ValueError, match="hidden"):
        SpinUpSchedule(s.regimes, ((-0.5, _law(hidden=2, weights=(0.0,) * n_weights(2))),))
    with pytest.raises(TypeError, match="inertia_bands: expected SpinUpLaw"):
        SpinUpSchedule(s.regimes, ((-0.5, "law"),))  # type: ignore[arg-type]


def test_inertia_band_switches_the_law_where_the_reading_is_below():
    """Each env flies, bit for bit, the hover law or the band's, by its inertia reading at ADAPT_S."""
    from propfail.policies.spinup.law import ADAPT_S, N_ADAPT, inertia_delta, inertia_reading

    v = propfail.Vehicle.paper(f_max=7.6)
    hover = _adaptive(adapt_inertia=np.linspace(0.3, -0.3, N_ADAPT))
    band = _adaptive(full_thrust_s=0.45, coast_s=0.1, weights=tuple(np.linspace(-1.0, 1.0, N_FEATURES)),
                     adapt_inertia=np.linspace(-0.2, 0.2, N_ADAPT))
    yawing = _law(full_thrust_s=0.0, coast_s=0.0)
    kw = dict(inertia_scale=(0.85, 1.15), mass_scale=(0.9, 1.1))
    policies = {name: SpinUpPolicy(SpinUpSchedule(((8.0, law), (math.inf, yawing)), bands), v, 100.0)
                for name, law, bands in (("banded", hover, ((-0.5, band),)), ("hover", hover, ()), ("band", band, ()))}
    envs = {name: _batch(16, 11, **kw) for name in policies}
    acts: dict[str, list] = {name: [] for name in policies}
    rates = lambda name: envs[name][1][:, propfail.OBS["rates"]].astype(np.float64)  # noqa: E731
    rates0 = rates("banded")
    for k in range(60):
        if k == int(round(ADAPT_S * 100.0)):  # what the banded policy reads
            reading = inertia_delta(inertia_reading(rates0, rates("banded")), policies["banded"]._nominal_reading)
        for name, policy in policies.items():
            env, obs = envs[name]
            a, _ = policy.predict(obs)
            acts[name].append(a)
            envs[name] = (env, env.step(a)[0])
    switched = policies["banded"].regime == 2
    np.testing.assert_array_equal(switched, reading < -0.5)
    assert 0 < switched.sum() < 16, "the spread must put envs on both sides of the bound"
    got, hov, bnd = (np.stack(acts[n]) for n in ("banded", "hover", "band"))
    np.testing.assert_array_equal(got[:, ~switched], hov[:, ~switched])
    np.testing.assert_array_equal(got[:, switched], bnd[:, switched])
    assert not np.array_equal(hov[:, switched], bnd[:, switched])  # (the two laws differ there)
    # the bands go with the inertia reading: dropped with it, kept without the T/W shift alone
    assert policies["banded"].without_adaptation().schedule.inertia_bands == ()
    assert policies["banded"].without_adaptation(inertia=False).schedule.inertia_bands == ((-0.5, dataclasses.replace(band, adapt=())),)
    assert policies["banded"].without_bands().schedule.inertia_bands == ()
    assert policies["hover"].without_bands() is policies["hover"]
