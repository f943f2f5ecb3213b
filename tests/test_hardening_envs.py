"""The envs' copies, rendering and the policies' constructor arguments fail cleanly or copy fully:
`copy.copy(gym.make(...))` is an independent copy, every copy carries the render trail, the
setpoint is drawn where it is (not where a noisy sensor says), `render()` after `close()`
raises, `render_size` / `render_mode` are checked before gymnasium or pygame see them, and
`PlanConfig`, `RecoveryController` and `PlannedSpinUp` name the argument that is wrong."""

from __future__ import annotations

import copy
import os
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ClosedEnvironmentError, ResetNeeded

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # human mode must not need a display here

import propfail  # noqa: E402
from propfail.envs import QuadrocopterEnv, QuadrocopterVectorEnv  # noqa: E402
from propfail.policies.recovery import RecoveryController  # noqa: E402
from propfail.policies.spinup import planner  # noqa: E402
from propfail.policies.spinup.planner import PlanConfig, PlannedSpinUp  # noqa: E402
from propfail.render.frame import parse_size, snapshots  # noqa: E402

ONE = "propfail/Quadrocopter-v0"
NOISY = {"sensors": {"pos_std": 100.0}}

needs_pygame = pytest.mark.skipif(
    __import__("importlib").util.find_spec("pygame") is None, reason="rendering needs pygame-ce (pip install 'propfail[render]')"
)


def _hover(env) -> np.ndarray:
    v = env.unwrapped.config.vehicle
    f = v.mass * v.gravity / 4.0
    return np.full(4, 2.0 * (f - v.f_min) / (v.f_max - v.f_min) - 1.0, dtype=np.float32)


def _fly(env, steps: int, seed: int = 0):
    env.reset(seed=seed)
    a = _hover(env) + np.array([0.3, -0.2, 0.1, 0.0], dtype=np.float32)  # a drift: the trail bends
    for _ in range(steps):
        env.step(a)
    return env


# ---------------------------------------------------------------- copies


def test_copy_of_what_gym_make_returns_is_independent():
    env = gym.make(ONE)
    env.reset(seed=4)
    env.step(_hover(env))
    dup = copy.copy(env)
    assert dup.unwrapped is not env.unwrapped and dup.unwrapped.batch is not env.unwrapped.batch
    before = env.unwrapped.batch.states().copy()
    for _ in range(5):
        dup.step(np.ones(4, dtype=np.float32))
    assert np.array_equal(env.unwrapped.batch.states(), before)  # stepping the copy left the original alone
    # ... and the copy continues as the original does
    dup2 = copy.copy(env)
    a = np.linspace(-1, 1, 4).astype(np.float32)
    for _ in range(10):
        o1, o2 = env.step(a), dup2.step(a)
        assert np.array_equal(o1[0], o2[0]) and o1[1] == o2[1]


def test_gym_make_still_refuses_step_and_render_before_the_first_reset():
    env = gym.make(ONE)
    with pytest.raises(ResetNeeded, match="step"):
        env.step(np.zeros(4, dtype=np.float32))
    with pytest.raises(ResetNeeded, match="render"):
        env.render()
    with pytest.raises(ResetNeeded):  # a copy of a fresh env is a fresh env
        copy.copy(env).step(np.zeros(4, dtype=np.float32))
    env.reset(seed=0)
    env.step(np.zeros(4, dtype=np.float32))
    # Made directly (not by gym.make), stepping before reset works as it always has.
    QuadrocopterEnv().step(np.zeros(4, dtype=np.float32))


def test_copy_of_the_vector_env_is_independent():
    env = gym.make_vec(ONE, num_envs=3)
    env.reset(seed=1)
    dup = copy.copy(env)
    assert dup.batch is not env.batch
    before = env.batch.states().copy()
    dup.step(np.ones((3, 4), dtype=np.float32))
    assert np.array_equal(env.batch.states(), before)


COPIES = {"copy": copy.copy, "deepcopy": copy.deepcopy, "pickle": lambda e: pickle.loads(pickle.dumps(e))}


@needs_pygame
@pytest.mark.parametrize("how", sorted(COPIES))
def test_a_copy_keeps_the_render_trail(how):
    env = _fly(gym.make("propfail/LoseOne-v0", render_mode="rgb_array", render_size=96), 40)
    frame = env.render()
    dup = COPIES[how](env)
    assert np.array_equal(dup.render(), frame)  # the trail of the last 40 steps included
    # ... and it goes on independently: both grow the same trail
    a = _hover(env)
    env.step(a), dup.step(a)
    assert np.array_equal(dup.render(), env.render())
    trail, copied = env.unwrapped._view.trails[0], dup.unwrapped._view.trails[0]
    assert trail is not copied and np.array_equal(trail.points(), copied.points())


