//! Direct access to the right-hand side and the RK4 step, for tests and reference checks.

use crate::convert;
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

/// Strict extractors of the keyword arguments, each naming its argument.
fn rigid_body_arg(obj: &Bound<'_, PyAny>) -> PyResult<String> {
    convert::text("rigid_body", obj)
}

fn linear_drag_arg(obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    convert::number("linear_drag", obj)
}

fn rotational_damping_arg(obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    convert::number("rotational_damping", obj)
}

/// The model of the arguments (the error names the argument).
fn model(vehicle: &PyVehicle, rigid_body: &str, linear_drag: f64, rotational_damping: f64) -> PyResult<Model> {
    let rb = RigidBody::from_name(rigid_body).map_err(crate::errors::param)?;
    let aero = Aero { linear_drag, rotational_damping };
    for (name, v) in [("linear_drag", linear_drag), ("rotational_damping", rotational_damping)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(PyValueError::new_err(format!("{name}: must be finite and >= 0, got {v}")));
        }
    }
    Ok(Model::new(vehicle.inner.clone(), aero, rb))
}

fn state(x: &Bound<'_, PyAny>) -> PyResult<State> {
    let x: [f64; 17] = convert::array("state17", x)?;
    if !x.iter().all(|v| v.is_finite()) {
        return Err(PyValueError::new_err("state17: must be finite"));
    }
    Ok(State::from_column_slice(&x))
}

fn speeds(cmd: &Bound<'_, PyAny>) -> PyResult<[f64; 4]> {
    let c: [f64; 4] = convert::array("speed_cmd", cmd)?;
    if !c.iter().all(|v| v.is_finite()) {
        return Err(PyValueError::new_err("speed_cmd: must be finite"));
    }
    Ok(c)
}

fn vehicle_arg(v: &Bound<'_, PyAny>) -> PyResult<PyVehicle> {
    v.extract::<PyVehicle>().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err(format!("vehicle: expected a propfail.Vehicle, got {}", v.get_type()))
    })
}

/// A result that overflowed (a huge dt or state) is an error, not silent infinities.
fn finite_result<'py>(py: Python<'py>, what: &str, x: State) -> PyResult<Bound<'py, PyArray1<f64>>> {
    if !x.iter().all(|v| v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{what}: overflows for these inputs (reduce dt or the state's scale)"
        )));
    }
    Ok(x.as_slice().to_vec().into_pyarray(py))
}

/// d(state)/dt for signed speed commands `speed_cmd` (rad/s). State layout as `BatchEnv.states`.
#[pyfunction]
#[pyo3(signature = (vehicle, state17, speed_cmd, rigid_body=String::from("paper"), linear_drag=0.0, rotational_damping=0.0))]
pub fn derivative<'py>(
    py: Python<'py>,
    vehicle: &Bound<'py, PyAny>,
    state17: &Bound<'py, PyAny>,
    speed_cmd: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = rigid_body_arg)] rigid_body: String,
    #[pyo3(from_py_with = linear_drag_arg)] linear_drag: f64,
    #[pyo3(from_py_with = rotational_damping_arg)] rotational_damping: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let vehicle = vehicle_arg(vehicle)?;
    let m = model(&vehicle, &rigid_body, linear_drag, rotational_damping)?;
    let (x, cmd) = (state(state17)?, speeds(speed_cmd)?);
    crate::errors::guard(|| finite_result(py, "derivative", m.derivative(&x, &cmd)))
}

/// One RK4 step of `dt` seconds (quaternion renormalised).
#[pyfunction]
#[pyo3(signature = (vehicle, state17, speed_cmd, dt, rigid_body=String::from("paper"), linear_drag=0.0, rotational_damping=0.0))]
#[allow(clippy::too_many_arguments)]
pub fn rk4<'py>(
    py: Python<'py>,
    vehicle: &Bound<'py, PyAny>,
    state17: &Bound<'py, PyAny>,
    speed_cmd: &Bound<'py, PyAny>,
    dt: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = rigid_body_arg)] rigid_body: String,
    #[pyo3(from_py_with = linear_drag_arg)] linear_drag: f64,
    #[pyo3(from_py_with = rotational_damping_arg)] rotational_damping: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let dt = convert::number("dt", dt)?;
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(PyValueError::new_err(format!("dt: must be finite and > 0 s, got {dt}")));
    }
    let vehicle = vehicle_arg(vehicle)?;
    let m = model(&vehicle, &rigid_body, linear_drag, rotational_damping)?;
    let (x, cmd) = (state(state17)?, speeds(speed_cmd)?);
    crate::errors::guard(|| finite_result(py, "rk4", rk4_step(&m, &x, &cmd, dt)))
}
