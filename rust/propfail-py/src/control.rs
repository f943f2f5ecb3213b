//! `propfail._core.LqrController`: the batched cascaded LQR of the core.

use crate::errors;
use crate::vehicle::PyVehicle;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use propfail_core::control::{LqrController, LqrDesign, LqrOptions};
use propfail_core::env::{obs, OBS_DIM};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Mutex, MutexGuard, TryLockError};

#[pyclass(name = "LqrController", module = "propfail._core")]
pub struct PyLqrController {
    /// Locked for every call: a second thread gets a clear error, not pyo3's "Already borrowed".
    pub(crate) inner: Mutex<LqrController>,
    /// The constructor's arguments, to rebuild the design when unpickling.
    vehicle: PyVehicle,
    lost: Vec<usize>,
    options: Py<PyDict>,
}

/// The `LqrOptions` keywords, in the order `options()` lists them.
const OPTIONS: [&str; 16] = [
    "outer_hz",
    "zeta",
    "omega_n",
    "q_rates",
    "q_axis",
    "r_input",
    "discrete",
    "exact_model",
    "rho",
    "spin_up_rate",
    "spin_up_bandwidth",
    "spin_up_thrust_max",
    "max_tilt",
    "orbit_filter",
    "integral_gain",
    "integral_limit",
];

pub(crate) fn set_option(o: &mut LqrOptions, key: &str, v: &Bound<'_, PyAny>) -> PyResult<()> {
    use crate::convert::{array, flag, number};
    match key {
        "outer_hz" => o.outer_hz = number(key, v)?,
        "zeta" => o.zeta = number(key, v)?,
        "omega_n" => o.omega_n = number(key, v)?,
        "q_rates" => o.q_rates = number(key, v)?,
        "q_axis" => o.q_axis = array(key, v)?,
        "r_input" => o.r_input = number(key, v)?,
        "discrete" => o.discrete = flag(key, v)?,
        "exact_model" => o.exact_model = flag(key, v)?,
        "rho" => o.rho = number(key, v)?,
        "spin_up_rate" => o.spin_up_rate = number(key, v)?,
        "spin_up_bandwidth" => o.spin_up_bandwidth = number(key, v)?,
        "spin_up_thrust_max" => o.spin_up_thrust_max = number(key, v)?,
        "max_tilt" => o.max_tilt = number(key, v)?,
        "orbit_filter" => o.orbit_filter = flag(key, v)?,
        "integral_gain" => o.integral_gain = number(key, v)?,
        "integral_limit" => o.integral_limit = number(key, v)?,
        other => {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "unknown LQR option {other:?}; known: {}",
                OPTIONS.join(", ")
            )))
        }
    }
    Ok(())
}

/// (A_e, B_e) as arrays.
type MatrixPair<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// (vehicle, lost, control_dt, num_envs): the constructor's positional arguments.
type ControllerArgs = (PyVehicle, Vec<usize>, f64, usize);

impl PyLqrController {
    pub(crate) fn lock(&self) -> PyResult<MutexGuard<'_, LqrController>> {
        self.inner.try_lock().map_err(|e| match e {
            TryLockError::WouldBlock => pyo3::exceptions::PyRuntimeError::new_err(
                "LqrController: in use by another thread; give each thread its own controller",
            ),
            TryLockError::Poisoned(_) => errors::InternalError::new_err("LqrController: a previous call panicked"),
        })
    }

    /// A copy of the design (the recovery controller flies it).
    pub(crate) fn design(&self) -> PyResult<LqrDesign> {
        Ok(self.lock()?.design.clone())
    }
}

