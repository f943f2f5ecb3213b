"""The in-flight feature map (`HistoryFeatures`) and DAgger imitation (`propfail.training.imitation`)."""

from __future__ import annotations

import numpy as np
import pytest

from propfail import OBS
from propfail.policies.features import HistoryFeatures

DT = 0.01


def _obs(n: int, rng: np.random.Generator) -> np.ndarray:
    obs = rng.normal(size=(n, 26)).astype(np.float32)
    obs[:, OBS["lost"]] = 0.0
    return obs


def test_features_layout_and_differences():
    rng = np.random.default_rng(0)
    f = HistoryFeatures(100.0, history=2)
    assert f.size == 26 + 2 * 10 + 3
    o0 = _obs(3, rng)
    x0 = f(o0, episode_start=np.ones(3, bool))
    assert x0.shape == (3, f.size) and x0.dtype == np.float32
    np.testing.assert_array_equal(x0[:, :26], o0)
    np.testing.assert_array_equal(x0[:, 26:46], 0.0)  # the history starts filled with the first obs
    o1 = _obs(3, rng)
    x1 = f(o1)
    d_rates = (o1[:, OBS["rates"]].astype(np.float64) - o0[:, OBS["rates"]]) / DT
    np.testing.assert_allclose(x1[:, 26:29], d_rates, rtol=1e-5)  # newest change first
    np.testing.assert_allclose(x1[:, 36:46], 0.0, atol=0)  # one step back: first obs minus itself
    o2 = _obs(3, rng)
    x2 = f(o2)
    thrust = OBS["thrust"]
    older = (o1[:, thrust].astype(np.float64) - o0[:, thrust]) / DT
    np.testing.assert_allclose(x2[:, 42:46], older, rtol=1e-5)  # the change one step earlier


def test_features_integral_band_clamp_and_restart():
    f = HistoryFeatures(100.0, integral_band=1.0, integral_limit=0.05)
    obs = np.zeros((2, 26), np.float32)
    obs[0, OBS["pos"]] = [0.5, 2.0, -0.5]  # y outside the band: not integrated
    obs[1, OBS["pos"]] = [0.1, 0.0, 0.0]
    x = f(obs, episode_start=[True, True])
    np.testing.assert_allclose(x[:, -3:], [[0.005, 0.0, -0.005], [0.001, 0.0, 0.0]], rtol=1e-6)
    for _ in range(20):
        x = f(obs)
    np.testing.assert_allclose(x[0, -3:], [0.05, 0.0, -0.05], rtol=1e-6)  # clamped
    x = f(obs, episode_start=[True, False])
    np.testing.assert_allclose(x[0, -3:], [0.005, 0.0, -0.005], rtol=1e-6)  # env 0 restarted
    np.testing.assert_allclose(x[1, -3:], [0.022, 0.0, 0.0], rtol=1e-5)  # env 1 went on (22 steps)


def test_features_propeller_clocks_time_the_switch_off():
    """clock_max > 0: per propeller the time since its reported thrust was above clock_thrust,
    clipped, restarted with the episode; without clocks the layout and settings are as before."""
    assert "clock_max" not in HistoryFeatures(100.0).settings()
    f = HistoryFeatures(100.0, clock_max=0.05, clock_thrust=0.3)
    assert f.size == 26 + 2 * 10 + 3 + 4 and f.settings()["clock_max"] == 0.05
    assert f.typical_scale().shape == (f.size,)
    obs = np.zeros((2, 26), np.float32)
    obs[:, OBS["thrust"]] = 1.2
    x = f(obs, episode_start=[True, True])
    np.testing.assert_array_equal(x[:, -4:], 0.0)
    obs[0, OBS["thrust"].start + 1] = 0.1  # env 0: propeller 2 switched off
    obs[1, OBS["thrust"].start + 3] = 0.31  # env 1: propeller 4 low, still above the threshold
    x = f(obs)
    np.testing.assert_allclose(x[:, -4:], [[0, 0.01, 0, 0], [0, 0, 0, 0]], rtol=1e-6)
    for _ in range(2):
        x = f(obs)
    np.testing.assert_allclose(x[0, -4:], [0, 0.03, 0, 0], rtol=1e-6)
    for _ in range(5):
        x = f(obs)
    np.testing.assert_allclose(x[0, -4:], [0, 0.05, 0, 0], rtol=1e-6)  # clipped
    x = f(obs, episode_start=[True, False])
    np.testing.assert_allclose(x[:, -4:], [[0, 0.01, 0, 0], [0, 0, 0, 0]], rtol=1e-6)  # env 0 restarted
    obs[0, OBS["thrust"].start + 1] = 1.0  # on again: the clock reads 0
    np.testing.assert_array_equal(f(obs)[0, -4:], 0.0)