@needs_pygame
@pytest.mark.parametrize("how", sorted(COPIES))
def test_a_copy_of_the_vector_env_keeps_the_render_trails(how):
    env = gym.make_vec("propfail/LoseOne-v0", num_envs=3, render_mode="rgb_array", render_envs=2, render_size=64)
    env.reset(seed=2)
    for _ in range(30):
        env.step(np.tile(_hover(env), (3, 1)))
    frames = env.render()
    dup = COPIES[how](env)
    assert all(np.array_equal(a, b) for a, b in zip(dup.render(), frames))


# ---------------------------------------------------------------- the setpoint drawn


def test_the_setpoint_drawn_is_the_true_one_not_the_measured_one():
    env = QuadrocopterEnv(**NOISY)
    env.reset(seed=0)
    true = np.asarray(env.config.setpoint)
    for _ in range(5):
        env.step(_hover(env))
        np.testing.assert_array_equal(snapshots(env.batch, [0])[0].setpoint, true)
    env.batch.set_setpoint([1.0, -2.0, 7.5])
    np.testing.assert_array_equal(snapshots(env.batch, [0])[0].setpoint, [1.0, -2.0, 7.5])
    venv = QuadrocopterVectorEnv(3, **NOISY)
    venv.reset(seed=0)
    venv.batch.set_setpoint([0.5, 0.5, 9.0], 2)
    got = np.array([s.setpoint for s in snapshots(venv.batch, [0, 1, 2])])
    np.testing.assert_array_equal(got, [true, true, [0.5, 0.5, 9.0]])


def test_the_setpoints_come_from_the_cores_getter_where_it_has_one():
    env = QuadrocopterEnv(**NOISY)
    env.reset(seed=0)

    class WithGetter:  # a batch whose core has `setpoints()`: its slots are not serialised per frame
        def __init__(self, batch):
            self.states, self.observe, self.time = batch.states, batch.observe, batch.time

        def setpoints(self):
            return np.array([[1.0, 2.0, 3.0]])

        def __getstate__(self):
            raise AssertionError("not needed")

    np.testing.assert_array_equal(snapshots(WithGetter(env.batch), [0])[0].setpoint, [1.0, 2.0, 3.0])


@needs_pygame
def test_a_noisy_sensor_does_not_move_what_is_drawn():
    """Position noise changes what the policy sees, not the flight: a noisy and an ideal env flown
    open loop stay in the same true state, so their frames are the same, setpoint marker too."""
    noisy = QuadrocopterEnv(render_mode="rgb_array", render_size=128, init_pos_max=0.3, **NOISY)
    ideal = QuadrocopterEnv(render_mode="rgb_array", render_size=128, init_pos_max=0.3)
    noisy.reset(seed=5), ideal.reset(seed=5)
    a = _hover(noisy)
    for _ in range(3):
        noisy.step(a), ideal.step(a)
        assert np.array_equal(noisy.batch.states(), ideal.batch.states())
        assert np.array_equal(noisy.render(), ideal.render())


# ---------------------------------------------------------------- render after close


@needs_pygame
@pytest.mark.parametrize("mode", ["rgb_array", None])
def test_render_after_close_raises(mode):
    env = gym.make(ONE, render_mode=mode)
    env.reset(seed=0)
    env.close()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "render() called without a render_mode" warning first
        with pytest.raises(ClosedEnvironmentError):
            env.render()
    venv = gym.make_vec(ONE, num_envs=2, render_mode=mode)
    venv.reset(seed=0)
    venv.close()
    with pytest.raises(ClosedEnvironmentError):
        venv.render()


# ---------------------------------------------------------------- render_size and render_mode