#[pymethods]
impl PyLqrController {
    /// The paper's controller for `vehicle` with propellers `lost` (1-based) at `control_dt` (s)
    /// for `num_envs` envs; keyword `options` override Section V's settings (see `options()`).
    #[new]
    #[pyo3(signature = (vehicle, lost, control_dt, num_envs=None, **options))]
    fn new(
        py: Python<'_>,
        vehicle: PyVehicle,
        lost: &Bound<'_, PyAny>,
        control_dt: &Bound<'_, PyAny>,
        num_envs: Option<&Bound<'_, PyAny>>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let max = propfail_core::env::limits::MAX_NUM_ENVS as u64;
        let num_envs = match num_envs.filter(|n| !n.is_none()) {
            None => 1,
            Some(n) => crate::convert::count("num_envs", n, 1, max)? as usize,
        };
        let control_dt = crate::convert::number("control_dt", control_dt)?;
        let lost = crate::convert::lost(lost)?;
        let mut o = LqrOptions::paper(lost, control_dt).map_err(errors::analysis)?;
        if let Some(d) = options {
            for (k, v) in d.iter() {
                set_option(&mut o, &crate::convert::text("option name", &k)?, &v)?;
            }
        }
        let v = vehicle.inner.clone();
        let design = errors::guard(|| py.detach(|| LqrDesign::new(&v, lost, o)).map_err(errors::analysis))?;
        let inner = LqrController::new(design, num_envs).map_err(errors::param)?;
        let options = options.map(|d| d.copy()).transpose()?.unwrap_or_else(|| PyDict::new(py)).unbind();
        Ok(PyLqrController { inner: Mutex::new(inner), vehicle, lost: lost.propellers(), options })
    }