def test_features_fine_scale_copies():
    """fine_tau > 0: tanh of the rates' (3 rad/s) and the up direction's (0.05) deviations from
    their exponential means over fine_tau, and of the velocity (1 m/s); means restart with the episode."""
    import math

    assert "fine_tau" not in HistoryFeatures(100.0).settings()
    f = HistoryFeatures(100.0, fine_tau=0.5)
    assert f.size == 26 + 2 * 10 + 3 + 9 and f.settings()["fine_tau"] == 0.5
    obs = np.zeros((2, 26), np.float32)
    obs[:, [6, 10, 14]] = 1.0
    obs[:, OBS["rates"].start] = 1.0
    obs[1, OBS["vel"].start + 2] = -2.0
    x = f(obs, episode_start=[True, True])
    np.testing.assert_allclose(x[:, -9:-3], 0.0, atol=0)  # the means start at the first observation
    np.testing.assert_allclose(x[1, -1], math.tanh(-2.0), rtol=1e-6)
    obs[:, OBS["rates"].start] = 4.0
    obs[0, OBS["rot"].start + 8] = 0.99  # up in body axes, z component
    x = f(obs)
    np.testing.assert_allclose(x[0, -9], math.tanh(1.0), rtol=1e-6)
    np.testing.assert_allclose(x[0, -4], math.tanh(-0.01 / 0.05), rtol=1e-5)
    a = 1.0 - math.exp(-0.01 / 0.5)
    x = f(obs)
    np.testing.assert_allclose(x[0, -9], math.tanh(3.0 * (1.0 - a) / 3.0), rtol=1e-6)
    x = f(obs, episode_start=[True, False])
    assert x[0, -9] == 0.0 and x[1, -9] > 0.0


@pytest.mark.parametrize("kw, err", [({"history": 0}, ValueError), ({"history": True}, TypeError), ({"history": 2.0}, TypeError),
                                     ({"integral_band": float("nan")}, ValueError), ({"integral_limit": 0.0}, ValueError),
                                     ({"integral_band": "1"}, TypeError), ({"clock_max": -1.0}, ValueError),
                                     ({"clock_max": float("inf")}, ValueError), ({"clock_thrust": 0.0}, ValueError),
                                     ({"fine_tau": -1.0}, ValueError), ({"fine_tau": float("inf")}, ValueError)])
def test_features_bad_settings(kw, err):
    with pytest.raises(err, match=next(iter(kw))):
        HistoryFeatures(100.0, **kw)


def test_features_typical_scale_layout():
    f = HistoryFeatures(100.0, history=3)
    scale = f.typical_scale()
    assert scale.shape == (f.size,) and (scale > 0).all()


def test_dagger_run_loads_and_replays(tmp_path):
    """A tiny DAgger run writes a policy folder that `load_policy` flies, with the same features
    as in training, deterministically; the same seed gives the same network."""
    pytest.importorskip("stable_baselines3")
    import gymnasium as gym

    import propfail
    from propfail.training.imitation import DaggerConfig, dagger

    cfg = DaggerConfig("propfail/MidFlightOne-v0", env_kwargs={"episode_seconds": 1.0}, rounds=2, num_envs=4, epochs=1,
                       batch_size=256, net_arch=[16])
    a = dagger(cfg, tmp_path / "a", say=lambda s: None)
    b = dagger(cfg, tmp_path / "b", say=lambda s: None)
    assert (a / "train_log.csv").read_text().splitlines()[0].startswith("round,samples")
    pa = propfail.load_policy("propfail/MidFlightOne-v0", a)
    pb = propfail.load_policy("propfail/MidFlightOne-v0", b)
    assert pa.features is not None and pa.features.size == 49
    env = gym.make_vec("propfail/MidFlightOne-v0", num_envs=2, vectorization_mode="vector_entry_point", episode_seconds=1.0)
    obs, _ = env.reset(seed=3)
    starts = np.ones(2, bool)
    for _ in range(20):
        act_a, _ = pa.predict(obs, episode_start=starts)
        act_b, _ = pb.predict(obs, episode_start=starts)
        np.testing.assert_array_equal(act_a, act_b)
        obs, _, term, trunc, _ = env.step(act_a)
        starts = term | trunc
    env.close()