@pytest.mark.parametrize("size, exc", [
    (("40", "30"), TypeError), ("64", TypeError), ((40.9, 30.9), ValueError), (40.0, ValueError), ((64.0, 64), ValueError),
    ((float("inf"), 100), ValueError), ((float("nan"), 100), ValueError), (True, TypeError), ((True, 64), TypeError),
    ((np.bool_(True), 64), TypeError), (None, TypeError), ((64, None), TypeError), (1 + 2j, TypeError), ((64,), ValueError),
    ((64, 64, 3), ValueError), (15, ValueError), (4097, ValueError), ((64, 10**100), ValueError), (np.array([[64, 64]]), TypeError),
])
def test_render_size_is_ints_only(size, exc):
    with pytest.raises(exc, match="render_size"):
        parse_size(size)
    with pytest.raises(exc, match="render_size"):
        QuadrocopterEnv(render_mode="rgb_array", render_size=size)
    with pytest.raises(exc, match="render_size"):
        QuadrocopterVectorEnv(2, render_mode="rgb_array", render_size=size)


def test_render_size_names_the_allowed_range():
    for size in ((float("inf"), 100), (40.9, 30.9), (8, 100)):
        with pytest.raises(ValueError, match=r"render_size.*\[16, 4096\]"):
            parse_size(size)
    assert parse_size((np.int64(64), np.uint16(48))) == (64, 48)
    assert parse_size(np.array([32, 16])) == (32, 16)
    assert parse_size([16, 4096]) == (16, 4096)
    assert parse_size(np.int32(100)) == (100, 100)


def test_render_size_through_gym_make_and_make_vec():
    with pytest.raises(ValueError, match="render_size"):
        gym.make(ONE, render_mode="rgb_array", render_size=(float("inf"), 100))
    with pytest.raises(TypeError, match="render_size"):
        gym.make(ONE, render_mode="rgb_array", render_size=("40", "30"))
    with pytest.raises(ValueError, match="render_size"):
        gym.make_vec(ONE, num_envs=2, render_mode="rgb_array", render_size=(40.9, 30.9))


@pytest.mark.parametrize("mode", [5, 2.5, True, ["rgb_array"], b"rgb_array", {"mode": 1}])
def test_render_mode_of_the_wrong_type_is_a_type_error_naming_it(mode):
    for make in (lambda: gym.make(ONE, render_mode=mode), lambda: gym.make_vec(ONE, num_envs=2, render_mode=mode),
                 lambda: QuadrocopterEnv(render_mode=mode), lambda: QuadrocopterVectorEnv(2, render_mode=mode)):
        with pytest.raises(TypeError, match=r"render_mode.*rgb_array.*human"):
            make()