    /// Rebuilding for pickle and copy: the constructor's arguments ...
    fn __getnewargs_ex__<'py>(&self, py: Python<'py>) -> PyResult<(ControllerArgs, Bound<'py, PyDict>)> {
        let c = self.lock()?;
        let args = (self.vehicle.clone(), self.lost.clone(), c.design.options.control_dt, c.num_envs());
        Ok((args, self.options.bind(py).copy()?))
    }

    /// ... and the per-env memory.
    fn __getstate__(&self) -> PyResult<Vec<Vec<f64>>> {
        Ok(self.lock()?.states().iter().map(|s| s.to_vec()).collect())
    }

    fn __setstate__(&self, state: Vec<Vec<f64>>) -> PyResult<()> {
        self.lock()?.set_states(&state).map_err(errors::param)
    }

    #[getter]
    fn num_envs(&self) -> PyResult<usize> {
        Ok(self.lock()?.num_envs())
    }

    /// LQR gain K (m x (4 + m)): u = -K s_e.
    #[getter]
    fn gain<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(dmatrix(py, &self.lock()?.design.gain))
    }

    /// The extended system (A_e, B_e) of (47)-(49) the gain was designed on.
    #[getter]
    fn extended_system<'py>(&self, py: Python<'py>) -> PyResult<MatrixPair<'py>> {
        let c = self.lock()?;
        Ok((dmatrix(py, &c.design.a_e), dmatrix(py, &c.design.b_e)))
    }

    /// The settings in use.
    fn options<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.lock()?;
        let o = &c.design.options;
        let d = PyDict::new(py);
        d.set_item("control_dt", o.control_dt)?;
        d.set_item("outer_hz", o.outer_hz)?;
        d.set_item("zeta", o.zeta)?;
        d.set_item("omega_n", o.omega_n)?;
        d.set_item("q_rates", o.q_rates)?;
        d.set_item("q_axis", o.q_axis.to_vec())?;
        d.set_item("r_input", o.r_input)?;
        d.set_item("discrete", o.discrete)?;
        d.set_item("exact_model", o.exact_model)?;
        d.set_item("rho", o.rho)?;
        d.set_item("spin_up_rate", o.spin_up_rate)?;
        d.set_item("spin_up_bandwidth", o.spin_up_bandwidth)?;
        d.set_item("spin_up_thrust_max", o.spin_up_thrust_max)?;
        d.set_item("max_tilt", o.max_tilt)?;
        d.set_item("orbit_filter", o.orbit_filter)?;
        d.set_item("integral_gain", o.integral_gain)?;
        d.set_item("integral_limit", o.integral_limit)?;
        Ok(d)
    }

    /// Periodic-solution values the controller regulates to: (forces, omega_body, primary_axis).
    #[allow(clippy::type_complexity)]
    fn equilibrium(&self) -> PyResult<([f64; 4], [f64; 3], [f64; 3])> {
        let c = self.lock()?;
        let d = &c.design;
        Ok((d.f_bar, d.omega_bar, d.n_bar))
    }

    /// Every number the cascade computes with, for an export that writes it out as plain
    /// matrices (`propfail.export`): the gain, the input map M (delta f = M u) and its torque
    /// inverse L (u = L delta f), the forces at u = 0 as c + d f_sum, the equilibrium, the
    /// vehicle's numbers the loops use, the loop counts and the spin-up pair.
    fn design_numbers<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.lock()?;
        let d = &c.design;
        let out = PyDict::new(py);
        out.set_item("gain", dmatrix(py, &d.gain))?;
        out.set_item("input_matrix", dmatrix(py, d.map.input_matrix()))?;
        out.set_item("force_inverse", dmatrix(py, d.map.force_inverse()))?;
        let (c0, c1) = d.map.base_coefficients(&d.f_bar);
        out.set_item("base_constant", c0.to_vec())?;
        out.set_item("base_per_thrust", c1.to_vec())?;
        out.set_item("f_bar", d.f_bar.to_vec())?;
        out.set_item("omega_bar", d.omega_bar.to_vec())?;
        out.set_item("n_bar", d.n_bar.to_vec())?;
        out.set_item("lost", (0..4).map(|i| d.lost.is_lost(i)).collect::<Vec<bool>>())?;
        for (k, v) in [
            ("mass", d.mass),
            ("gravity", d.gravity),
            ("weight", d.weight),
            ("arm_length", d.arm_length),
            ("inertia_body_xy", d.inertia_body_xy),
            ("f_min", d.f_min),
            ("f_max", d.f_max),
        ] {
            out.set_item(k, v)?;
        }
        out.set_item("outer_every", d.outer_every)?;
        out.set_item("filter_len", d.filter_len)?;
        out.set_item("opposing_pair", d.map.opposing_pair())?;
        let (axis, sign) = d.map.torque_axis();
        out.set_item("torque_axis", (axis, sign))?;
        drop(c);
        out.set_item("options", self.options(py)?)?;
        Ok(out)
    }

    /// Whether each env is still in the spin-up phase.
    fn spinning_up(&self) -> PyResult<Vec<bool>> {
        Ok(self.lock()?.states().iter().map(|s| s.spin_up).collect())
    }

    /// Clears the memory of the envs in `mask` (all when None).
    #[pyo3(signature = (mask=None))]
    fn reset(&self, mask: Option<PyReadonlyArray1<'_, bool>>) -> PyResult<()> {
        let n = self.lock()?.num_envs();
        let m: Vec<bool> = match mask {
            None => vec![true; n],
            Some(m) => {
                let v = m.as_array().to_vec();
                if v.len() != n {
                    return Err(PyValueError::new_err(format!("mask: expected shape ({n},), got ({},)", v.len())));
                }
                v
            }
        };
        self.lock()?.reset(&m);
        Ok(())
    }

    /// Normalised actions (num_envs, 4) float32 for observations (num_envs, 26) float32.
    fn act<'py>(&self, py: Python<'py>, obs: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let n = self.lock()?.num_envs();
        let arr = obs
            .cast::<numpy::PyArray2<f32>>()
            .map_err(|_| PyValueError::new_err(format!("obs: expected a float32 array of shape ({n}, {OBS_DIM})")))?;
        if arr.shape() != [n, OBS_DIM] {
            return Err(PyValueError::new_err(format!("obs: expected shape ({n}, {OBS_DIM}), got {:?}", arr.shape())));
        }
        let ro = arr.readonly();
        let o: Vec<f32> = ro.as_array().iter().copied().collect();
        if o.iter().any(|v| !v.is_finite()) {
            return Err(PyValueError::new_err("obs: must be finite"));
        }
        // Checked before the controller's memory changes: inside these ranges every quantity
        // of the cascade stays finite.
        for (name, r, _, _) in obs::LAYOUT {
            let lim = match name {
                "rot" | "lost" => 1.0 + 1e-6,
                "thrust" => 1e7,
                _ => 1e9,
            };
            if let Some((k, v)) = o
                .chunks_exact(OBS_DIM)
                .enumerate()
                .find_map(|(k, row)| row[r.clone()].iter().find(|v| v.abs() as f64 > lim).map(|v| (k, *v)))
            {
                return Err(PyValueError::new_err(format!(
                    "obs: '{name}' of env {k} is {v}, outside the controller's range |x| <= {lim:e}"
                )));
            }
        }
        let mut a = vec![0.0f64; n * 4];
        let mut guard = self.lock()?;
        let inner = &mut *guard;
        py.detach(|| inner.act(&o, &mut a));
        let a32: Vec<f32> = a.iter().map(|&v| v as f32).collect();
        Ok(Array2::from_shape_vec((n, 4), a32).expect("n * 4").into_pyarray(py))
    }
}

fn dmatrix<'py>(py: Python<'py>, m: &nalgebra::DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}
