//! `propfail.Vehicle`: the core `Vehicle`, immutable, with the same field names. Every default
//! is the core's paper preset; overrides are converted strictly and validated by the core.

use crate::convert;
use crate::errors;
use propfail_core::{Vehicle, VEHICLE_FIELDS, VEHICLE_PRESETS};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

#[pyclass(name = "Vehicle", module = "propfail._core", frozen, eq, from_py_object)]
#[derive(Clone, PartialEq)]
pub struct PyVehicle {
    pub inner: Vehicle,
}

/// Sets the parameter `name` of `v` from a Python value.
fn set(v: &mut Vehicle, name: &str, obj: &Bound<'_, PyAny>) -> PyResult<()> {
    match name {
        "mass" => v.mass = convert::number(name, obj)?,
        "arm_length" => v.arm_length = convert::number(name, obj)?,
        "inertia_total" => v.inertia_total = convert::array(name, obj)?,
        "prop_inertia" => v.prop_inertia = convert::array(name, obj)?,
        "kappa_f" => v.kappa_f = convert::number(name, obj)?,
        "kappa_tau" => v.kappa_tau = convert::number(name, obj)?,
        "gamma" => v.gamma = convert::number(name, obj)?,
        "f_min" => v.f_min = convert::number(name, obj)?,
        "f_max" => v.f_max = convert::number(name, obj)?,
        "sigma_mot" => v.sigma_mot = convert::number(name, obj)?,
        "gravity" => v.gravity = convert::number(name, obj)?,
        other => {
            return Err(PyValueError::new_err(format!(
                "vehicle: unknown parameter {other:?}; known: {}",
                VEHICLE_FIELDS.join(", ")
            )))
        }
    }
    Ok(())
}

