"""The spin-up's optimal control: the reduced model is the simulator's, the solver improves the
known 64.9 m trajectory, and its commands fly in the env to the loss it claims."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("casadi")

import propfail  # noqa: E402
from propfail import STATE  # noqa: E402
from propfail.training import optimal_control as oc  # noqa: E402

KNOWN = Path(__file__).resolve().parents[1] / "data" / "spinup-best-nominal.npz"
NOMINAL = propfail.Vehicle.paper(f_max=7.6)


def _env_reduced_state(x: np.ndarray, z0: float) -> np.ndarray:
    w, a, b, c = x[STATE["quat"]]
    up_body = np.array([2 * (a * c - w * b), 2 * (b * c + w * a), 1 - 2 * (a * a + b * b)])  # R's third row
    return np.concatenate([[x[STATE["pos"]][2] - z0, x[STATE["vel"]][2]], up_body, x[STATE["rates"]],
                           [-x[STATE["prop_speeds"]][0]]])


@pytest.mark.parametrize("vehicle", [NOMINAL, NOMINAL.replace(mass=0.55, inertia_total=[0.0034, 0.0034, 0.0050],
                                                                sigma_mot=0.018)])
def test_the_reduced_model_steps_as_the_env(vehicle):
    rng = np.random.default_rng(3)
    # float32 actions: the env reads its actions in float32
    actions = rng.uniform(-1.0, 1.0, 25).astype(np.float32)
    pb = oc.SpinUpProblem(vehicle)
    model = oc.simulate(pb, actions.astype(np.float64))
    venv = oc.make_env(vehicle)
    venv.reset(seed=0)
    z0 = float(venv.batch.states()[0, STATE["pos"]][2])
    np.testing.assert_allclose(_env_reduced_state(venv.batch.states()[0], z0), model[0], atol=1e-9)
    for k, a in enumerate(actions):
        act = np.full((1, 4), -1.0, dtype=np.float32)
        act[0, 0] = a
        venv.step(act)
        env = _env_reduced_state(venv.batch.states()[0], z0)
        scale = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 100.0, 100.0, 100.0, 1000.0])
        # The env turns a quaternion, the model the up direction: their RK4 errors differ (~1e-8).
        np.testing.assert_allclose(env / scale, model[k + 1] / scale, atol=1e-7, err_msg=f"step {k}")
    venv.close()


def test_the_optimum_beats_the_known_trajectory_and_flies_in_the_env():
    known = np.load(KNOWN)
    pb = oc.SpinUpProblem(NOMINAL)
    sol = oc.solve(pb, known["action1"].astype(np.float64))
    assert sol.success, sol.status
    assert sol.loss_m < float(known["loss_m"]) - 0.3  # 64.25 m against 64.90 m
    flown = oc.fly_commands(NOMINAL, sol.actions.astype(np.float32))
    assert flown["held"] and not flown["terminated"]
    assert abs(flown["loss_m"] - sol.loss_m) < 0.5
    # The terminal set holds at the horizon on the solver's own trajectory.
    f_star, omega_star, n_star = pb.equilibrium()
    xT = sol.states[-1]
    assert np.linalg.norm(xT[5:8] - omega_star) <= pb.rate_tol + 1e-6
    assert xT[2:5] @ n_star >= pb.up_tol - 1e-6 and xT[1] >= pb.vz_min - 1e-6
    assert sol.loss_m == pytest.approx(-sol.states[1:, oc.REDUCED["z"]].min(), abs=1e-6)


@pytest.mark.parametrize("field, value", [("horizon_s", 0.0), ("rate_tol", -1.0), ("up_tol", 1.5),
                                          ("control_dt", 0.0105), ("vz_min", float("nan"))])
def test_bad_problems_name_their_field(field, value):
    with pytest.raises(ValueError, match=field):
        oc.SpinUpProblem(NOMINAL, **{field: value})