def test_dagger_flies_its_conditions_side_by_side(tmp_path):
    """`conditions` split the envs between the nominal task and its field id, each labelled by its
    own expert (INDI told the truth here); a single condition is the run without any."""
    pytest.importorskip("stable_baselines3")
    from propfail.training.imitation import DaggerConfig, _condition_groups, dagger

    base = dict(env_kwargs={"episode_seconds": 0.5}, num_envs=5, epochs=1, batch_size=256, net_arch=[16], rounds=1, expert="indi")
    mixed = DaggerConfig("propfail/MidFlightOne-v0", conditions=["propfail/MidFlightOne-Field-v0", {"sensors": "onboard"}], **base)
    assert _condition_groups(mixed) == [("propfail/MidFlightOne-Field-v0", {"episode_seconds": 0.5}, 3),
                                        ("propfail/MidFlightOne-v0", {"episode_seconds": 0.5, "sensors": "onboard"}, 2)]
    rows = (dagger(mixed, tmp_path / "m", say=lambda s: None) / "train_log.csv").read_text().splitlines()
    assert rows[1].split(",")[:3] == ["0", "250", "5"]  # 5 envs x 50 steps, all flown by the experts
    one = dagger(DaggerConfig("propfail/MidFlightOne-v0", conditions=[{}], **base), tmp_path / "a", say=lambda s: None)
    none = dagger(DaggerConfig("propfail/MidFlightOne-v0", **base), tmp_path / "b", say=lambda s: None)
    assert (one / "network.npz").read_bytes() == (none / "network.npz").read_bytes()
    with pytest.raises(TypeError, match="conditions"):
        _condition_groups(DaggerConfig("propfail/MidFlightOne-v0", conditions=[3], **base))


def test_dagger_continues_from_a_policy_folder(tmp_path):
    """`init_from` starts from a run's network and normalisation; every round is the network's."""
    pytest.importorskip("stable_baselines3")
    import torch
    from stable_baselines3 import PPO

    from propfail.training.imitation import DaggerConfig, dagger

    base = dict(env_kwargs={"episode_seconds": 0.5}, num_envs=4, epochs=1, batch_size=256, net_arch=[16])
    a = dagger(DaggerConfig("propfail/MidFlightOne-v0", rounds=1, **base), tmp_path / "a", say=lambda s: None)
    b = dagger(DaggerConfig("propfail/MidFlightOne-v0", rounds=1, init_from=str(a), first_round=1, learning_rate=0.0, **base),
               tmp_path / "b", say=lambda s: None)
    rows = (b / "train_log.csv").read_text().splitlines()
    assert rows[1].split(",")[:3] == ["1", "200", "0"]  # round 1, the network flew every env
    pa = PPO.load(str(a / "model.zip"), device="cpu").policy.state_dict()
    pb = PPO.load(str(b / "model.zip"), device="cpu").policy.state_dict()
    assert all(torch.equal(pa[k], pb[k]) for k in pa)  # learning rate 0: the same network
    assert (a / "vecnormalize.pkl").read_bytes() != b""
    assert (b / "vecnormalize.npz").read_bytes() == (a / "vecnormalize.npz").read_bytes()  # continued from a's statistics