/// `base` with the parameters in `overrides` changed, validated.
pub fn with_overrides(base: &Vehicle, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Vehicle> {
    let mut v = base.clone();
    if let Some(d) = overrides {
        for (k, val) in d.iter() {
            set(&mut v, &convert::text("vehicle parameter name", &k)?, &val)?;
        }
    }
    v.validate().map_err(errors::param)?;
    Ok(v)
}

/// The vehicle of an airframe file: read and checked by `propfail._airframe` (YAML, units and
/// sources; docs/airframe.md), which builds the `Vehicle`.
fn from_file(py: Python<'_>, path: &str) -> PyResult<Vehicle> {
    let v = py.import("propfail._airframe")?.call_method1("load_vehicle", (path,))?;
    Ok(v.cast::<PyVehicle>()?.get().inner.clone())
}

/// A vehicle from an env's `vehicle` keyword: a preset name, an airframe file (`*.yml`), a dict
/// of parameters (over the paper's) or a `Vehicle`.
pub fn from_arg(obj: &Bound<'_, PyAny>) -> PyResult<Vehicle> {
    if let Ok(v) = obj.cast::<PyVehicle>() {
        return Ok(v.get().inner.clone());
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        return with_overrides(&Vehicle::paper(), Some(d));
    }
    if let Ok(name) = convert::text("vehicle", obj) {
        if name.ends_with(".yml") || name.ends_with(".yaml") {
            return from_file(obj.py(), &name);
        }
        return Vehicle::preset(&name).map_err(errors::param);
    }
    Err(PyTypeError::new_err(format!(
        "vehicle: expected a preset name, a dict or a Vehicle, got {}",
        obj.get_type().name()?
    )))
}

#[pymethods]
impl PyVehicle {
    /// Any vehicle; every parameter defaults to the paper's Hummingbird (Section V-A).
    /// Units: mass kg, arm_length m, inertia_total (I_xx^T, I_yy^T, I_zz^T) kg m^2,
    /// prop_inertia (I_xx^P, I_zz^P) kg m^2, kappa_f N s^2/rad^2, kappa_tau m, gamma N m s/rad,
    /// f_min/f_max N, sigma_mot s, gravity m/s^2. Raises ValueError naming a nonphysical field.
    #[new]
    #[pyo3(signature = (**params))]
    fn new(params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(PyVehicle { inner: with_overrides(&Vehicle::paper(), params)? })
    }

    /// The paper's Hummingbird (Section V-A); keyword overrides such as `f_max=7.6`.
    #[staticmethod]
    #[pyo3(signature = (**overrides))]
    fn paper(overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Self::new(overrides)
    }

    /// The vehicle of an airframe file (YAML with units and sources, docs/airframe.md), or of a
    /// preset airframe's name (`propfail.AIRFRAMES`).
    #[staticmethod]
    fn from_file(py: Python<'_>, path: &Bound<'_, PyAny>) -> PyResult<Self> {
        let v = py.import("propfail._airframe")?.call_method1("load_vehicle", (path,))?;
        Ok(PyVehicle { inner: v.cast::<PyVehicle>()?.get().inner.clone() })
    }

    /// A named preset (`Vehicle.PRESETS`).
    #[staticmethod]
    fn preset(name: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(PyVehicle { inner: Vehicle::preset(&convert::text("name", name)?).map_err(errors::param)? })
    }

    /// A copy with some parameters changed (validated).
    #[pyo3(signature = (**overrides))]
    fn replace(&self, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(PyVehicle { inner: with_overrides(&self.inner, overrides)? })
    }

    /// Parameter names, in the constructor's order.
    #[classattr]
    #[allow(non_snake_case)]
    fn FIELDS() -> Vec<&'static str> {
        VEHICLE_FIELDS.to_vec()
    }

    /// Names accepted by `Vehicle.preset` and by the envs' `vehicle` keyword.
    #[classattr]
    #[allow(non_snake_case)]
    fn PRESETS() -> Vec<&'static str> {
        VEHICLE_PRESETS.to_vec()
    }

    #[getter]
    fn mass(&self) -> f64 {
        self.inner.mass
    }
    #[getter]
    fn arm_length(&self) -> f64 {
        self.inner.arm_length
    }
    #[getter]
    fn inertia_total(&self) -> (f64, f64, f64) {
        let i = self.inner.inertia_total;
        (i[0], i[1], i[2])
    }
    #[getter]
    fn prop_inertia(&self) -> (f64, f64) {
        let i = self.inner.prop_inertia;
        (i[0], i[1])
    }
    #[getter]
    fn kappa_f(&self) -> f64 {
        self.inner.kappa_f
    }
    #[getter]
    fn kappa_tau(&self) -> f64 {
        self.inner.kappa_tau
    }
    #[getter]
    fn gamma(&self) -> f64 {
        self.inner.gamma
    }
    #[getter]
    fn f_min(&self) -> f64 {
        self.inner.f_min
    }
    #[getter]
    fn f_max(&self) -> f64 {
        self.inner.f_max
    }
    #[getter]
    fn sigma_mot(&self) -> f64 {
        self.inner.sigma_mot
    }
    #[getter]
    fn gravity(&self) -> f64 {
        self.inner.gravity
    }
    /// Body inertia I^B = I^T - 4 I^P (kg m^2).
    #[getter]
    fn inertia_body(&self) -> (f64, f64, f64) {
        let i = self.inner.inertia_body();
        (i[0], i[1], i[2])
    }
    /// Weight m ||g|| (N).
    #[getter]
    fn weight(&self) -> f64 {
        self.inner.weight()
    }

    /// Parameters as a dict (the constructor's keyword arguments).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let v = &self.inner;
        d.set_item("mass", v.mass)?;
        d.set_item("arm_length", v.arm_length)?;
        d.set_item("inertia_total", self.inertia_total())?;
        d.set_item("prop_inertia", self.prop_inertia())?;
        d.set_item("kappa_f", v.kappa_f)?;
        d.set_item("kappa_tau", v.kappa_tau)?;
        d.set_item("gamma", v.gamma)?;
        d.set_item("f_min", v.f_min)?;
        d.set_item("f_max", v.f_max)?;
        d.set_item("sigma_mot", v.sigma_mot)?;
        d.set_item("gravity", v.gravity)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let v = &self.inner;
        format!(
            "Vehicle(mass={}, arm_length={}, inertia_total={:?}, prop_inertia={:?}, kappa_f={}, kappa_tau={}, \
             gamma={}, f_min={}, f_max={}, sigma_mot={}, gravity={})",
            v.mass,
            v.arm_length,
            v.inertia_total,
            v.prop_inertia,
            v.kappa_f,
            v.kappa_tau,
            v.gamma,
            v.f_min,
            v.f_max,
            v.sigma_mot,
            v.gravity
        )
    }

    /// Pickling and copying rebuild through the keyword constructor.
    fn __getnewargs_ex__<'py>(&self, py: Python<'py>) -> PyResult<((), Bound<'py, PyDict>)> {
        Ok(((), self.to_dict(py)?))
    }
}
