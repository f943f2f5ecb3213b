"""The core's exported layouts, its true observation, its submodules, and the physics written
once: each equation of the right-hand side has one Rust implementation, found by name here."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from propfail import _core
from propfail._layout import OBS, OBS_DIM, STATE, STATE_DIM

RUST = Path(__file__).resolve().parents[1] / "rust"
CORE = RUST / "propfail-core" / "src"


def numpy_true_obs(states: np.ndarray, setpoint: np.ndarray, kappa_f: float, effectiveness: np.ndarray) -> np.ndarray:
    """The formula the evaluation has always logged the truth with (numpy, before the core had
    it): the reference `_core.true_obs` must reproduce bit for bit."""
    x = np.asarray(states, dtype=np.float64)
    w, a, b, c = x[:, STATE["quat"]].T
    rot = np.stack([1 - 2 * (b * b + c * c), 2 * (a * b - w * c), 2 * (a * c + w * b),
                    2 * (a * b + w * c), 1 - 2 * (a * a + c * c), 2 * (b * c - w * a),
                    2 * (a * c - w * b), 2 * (b * c + w * a), 1 - 2 * (a * a + b * b)], axis=1)
    out = np.zeros((len(x), OBS_DIM), dtype=np.float32)
    out[:, OBS["pos"]] = x[:, STATE["pos"]] - setpoint
    out[:, OBS["vel"]] = x[:, STATE["vel"]]
    out[:, OBS["rot"]] = rot
    out[:, OBS["rates"]] = x[:, STATE["rates"]]
    out[:, OBS["thrust"]] = kappa_f * x[:, STATE["prop_speeds"]] ** 2 * effectiveness
    return out


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


# ----------------------------------------------------------------------------- layouts


def test_state_layout_tiles_the_state_vector():
    names = [row[0] for row in _core.STATE_LAYOUT]
    assert names == ["pos", "vel", "quat", "rates", "prop_speeds"]
    assert [(a, b) for _, a, b, _, _ in _core.STATE_LAYOUT] == [(0, 3), (3, 6), (6, 10), (10, 13), (13, 17)]
    assert all(isinstance(u, str) and u and isinstance(d, str) and d for _, _, _, u, d in _core.STATE_LAYOUT)
    assert _core.STATE_DIM == 17
    env = _core.BatchEnv(_core.EnvConfig(), 2, 0)
    env.reset(seed=0)
    assert env.states().shape == (2, _core.STATE_DIM)
    # The layout's blocks are what the env holds: a level hover at the start height.
    x = env.states()[0]
    sl = {n: slice(a, b) for n, a, b, _, _ in _core.STATE_LAYOUT}
    assert x[sl["pos"]][2] == env.config.start_height
    assert np.allclose(x[sl["quat"]], [1.0, 0.0, 0.0, 0.0]) and np.all(x[sl["rates"]] == 0.0)
    assert np.all(x[sl["prop_speeds"]] * [-1, 1, -1, 1] > 0)  # 1 and 3 spin negative


def test_layouts_are_the_same_objects_in_the_env_submodule():
    assert _core.env.STATE_LAYOUT == _core.STATE_LAYOUT
    assert _core.env.OBS_LAYOUT == _core.OBS_LAYOUT
    assert _core.env.OBS_DIM == _core.OBS_DIM == 26


# ----------------------------------------------------------------------------- true observation


def random_states(rng: np.random.Generator, n: int) -> np.ndarray:
    x = np.empty((n, STATE_DIM))
    x[:, STATE["pos"]] = rng.normal(size=(n, 3)) * 30.0
    x[:, STATE["vel"]] = rng.normal(size=(n, 3)) * 5.0
    q = rng.normal(size=(n, 4))
    x[:, STATE["quat"]] = q / np.linalg.norm(q, axis=1, keepdims=True)
    x[:, STATE["rates"]] = rng.normal(size=(n, 3)) * 20.0
    x[:, STATE["prop_speeds"]] = rng.uniform(-1200.0, 1200.0, (n, 4))
    # Not only unit quaternions, exact zeros, signed zeros, huge and tiny values.
    x[: n // 8, STATE["quat"]] *= rng.uniform(0.5, 2.0, (n // 8, 1))
    x[n // 8: n // 4, STATE["prop_speeds"]] = 0.0
    x[n // 4: n // 4 + 5, STATE["quat"].start + 1] = -0.0
    if n >= 8:
        x[-3:] *= np.array([1e30, 1e-30, 1e200])[:, None]
    return x


def test_true_obs_matches_the_numpy_formula_bit_for_bit_on_random_states():
    rng = np.random.default_rng(27)
    for n in (1, 7, 500):
        x = random_states(rng, n)
        eff = rng.uniform(0.0, 1.0, (n, 4))
        eff[: n // 3] = 1.0
        for setpoint in (np.array([0.0, 0.0, 10.0]), rng.normal(size=(n, 3)) * 100.0):
            for kappa_f in (6.41e-6, 1.0 / 3.0, 7e-6):
                with np.errstate(over="ignore", invalid="ignore"):
                    want = numpy_true_obs(x, setpoint, kappa_f, eff)
                got = _core.true_obs(x, setpoint, kappa_f, eff)
                assert same_bits(got, want), (n, kappa_f, np.argwhere(got != want)[:5])


def test_true_obs_matches_the_numpy_formula_on_simulated_states():
    cfg = _core.EnvConfig(lost=(), failures=[{"time": 0.05, "propeller": 2, "effectiveness": 0.5},
                                             {"time": 0.2, "propeller": 4, "effectiveness": 0.0}],
                          init_tilt_max=0.3, init_rate_max=2.0, init_vel_max=1.0, random_yaw=True,
                          kappa_f_scale=(0.9, 1.1), start_height=50.0, bounds=(60.0, 60.0, 60.0))
    env = _core.BatchEnv(cfg, 16, 3)
    env.reset(seed=3)
    rng = np.random.default_rng(3)
    setpoint, kappa_f = np.array(cfg.setpoint), float(cfg.vehicle.kappa_f)
    checked = 0
    for _ in range(80):
        env.step(rng.uniform(-1, 1, (16, 4)).astype(np.float32))
        x, eff = env.states(), env.truth()[0]
        assert same_bits(_core.true_obs(x, setpoint, kappa_f, eff), numpy_true_obs(x, setpoint, kappa_f, eff))
        checked += 1
    assert checked == 80 and (env.truth()[0] < 1.0).any()


def test_true_obs_is_the_env_observation_of_an_ideal_sensor():
    cfg = _core.EnvConfig(lost=(4,), init_tilt_max=0.2, init_rate_max=1.0)
    env = _core.BatchEnv(cfg, 4, 1)
    obs = env.reset(seed=1)
    t = _core.true_obs(env.states(), np.array(cfg.setpoint), cfg.vehicle.kappa_f, env.truth()[0])
    layout = {n: slice(a, b) for n, a, b, _, _ in _core.OBS_LAYOUT}
    for name in ("pos", "vel", "rot", "rates"):
        np.testing.assert_array_equal(t[:, layout[name]], obs[:, layout[name]], err_msg=name)
    np.testing.assert_allclose(t[:, layout["thrust"]], obs[:, layout["thrust"]], rtol=1e-6)
    assert (t[:, layout["lost"]] == 0).all()


def test_true_obs_broadcasts_and_rejects_bad_shapes():
    x = random_states(np.random.default_rng(0), 3)
    a = _core.true_obs(x, np.zeros(3), 6.41e-6, np.ones(4))
    b = _core.true_obs(x, np.zeros((3, 3)), 6.41e-6, np.ones((3, 4)))
    assert a.dtype == np.float32 and a.shape == (3, 26) and same_bits(a, b)
    assert _core.true_obs(np.zeros((0, 17)), np.zeros(3), 1.0, np.ones(4)).shape == (0, 26)
    with pytest.raises(ValueError, match="states"):
        _core.true_obs(x[:, :16], np.zeros(3), 1.0, np.ones(4))
    with pytest.raises(ValueError, match="setpoint"):
        _core.true_obs(x, np.zeros(2), 1.0, np.ones(4))
    with pytest.raises(ValueError, match="effectiveness"):
        _core.true_obs(x, np.zeros(3), 1.0, np.ones((2, 4)))
    with pytest.raises(TypeError, match="kappa_f"):
        _core.true_obs(x, np.zeros(3), "1", np.ones(4))


# ----------------------------------------------------------------------------- submodules


def test_submodules_import_and_hold_their_parts():
    from propfail._core.analysis import PAPER_RHO, PeriodicSolution, paper_design, periodic_solution
    from propfail._core.control import LqrController
    from propfail._core.env import STATE_LAYOUT, BatchEnv, EnvConfig, derivative, true_obs

    import propfail._core.analysis as an_core
    from propfail import analysis as an

    assert an_core.__name__ == "propfail._core.analysis" and periodic_solution.__module__ == "propfail._core.analysis"
    assert an.periodic_solution is periodic_solution and an.PeriodicSolution is PeriodicSolution
    assert an.paper_design is paper_design and an.PAPER_RHO == PAPER_RHO == 0.5
    assert (BatchEnv, EnvConfig, LqrController, true_obs, derivative) == (
        _core.BatchEnv, _core.EnvConfig, _core.LqrController, _core.true_obs, _core.derivative)
    assert STATE_LAYOUT is _core.env.STATE_LAYOUT
    # The flat analysis_* functions are gone: the analysis lives in its submodule.
    assert not [n for n in dir(_core) if n.startswith("analysis_")]
    # Every public name of propfail.analysis is the core's, and documented.
    for name in an.__all__:
        obj = getattr(an, name)
        assert obj is getattr(an_core, name)
        if callable(obj) and not isinstance(obj, type):
            assert obj.__doc__ and len(obj.__doc__) > 30, name


def test_analysis_checks_its_arguments_in_the_core():
    from propfail import analysis as an

    with pytest.raises(ValueError, match=r"^A: expected a square \(n, n\) array, got shape \(2, 3\)$"):
        an.controllability_matrix(np.zeros((2, 3)), np.ones((2, 1)))
    with pytest.raises(TypeError, match=r"^A: expected a real array, got a complex one"):
        an.solve_care(np.eye(2) * 1j, np.ones((2, 1)), np.eye(2), np.eye(1))
    with pytest.raises(ValueError, match=r"^Q: expected a shape \(2, 2\) array, got shape \(4,\)$"):
        an.lqr(np.eye(2), np.ones((2, 1)), np.ones(4), np.eye(1))
    with pytest.raises(TypeError, match=r"^exact: expected a bool, got NoneType$"):
        an.paper_design(_core.Vehicle.paper(), (4,), exact=None)
    # Floats in messages read as Python writes them.
    for dt in (-1.0, 0.0, float("nan"), float("-inf"), -1e-05, -1e16, -5e-324, -123.25):
        with pytest.raises(ValueError) as e:
            an.discretize(np.eye(2), np.ones((2, 1)), dt)
        assert str(e.value) == f"dt: must be finite and > 0 s, got {dt!r}"


# ----------------------------------------------------------------------------- the physics once


def rust_sources() -> dict[str, str]:
    """Every Rust source of the core and the bindings, comments stripped."""
    out = {}
    for p in sorted(RUST.rglob("*.rs")):
        text = p.read_text()
        out[str(p.relative_to(RUST))] = "\n".join(line.split("//")[0] for line in text.splitlines())
    return out


def defined_in(sources: dict[str, str], fn: str) -> list[str]:
    return [f for f, s in sources.items() if re.search(rf"\bfn {fn}\b", s)]


def called_in(sources: dict[str, str], pattern: str) -> list[str]:
    return [f for f, s in sources.items() if re.search(pattern, s)]


# Each equation, the one function that implements it (rust/propfail-core/src/kernel.rs, generic
# over the lane type), and who calls it.
EQUATIONS = {
    "thrust (10)": "thrust",
    "thrusts with gains": "thrusts",
    "thrust factor at high rates": "thrust_factor",
    "first-order motors": "motor_accel",
    "rotation matrix": "rotation_matrix",
    "translation (1)": "translational_accel",
    "body torque (8), (9), (11)": "body_torque",
    "angular momentum (7)": "angular_momentum",
    "rigid body (4)": "rotational_accel",
    "attitude kinematics": "quaternion_rate",
    "quaternion renormalisation": "normalized",
}


@pytest.mark.parametrize("equation", list(EQUATIONS))
def test_each_equation_has_one_implementation(equation):
    src = rust_sources()
    fn = EQUATIONS[equation]
    defs = [f for f in defined_in(src, fn) if re.search(rf"pub fn {fn}<L: Lane>", src[f])]
    assert defs == ["propfail-core/src/kernel.rs"], (equation, defs)


def test_the_lane_kernel_the_scalar_path_and_the_analysis_share_the_right_hand_side():
    src = rust_sources()
    kernel = src["propfail-core/src/kernel.rs"]
    body = kernel[kernel.index("pub fn derivative<L: Lane>"):kernel.index("pub fn rk4<L: Lane>")]
    for fn in ("motor_accel", "thrusts", "thrust_factor", "rotation_matrix", "translational_accel", "body_torque",
               "rotational_accel", "quaternion_rate"):
        assert re.search(rf"\b{fn}\(", body), fn
    # The scalar path is the kernel on one lane; the analysis linearises Model::omega_dot, which
    # is the kernel's rigid body with its thrusts and torque.
    dyn = src["propfail-core/src/dynamics.rs"]
    omega_dot = dyn[dyn.index("pub fn omega_dot"):dyn.index("pub fn variant")]
    for fn in ("thrusts", "thrust_factor", "body_torque", "rotational_accel"):
        assert f"kernel::{fn}(" in omega_dot, fn
    assert "kernel::derivative(" in dyn and "kernel::rk4(" in src["propfail-core/src/integrator.rs"]
    assert "kernel::normalized(" in src["propfail-core/src/integrator.rs"]
    assert "model.omega_dot(" in src["propfail-core/src/analysis/linear.rs"]


def test_no_second_copy_of_an_equation_outside_the_kernel():
    """Outside kernel.rs no equation of the right-hand side is spelled out again. (The periodic
    solution's Newton system, analysis/periodic.rs, is the steady state of (4) as residuals scaled
    by their terms, in the solver's unknowns and with its own Jacobian: a different object, and
    its rounding fixes every controller gain designed on it.)"""
    src = rust_sources()
    others = {f: s for f, s in src.items() if f != "propfail-core/src/kernel.rs"}
    patterns = {
        # tau - omega x H and H itself
        "the gyroscopic cross product": r"omega\.cross\(&h\)|\bq \* h\[2\] - r \* h\[1\]",
        "the angular momentum": r"inertia_total\.component_mul",
        "the quaternion norm": r"x\[QUAT\] \* x\[QUAT\]|q\[0\] \* q\[0\] \+ q\[1\] \* q\[1\]",
        "the rotation matrix": r"1\.0 - 2\.0 \* \(",
        "the attitude kinematics": r"qw \* p \+ qy \* r",
        "the motors": r"\* c\.inv_sigma|/ self\.vehicle\.sigma_mot",
        "the thrust": r"kappa_f \* \w+(\[[^\]]*\])? \* \w+",
        "the reaction torque": r"kappa_tau \* \(f\[0\] - f\[1\] \+ f\[2\] - f\[3\]\)",
    }
    for what, pattern in patterns.items():
        hits = called_in(others, pattern)
        assert not hits, f"{what} is written again in {hits}"