def test_spin_up_expert_takes_its_hold():
    """`spin_up_hold` and `spin_up_handover` reach the spin-up teacher (its labels after the
    arrest then depend on what `HistoryFeatures(arrest_point=True)` reads); the defaults are the
    shipped schedule's."""
    pytest.importorskip("stable_baselines3")
    import gymnasium as gym

    from propfail.training.imitation import DaggerConfig, _expert

    venv = gym.make_vec("propfail/MidFlightThree-v0", num_envs=2, vectorization_mode="vector_entry_point")
    assert _expert(DaggerConfig("propfail/MidFlightThree-v0", expert="spin-up"), venv).spin_up.hold == "position"
    assert _expert(DaggerConfig("propfail/MidFlightThree-v0", expert="spin-up", spin_up_hold="arrest"), venv).spin_up.hold == "arrest"
    tuned = _expert(DaggerConfig("propfail/MidFlightThree-v0", expert="spin-up", spin_up_hold="arrest",
                                 spin_up_options={"orbit_filter": False, "outer_hz": 100.0}), venv).spin_up
    assert tuned.hold == "arrest" and tuned.lqr.options["orbit_filter"] is False and tuned.lqr.options["outer_hz"] == 100.0
    assert tuned.handover == "orbit"
    early = _expert(DaggerConfig("propfail/MidFlightThree-v0", expert="spin-up", spin_up_handover="arrest"), venv).spin_up
    assert early.handover == "arrest" and early.hold == "position"
    with pytest.raises(ValueError, match="handover"):
        _expert(DaggerConfig("propfail/MidFlightThree-v0", expert="spin-up", spin_up_handover="late"), venv)
    # the schedule's inertia shift only when asked (the runs before it existed flew its fixed part)
    shifts = lambda cfg: [(law.adapt, bool(law.adapt_inertia)) for law in _expert(cfg, venv).spin_up.laws]  # noqa: E731
    shipped = [bool(law.adapt_inertia) for law in _expert(DaggerConfig("propfail/MidFlightThree-v0", expert="spin-up",
                                                                       spin_up_adapt_inertia=True), venv).spin_up.laws]
    assert any(shipped), "the shipped schedule's hover law adapts to the inertia ratio"
    assert shifts(DaggerConfig("propfail/MidFlightThree-v0", expert="spin-up")) == [((), False)] * len(shipped)
    assert shifts(DaggerConfig("propfail/MidFlightThree-v0", expert="spin-up", spin_up_adapt_inertia=True)) == \
        [((), x) for x in shipped]
    # the schedule's inertia bands only when asked (the runs before them flew without)
    bands = lambda **kw: _expert(DaggerConfig("propfail/MidFlightThree-v0", expert="spin-up", spin_up_adapt_inertia=True, **kw),  # noqa: E731
                                 venv).spin_up.schedule.inertia_bands
    assert bands() == () and bands(spin_up_inertia_bands=True), "the shipped schedule has an inertia band"
    # the third of a successive loss: the schedule's unless asked otherwise
    assert _expert(DaggerConfig("propfail/MidFlightThree-v0", expert="spin-up"), venv).after_pair is True
    assert _expert(DaggerConfig("propfail/MidFlightThree-v0", expert="spin-up", spin_up_after_pair=False), venv).after_pair is False
    venv.close()