def test_unknown_render_modes_name_the_allowed_ones():
    for make in (lambda m: gym.make(ONE, render_mode=m), lambda m: gym.make_vec(ONE, num_envs=2, render_mode=m)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # gymnasium warns before the env refuses it
            with pytest.raises(ValueError, match=r"render_mode.*rgb_array.*human.*'ansi'"):
                make("ansi")
    # the metadata is still a list of the two modes; a str mode gymnasium converts still works
    assert QuadrocopterEnv.metadata["render_modes"] == ["rgb_array", "human"]
    assert "rgb_array" in QuadrocopterEnv.metadata["render_modes"] and "ansi" not in QuadrocopterEnv.metadata["render_modes"]
    assert None not in QuadrocopterEnv.metadata["render_modes"]


@needs_pygame
def test_rgb_array_list_still_gets_gymnasiums_render_collection():
    env = gym.make(ONE, render_mode="rgb_array_list", render_size=32)
    env.reset(seed=0)
    env.step(_hover(env))
    frames = env.render()
    assert isinstance(frames, list) and len(frames) == 2 and frames[0].shape == (32, 32, 3)


# ---------------------------------------------------------------- PlanConfig


PLAN_BAD = [
    ("sigma_weight", True, TypeError), ("sigma_weight", np.bool_(True), TypeError), ("sigma_phase_s", "0.1", TypeError),
    ("sigma_rate_error", None, TypeError), ("sigma_up", 1 + 0j, TypeError), ("sigma_up", -1.0, ValueError),
    ("sigma_weight", 1e300, ValueError), ("sigma_weight", float("inf"), ValueError),
    ("generations", True, TypeError), ("generations", 2.0, TypeError), ("generations", "3", TypeError), ("generations", 10**7, ValueError),
    ("popsize", False, TypeError), ("popsize", 2**21, ValueError), ("popsize", np.float64(8), TypeError),
    ("identify_iterations", 1.0, TypeError), ("identify_iterations", -1, ValueError), ("identify_iterations", 10**4, ValueError),
    ("seed", True, TypeError), ("seed", -1, ValueError), ("seed", 2**64, ValueError), ("seed", 1.5, TypeError),
    ("horizon_s", True, TypeError), ("horizon_s", "4", TypeError), ("horizon_s", 2.9, ValueError), ("horizon_s", 10**400, ValueError),
]


@pytest.mark.parametrize("field, value, exc", PLAN_BAD, ids=[f"{f}={v!r:.12}" for f, v, _ in PLAN_BAD])
def test_every_plan_config_field_is_typed_and_ranged(field, value, exc):
    with pytest.raises(exc, match=field):
        PlanConfig(**{field: value})


def test_plan_config_takes_numpy_numbers_and_its_bounds():
    PlanConfig(generations=np.int64(0), popsize=np.int32(2), sigma_weight=np.float32(0.5), horizon_s=3, seed=2**64 - 1,
               identify_iterations=0)
    PlanConfig(popsize=planner.MAX_POPSIZE, sigma_up=1e6, horizon_s=np.float64(1e6))


def test_planned_spin_up_refuses_a_population_no_model_batch_holds():
    env = gym.make("propfail/LoseThree-v0")
    with pytest.raises(ValueError, match="popsize"):
        PlannedSpinUp.for_env(env, plan=PlanConfig(popsize=2**21))
    assert planner.MAX_POPSIZE <= planner.MAX_MODEL_ENVS


@pytest.mark.skipif(__import__("importlib").util.find_spec("cma") is None, reason="the planner needs cma")
def test_planning_more_envs_than_a_model_batch_holds_splits_them(monkeypatch):
    """With a model batch capped at 9 envs, three hover starts are identified one at a time (5
    flights each) and planned two at a time (popsize 4): the same plan as in one batch."""
    plan = PlanConfig(generations=1, popsize=4, horizon_s=3.0)

    def fly():
        venv = gym.make_vec("propfail/LoseThree-v0", num_envs=3, vectorization_mode="vector_entry_point",
                            autoreset_mode=gym.vector.AutoresetMode.DISABLED)
        policy = PlannedSpinUp.for_env(venv, plan=plan)
        obs, _ = venv.reset(seed=[3, 4, 5])
        start = np.ones(3, dtype=bool)
        acts = []
        for _ in range(14):
            a, _ = policy.predict(obs, episode_start=start)
            start[:] = False
            acts.append(a.copy())
            obs, *_ = venv.step(a)
        venv.close()
        return np.stack(acts), policy

    whole, p_whole = fly()
    sizes: list[int] = []

    class Counted(planner._Model):
        def __init__(self, config, n):
            sizes.append(n)
            super().__init__(config, n)

    monkeypatch.setattr(planner, "_Model", Counted)
    monkeypatch.setattr(planner, "MAX_MODEL_ENVS", 9)
    split, p_split = fly()
    assert sorted(sizes) == [4, 5, 5, 5, 8], sizes  # identified one by one (5), planned 2 + 1 (8, 4)
    np.testing.assert_array_equal(split, whole)
    assert sorted(p_split.plans) == sorted(p_whole.plans) == [0, 1, 2]


# ---------------------------------------------------------------- RecoveryController


@pytest.mark.parametrize("field, value", [("r_input", 1e-300), ("r_input", 1e-7), ("r_input", 5e6), ("q_axis", 1e-300),
                                          ("q_axis", 1e-9)])
def test_recovery_controller_weights_out_of_range_name_the_weight(field, value):
    env = gym.make(ONE)
    with pytest.raises(ValueError, match=rf"^{field}: .*1e\+06") as info:
        RecoveryController.for_env(env, **{field: value})
    assert "control_hz" not in str(info.value)


def test_recovery_controller_weight_bounds_are_designable():
    env = gym.make(ONE)
    for kw in ({"r_input": 1e-6}, {"r_input": 1e6}, {"q_axis": 1e-6}, {"q_axis": 1e6}, {"q_axis": 1e6, "r_input": 1e-6}):
        assert np.isfinite(RecoveryController.for_env(env, **kw).healthy_gain).all()


def test_a_design_that_fails_in_range_names_the_weights_and_the_rate():
    # each weight in range, the combination not solvable: the message names all that it depends on
    try:
        RecoveryController.for_env(gym.make(ONE), q_axis=1e-6, q_rates=0.0, q_yaw_rate=0.0)
    except ValueError as e:
        assert all(k in str(e) for k in ("q_rates", "q_axis", "r_input", "control_hz")), e
    else:
        pytest.skip("this core designs that combination")
