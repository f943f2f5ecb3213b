//! Direct access to the right-hand side and the RK4 step, for tests and reference checks.

use crate::vehicle::PyVehicle;
use numpy::{IntoPyArray, PyArray1};
use propfail_core::dynamics::{Aero, Model, RigidBody, State};
use propfail_core::env::Named;
use propfail_core::integrator::rk4_step;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// `rigid_body` from its Python name ('paper' or 'exact').
pub fn parse_rigid_body(name: &str) -> PyResult<RigidBody> {
    RigidBody::from_name(name).map_err(crate::errors::param)
}

fn model(vehicle: &PyVehicle, rigid_body: &str, linear_drag: f64, rotational_damping: f64) -> PyResult<Model> {
    let rb = parse_rigid_body(rigid_body)?;
    Ok(Model::new(vehicle.inner.clone(), Aero { linear_drag, rotational_damping }, rb))
}

fn state(x: Vec<f64>) -> PyResult<State> {
    if x.len() != 17 {
        return Err(PyValueError::new_err(format!("state: expected 17 values, got {}", x.len())));
    }
    Ok(State::from_column_slice(&x))
}

/// d(state)/dt for signed speed commands `speed_cmd` (rad/s). State layout as `BatchEnv.states`.
#[pyfunction]
#[pyo3(signature = (vehicle, state17, speed_cmd, rigid_body="paper", linear_drag=0.0, rotational_damping=0.0))]
pub fn derivative<'py>(
    py: Python<'py>,
    vehicle: PyVehicle,
    state17: Vec<f64>,
    speed_cmd: [f64; 4],
    rigid_body: &str,
    linear_drag: f64,
    rotational_damping: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let m = model(&vehicle, rigid_body, linear_drag, rotational_damping)?;
    Ok(m.derivative(&state(state17)?, &speed_cmd).as_slice().to_vec().into_pyarray(py))
}

/// One RK4 step of `dt` seconds (quaternion renormalised).
#[pyfunction]
#[pyo3(signature = (vehicle, state17, speed_cmd, dt, rigid_body="paper", linear_drag=0.0, rotational_damping=0.0))]
#[allow(clippy::too_many_arguments)]
pub fn rk4<'py>(
    py: Python<'py>,
    vehicle: PyVehicle,
    state17: Vec<f64>,
    speed_cmd: [f64; 4],
    dt: f64,
    rigid_body: &str,
    linear_drag: f64,
    rotational_damping: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(PyValueError::new_err(format!("dt: must be finite and > 0 s, got {dt}")));
    }
    let m = model(&vehicle, rigid_body, linear_drag, rotational_damping)?;
    Ok(rk4_step(&m, &state(state17)?, &speed_cmd, dt).as_slice().to_vec().into_pyarray(py))
}
