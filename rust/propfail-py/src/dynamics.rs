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

/// The model of the keyword arguments, converted strictly (the error names the argument).
fn model(
    vehicle: &PyVehicle,
    rigid_body: &Bound<'_, PyAny>,
    linear_drag: &Bound<'_, PyAny>,
    rotational_damping: &Bound<'_, PyAny>,
) -> PyResult<Model> {
    let rb = convert::named::<RigidBody>(rigid_body)?;
    let aero = Aero {
        linear_drag: convert::number("linear_drag", linear_drag)?,
        rotational_damping: convert::number("rotational_damping", rotational_damping)?,
    };
    if !(aero.linear_drag.is_finite()
        && aero.linear_drag >= 0.0
        && aero.rotational_damping.is_finite()
        && aero.rotational_damping >= 0.0)
    {
        return Err(PyValueError::new_err("linear_drag, rotational_damping: must be finite and >= 0"));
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
#[pyo3(signature = (vehicle, state17, speed_cmd, rigid_body=None, linear_drag=None, rotational_damping=None))]
pub fn derivative<'py>(
    py: Python<'py>,
    vehicle: &Bound<'py, PyAny>,
    state17: &Bound<'py, PyAny>,
    speed_cmd: &Bound<'py, PyAny>,
    rigid_body: Option<&Bound<'py, PyAny>>,
    linear_drag: Option<&Bound<'py, PyAny>>,
    rotational_damping: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let vehicle = vehicle_arg(vehicle)?;
    let (rb, ld, rd) = defaults(py, rigid_body, linear_drag, rotational_damping);
    let m = model(&vehicle, &rb, &ld, &rd)?;
    let (x, cmd) = (state(state17)?, speeds(speed_cmd)?);
    crate::errors::guard(|| finite_result(py, "derivative", m.derivative(&x, &cmd)))
}

/// One RK4 step of `dt` seconds (quaternion renormalised).
#[pyfunction]
#[pyo3(signature = (vehicle, state17, speed_cmd, dt, rigid_body=None, linear_drag=None, rotational_damping=None))]
#[allow(clippy::too_many_arguments)]
pub fn rk4<'py>(
    py: Python<'py>,
    vehicle: &Bound<'py, PyAny>,
    state17: &Bound<'py, PyAny>,
    speed_cmd: &Bound<'py, PyAny>,
    dt: &Bound<'py, PyAny>,
    rigid_body: Option<&Bound<'py, PyAny>>,
    linear_drag: Option<&Bound<'py, PyAny>>,
    rotational_damping: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let dt = convert::number("dt", dt)?;
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(PyValueError::new_err(format!("dt: must be finite and > 0 s, got {dt}")));
    }
    let vehicle = vehicle_arg(vehicle)?;
    let (rb, ld, rd) = defaults(py, rigid_body, linear_drag, rotational_damping);
    let m = model(&vehicle, &rb, &ld, &rd)?;
    let (x, cmd) = (state(state17)?, speeds(speed_cmd)?);
    crate::errors::guard(|| finite_result(py, "rk4", rk4_step(&m, &x, &cmd, dt)))
}

/// The keyword defaults: the paper's rigid body, no drag.
fn defaults<'py>(
    py: Python<'py>,
    rigid_body: Option<&Bound<'py, PyAny>>,
    linear_drag: Option<&Bound<'py, PyAny>>,
    rotational_damping: Option<&Bound<'py, PyAny>>,
) -> (Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>) {
    let or = |v: Option<&Bound<'py, PyAny>>, d: Bound<'py, PyAny>| v.filter(|x| !x.is_none()).cloned().unwrap_or(d);
    let zero = || 0.0f64.into_pyobject(py).expect("a float").into_any();
    (
        or(rigid_body, pyo3::types::PyString::new(py, "paper").into_any()),
        or(linear_drag, zero()),
        or(rotational_damping, zero()),
    )
}
