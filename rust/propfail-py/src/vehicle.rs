//! `propfail.Vehicle`: the core `Vehicle`, immutable, with the same field names.

use crate::errors;
use propfail_core::Vehicle;
use pyo3::prelude::*;
use pyo3::types::PyDict;

#[pyclass(name = "Vehicle", module = "propfail._core", frozen, eq, from_py_object)]
#[derive(Clone, PartialEq)]
pub struct PyVehicle {
    pub inner: Vehicle,
}

fn pair(v: Vec<f64>, field: &str, n: usize) -> PyResult<Vec<f64>> {
    if v.len() != n {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "{field}: expected {n} values, got {}",
            v.len()
        )));
    }
    Ok(v)
}

#[pymethods]
impl PyVehicle {
    /// Any vehicle; every parameter defaults to the paper's Hummingbird (Section V-A).
    /// Units: mass kg, arm_length m, inertia_total (I_xx^T, I_yy^T, I_zz^T) kg m^2,
    /// prop_inertia (I_xx^P, I_zz^P) kg m^2, kappa_f N s^2/rad^2, kappa_tau m, gamma N m s/rad,
    /// f_min/f_max N, sigma_mot s, gravity m/s^2. Raises ValueError naming a nonphysical field.
    #[new]
    #[pyo3(signature = (*, mass=0.5, arm_length=0.17, inertia_total=vec![3.2e-3, 3.2e-3, 5.5e-3],
        prop_inertia=vec![0.0, 1.5e-5], kappa_f=6.41e-6, kappa_tau=1.69e-2, gamma=2.75e-3,
        f_min=0.2, f_max=3.8, sigma_mot=0.015, gravity=9.81))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        mass: f64,
        arm_length: f64,
        inertia_total: Vec<f64>,
        prop_inertia: Vec<f64>,
        kappa_f: f64,
        kappa_tau: f64,
        gamma: f64,
        f_min: f64,
        f_max: f64,
        sigma_mot: f64,
        gravity: f64,
    ) -> PyResult<Self> {
        let it = pair(inertia_total, "inertia_total", 3)?;
        let ip = pair(prop_inertia, "prop_inertia", 2)?;
        let inner = Vehicle {
            mass,
            arm_length,
            inertia_total: [it[0], it[1], it[2]],
            prop_inertia: [ip[0], ip[1]],
            kappa_f,
            kappa_tau,
            gamma,
            f_min,
            f_max,
            sigma_mot,
            gravity,
        };
        inner.validate().map_err(errors::param)?;
        Ok(PyVehicle { inner })
    }

    #[getter]
    fn mass(&self) -> f64 { self.inner.mass }
    #[getter]
    fn arm_length(&self) -> f64 { self.inner.arm_length }
    #[getter]
    fn inertia_total(&self) -> (f64, f64, f64) { let i = self.inner.inertia_total; (i[0], i[1], i[2]) }
    #[getter]
    fn prop_inertia(&self) -> (f64, f64) { let i = self.inner.prop_inertia; (i[0], i[1]) }
    #[getter]
    fn kappa_f(&self) -> f64 { self.inner.kappa_f }
    #[getter]
    fn kappa_tau(&self) -> f64 { self.inner.kappa_tau }
    #[getter]
    fn gamma(&self) -> f64 { self.inner.gamma }
    #[getter]
    fn f_min(&self) -> f64 { self.inner.f_min }
    #[getter]
    fn f_max(&self) -> f64 { self.inner.f_max }
    #[getter]
    fn sigma_mot(&self) -> f64 { self.inner.sigma_mot }
    #[getter]
    fn gravity(&self) -> f64 { self.inner.gravity }
    /// Body inertia I^B = I^T - 4 I^P (kg m^2).
    #[getter]
    fn inertia_body(&self) -> (f64, f64, f64) { let i = self.inner.inertia_body(); (i[0], i[1], i[2]) }
    /// Weight m ||g|| (N).
    #[getter]
    fn weight(&self) -> f64 { self.inner.weight() }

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
            "Vehicle(mass={}, arm_length={}, inertia_total={:?}, prop_inertia={:?}, kappa_f={}, kappa_tau={}, gamma={}, f_min={}, f_max={}, sigma_mot={}, gravity={})",
            v.mass, v.arm_length, v.inertia_total, v.prop_inertia, v.kappa_f, v.kappa_tau, v.gamma, v.f_min, v.f_max, v.sigma_mot, v.gravity
        )
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyDict>,))> {
        // Rebuilt through a module-level helper because the constructor is keyword-only.
        let f = py.import("propfail._vehicle")?.getattr("_vehicle_from_dict")?;
        Ok((f, (slf.get().to_dict(py)?,)))
    }
}