def test_rollout_logs_each_first_episode_altitude_loss():
    """The DAgger log's altitude loss: start height minus the lowest height of the first episode,
    checked against the same flight stepped here (thrust off from the start: the vehicle falls)."""
    import gymnasium as gym

    from propfail.training.imitation import DaggerConfig, _rollout

    class Off:
        def switch_to(self, lost):
            pass

        def predict(self, obs, episode_start=None):
            return -np.ones((len(obs), 4), dtype=np.float32), None

    n, kw = 3, {"episode_seconds": 1.0}
    cfg = DaggerConfig("propfail/MidFlightThree-v0", env_kwargs=kw, action_noise=0.0)
    venv = gym.make_vec(cfg.env_id, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode="same_step", **kw)
    roll = _rollout(venv, Off(), HistoryFeatures(100.0), None, np.ones(n, bool), 5, cfg)
    ref = gym.make_vec(cfg.env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    obs, _ = ref.reset(seed=5)
    z = [obs[:, 2]]
    for _ in range(99):
        obs, *_ = ref.step(-np.ones((n, 4), dtype=np.float32))
        z.append(obs[:, 2])
    want = z[0] - np.min(z, axis=0)
    np.testing.assert_allclose(roll["altitude_loss"], want, rtol=1e-6)
    assert (want > 2.0).all()  # it fell


def test_one_sided_error_at_the_action_bounds():
    """At a saturated label only a prediction on the inside of the bound is an error."""
    torch = pytest.importorskip("torch")
    from propfail.training.imitation import _action_error

    pred = torch.tensor([1.3, 0.8, -1.4, -0.7, 0.2, 1.3])
    label = torch.tensor([1.0, 1.0, -1.0, -1.0, 0.5, 0.5])
    np.testing.assert_allclose(_action_error(pred, label, True).numpy(), [0.0, -0.2, 0.0, 0.3, -0.3, 0.8], atol=1e-6)
    np.testing.assert_allclose(_action_error(pred, label, False).numpy(), (pred - label).numpy(), atol=1e-6)


@pytest.mark.parametrize("quiet", [False, True])
def test_rollout_noise_spares_motors_commanded_off(quiet):
    """`quiet_off_motors`: a motor commanded off keeps its reported thrust below the clock
    threshold, as in deterministic flight; with the action noise it crosses it."""
    import gymnasium as gym

    from propfail.training.imitation import DaggerConfig, _rollout

    class OneOff:
        def switch_to(self, lost):
            pass

        def predict(self, obs, episode_start=None):
            a = np.zeros((len(obs), 4), dtype=np.float32)
            a[:, 0] = -1.0
            return a, None

    n, kw = 4, {"episode_seconds": 1.0}
    cfg = DaggerConfig("propfail/MidFlightThree-v0", env_kwargs=kw, quiet_off_motors=quiet)
    venv = gym.make_vec(cfg.env_id, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode="same_step", **kw)
    feats = HistoryFeatures(100.0, clock_max=3.0)
    roll = _rollout(venv, OneOff(), feats, None, np.ones(n, bool), 5, cfg)
    thrust0 = roll["x"][:, OBS["thrust"]][20 * n:, 0]  # after the motor has spun down
    above = float((thrust0 > feats.clock_thrust).mean())
    assert (above == 0.0) if quiet else (above > 0.2)


@pytest.mark.parametrize("name", ["one_sided_at_bounds", "quiet_off_motors", "spin_up_adapt_inertia", "spin_up_after_pair"])
def test_dagger_config_flags_must_be_bools(name):
    from propfail.training.imitation import DaggerConfig

    with pytest.raises(TypeError, match=name):
        DaggerConfig("propfail/MidFlightThree-v0", **{name: "yes"})


def test_planner_expert_reads_each_env_vehicle_and_plans_once(tmp_path):
    """The planner teacher (`expert="planner"`) is told each env's true vehicle at the plan,
    whatever flew the burst, takes its hold and `PlanConfig` from the config, and plans every
    hover start once: a one-round run writes a folder that `load_policy` flies."""
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("cma")
    import gymnasium as gym

    import propfail
    from propfail.training.imitation import DaggerConfig, PrivilegedPlanner, _expert, dagger

    spread = {"mass_scale": (0.9, 1.1), "inertia_scale": (0.9, 1.1), "f_max": (7.0, 8.0)}
    venv = gym.make_vec("propfail/LoseThree-v0", num_envs=3, vectorization_mode="vector_entry_point", **spread)
    cfg = DaggerConfig("propfail/LoseThree-v0", expert="planner", expert_options={"generations": 1, "popsize": 2},
                       spin_up_hold="arrest", spin_up_options={"outer_hz": 100.0})
    teacher = _expert(cfg, venv)
    assert isinstance(teacher, PrivilegedPlanner) and teacher.plan.generations == 1 and teacher.hold == "arrest"
    assert teacher.lqr.options["outer_hz"] == 100.0
    obs, _ = venv.reset(seed=5)
    starts = np.ones(3, bool)
    for _ in range(12):  # a burst the teacher did not fly: all motors off
        teacher.predict(obs, episode_start=starts)
        obs, *_ = venv.step(-np.ones((3, 4), np.float32))
        starts[:] = False
    truth = [s["vehicle"] for s in venv.unwrapped.batch.__getstate__()]
    nominal = np.asarray(teacher.vehicle.inertia_total)
    want = [[v.mass, v.f_max, v.inertia_total[0] / nominal[0], v.inertia_total[2] / nominal[2], v.sigma_mot] for v in truth]
    np.testing.assert_allclose(teacher.identified, want, rtol=1e-12)
    assert sorted(teacher.plans) == [0, 1, 2]
    assert len({round(v.f_max, 6) for v in truth}) == 3, "the spread draws three thrust limits"
    venv.close()
    with pytest.raises(ValueError, match="generations"):
        _expert(DaggerConfig("propfail/LoseThree-v0", expert="planner", expert_options={"generations": -1}), venv)
    run = DaggerConfig("propfail/LoseThree-v0", env_kwargs={"episode_seconds": 0.5}, expert="planner",
                       expert_options={"generations": 1, "popsize": 2}, rounds=1, num_envs=2, epochs=1, batch_size=256,
                       net_arch=[16], success="arrest")
    folder = dagger(run, tmp_path / "p", say=lambda s: None)
    assert "PrivilegedPlanner" in (folder / "config.yml").read_text()
    policy = propfail.load_policy("propfail/LoseThree-v0", folder)
    env = gym.make_vec("propfail/LoseThree-v0", num_envs=2, vectorization_mode="vector_entry_point", episode_seconds=0.5)
    obs, _ = env.reset(seed=1)
    act, _ = policy.predict(obs, episode_start=np.ones(2, bool))
    assert act.shape == (2, 4) and np.isfinite(act).all()
    env.close()


def test_residual_on_the_schedule_flies_the_schedule_at_zero_and_after_its_hand_over(tmp_path):
    """`ResidualSpinUp`: a zero correction flies the schedule bit for bit; a label maps back to
    the expert's action; once the schedule has handed over, the schedule alone flies. A residual
    DAgger run (`residual_scale`) writes its base schedule beside the network and loads with it."""
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("cma")
    import gymnasium as gym

    import propfail
    from propfail.policies.learned import BASE_SCHEDULE_FILE, ResidualSpinUp
    from propfail.training.imitation import DaggerConfig, dagger

    shipped = propfail.load_policy("propfail/LoseThree-v0", kind="searched")
    res = ResidualSpinUp(shipped.schedule, shipped.vehicle, 100.0, scale=2.0)
    ref = propfail.load_policy("propfail/LoseThree-v0", kind="searched")
    env = gym.make_vec("propfail/LoseThree-v0", num_envs=3, vectorization_mode="vector_entry_point")
    obs, _ = env.reset(seed=11)
    starts = np.ones(3, bool)
    rng = np.random.default_rng(0)
    handed = np.zeros(3, bool)
    for _ in range(1500):
        base, over = res.base_action(obs, episode_start=starts)
        want, _ = ref.predict(obs, episode_start=starts)
        np.testing.assert_array_equal(res.combine(base, over, np.zeros((3, 4), np.float32)), want)
        expert = np.clip(base + rng.normal(0.0, 0.3, base.shape), -1.0, 1.0).astype(np.float32)
        back = res.combine(base, np.zeros(3, bool), res.label(expert, base))
        np.testing.assert_allclose(back, expert, atol=1e-6)
        np.testing.assert_array_equal(res.combine(base, np.ones(3, bool), np.ones((3, 4), np.float32)), base)
        handed |= over
        obs, _, term, trunc, _ = env.step(want)
        starts = term | trunc
    env.close()
    assert handed.all(), "the schedule hands over to its LQR within 15 s of a hover start"
    with pytest.raises(ValueError, match="scale"):
        ResidualSpinUp(shipped.schedule, shipped.vehicle, 100.0, scale=0.0)
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="residual_scale"):
            DaggerConfig("propfail/LoseThree-v0", residual_scale=bad)
    with pytest.raises(TypeError, match="residual_scale"):
        DaggerConfig("propfail/LoseThree-v0", residual_scale="2")
    run = DaggerConfig("propfail/LoseThree-v0", env_kwargs={"episode_seconds": 0.5}, expert="planner",
                       expert_options={"generations": 1, "popsize": 2}, rounds=2, num_envs=2, epochs=1, batch_size=256,
                       net_arch=[16], success="arrest", residual_scale=2.0)
    folder = dagger(run, tmp_path / "r", say=lambda s: None)
    assert (folder / BASE_SCHEDULE_FILE).is_file()
    policy = propfail.load_policy("propfail/LoseThree-v0", folder)
    assert policy.spin_up_residual is not None and policy.spin_up_residual.scale == 2.0
    env = gym.make_vec("propfail/LoseThree-v0", num_envs=2, vectorization_mode="vector_entry_point", episode_seconds=0.5)
    obs, _ = env.reset(seed=2)
    act, _ = policy.predict(obs, episode_start=np.ones(2, bool))
    assert act.shape == (2, 4) and np.isfinite(act).all()
    env.close()
    (folder / BASE_SCHEDULE_FILE).unlink()
    with pytest.raises(FileNotFoundError, match=BASE_SCHEDULE_FILE):
        propfail.load_policy("propfail/LoseThree-v0", folder)
