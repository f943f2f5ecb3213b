//! `propfail._core.SpinUpController`: the core's batched three-lost spin-up (laws, memory, the
//! hand-over to its LQR) and its model flights. Conversion and the GIL only.

use crate::env::PyBatchEnv;
use crate::errors;
use crate::vehicle::PyVehicle;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use propfail_core::control::spinup::{
    Assignment, Handover, Hold, LawRow, SpinUpController, SpinUpLaw, SpinUpSettings, TailRule,
};
use propfail_core::control::{LqrDesign, LqrOptions};
use propfail_core::env::OBS_DIM;
use propfail_core::LostSet;
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Mutex, MutexGuard, TryLockError};

#[pyclass(name = "SpinUpController", module = "propfail._core")]
pub struct PySpinUpController {
    /// Locked for every call: a second thread gets a clear error.
    inner: Mutex<SpinUpController>,
}

/// A list of numbers (any sequence), or empty for None.
fn numbers(name: &str, obj: Option<Bound<'_, PyAny>>) -> PyResult<Vec<f64>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else { return Ok(Vec::new()) };
    if crate::convert::is_text(&obj) {
        return Err(PyTypeError::new_err(format!("{name}: expected a sequence of numbers, got str")));
    }
    let it = obj.try_iter().map_err(|_| PyTypeError::new_err(format!("{name}: expected a sequence of numbers")))?;
    it.map(|x| crate::convert::number(name, &x?)).collect()
}

/// A law from its dict (`SpinUpLaw.to_dict()`'s keys; the shift fields and knots may be absent).
fn law(obj: &Bound<'_, PyAny>) -> PyResult<SpinUpLaw> {
    let d = obj.cast::<PyDict>().map_err(|_| PyTypeError::new_err("laws: expected dicts of a law's numbers"))?;
    let num = |key: &str, default: Option<f64>| -> PyResult<f64> {
        match (d.get_item(key)?, default) {
            (Some(v), _) => crate::convert::number(key, &v),
            (None, Some(x)) => Ok(x),
            (None, None) => Err(PyValueError::new_err(format!("laws: missing entry {key:?}"))),
        }
    };
    let hidden = match d.get_item("hidden")? {
        Some(h) => crate::convert::count("hidden", &h, 0, 1 << 16)? as usize,
        None => 0,
    };
    let weights = numbers("weights", d.get_item("weights")?)?;
    if weights.is_empty() {
        return Err(PyValueError::new_err("laws: missing entry \"weights\""));
    }
    Ok(SpinUpLaw {
        full_thrust_s: num("full_thrust_s", None)?,
        coast_s: num("coast_s", None)?,
        weights,
        hidden,
        handover_rate_error: num("handover_rate_error", Some(6.0))?,
        handover_up: num("handover_up", Some(0.97))?,
        handover_hold_s: num("handover_hold_s", Some(0.3))?,
        adapt: numbers("adapt", d.get_item("adapt")?)?,
        adapt_inertia: numbers("adapt_inertia", d.get_item("adapt_inertia")?)?,
        adapt_inertia_low: numbers("adapt_inertia_low", d.get_item("adapt_inertia_low")?)?,
        knots_s: numbers("knots_s", d.get_item("knots_s")?)?,
    })
}

fn laws(obj: &Bound<'_, PyAny>) -> PyResult<Vec<SpinUpLaw>> {
    let it = obj.try_iter().map_err(|_| PyTypeError::new_err("laws: expected a sequence of law dicts"))?;
    it.map(|l| law(&l?)).collect()
}

/// Observations (n, 26) float32, copied out (the GIL is released while they are flown).
fn observations(obs: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<f32>> {
    let arr = obs.cast::<PyArray2<f32>>().map_err(|_| {
        PyTypeError::new_err(format!("observation: expected a float32 array of shape ({n}, {OBS_DIM})"))
    })?;
    if arr.shape() != [n, OBS_DIM] {
        return Err(PyValueError::new_err(format!(
            "observation: expected shape ({n}, {OBS_DIM}), got {:?}",
            arr.shape()
        )));
    }
    let ro = arr.readonly();
    Ok(match ro.as_slice() {
        Ok(s) => s.to_vec(),
        Err(_) => ro.as_array().iter().copied().collect(),
    })
}

fn row_dict<'py>(py: Python<'py>, r: &LawRow) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t_full", r.t_full)?;
    d.set_item("t_coast", r.t_coast)?;
    d.set_item("rate_error", r.rate_error)?;
    d.set_item("up", r.up)?;
    d.set_item("hold_s", r.hold_s)?;
    d.set_item("knots", r.knots.clone())?;
    d.set_item("weights", r.weights.clone())?;
    Ok(d)
}

type Flown<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<u64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<f64>>,
);

impl PySpinUpController {
    fn lock(&self) -> PyResult<MutexGuard<'_, SpinUpController>> {
        self.inner.try_lock().map_err(|e| match e {
            TryLockError::WouldBlock => PyRuntimeError::new_err(
                "SpinUpController: in use by another thread; give each thread its own controller",
            ),
            TryLockError::Poisoned(_) => errors::InternalError::new_err("SpinUpController: a previous call panicked"),
        })
    }
}

#[pymethods]
impl PySpinUpController {
    /// The spin-up `laws` (dicts of `SpinUpLaw.to_dict()` or `core_law`) for the nominal `vehicle` at
    /// `control_dt` (s), handing over to the paper's LQR for propellers 2-4 lost (keyword
    /// `lqr_options` as `LqrController`'s). `each`: a population, laws[i] on envs
    /// [i * each, (i + 1) * each); else a schedule by `yaw_rate_bounds` (rad/s, the last inf)
    /// and `inertia_bounds` (one more law each). `nominal_thrust_reading`,
    /// `nominal_inertia_reading`: the nominal vehicle's readings the adaptive laws call 0.
    #[new]
    #[pyo3(signature = (vehicle, control_dt, laws, nominal_thrust_reading, nominal_inertia_reading=None, *, each=None,
                        yaw_rate_bounds=None, inertia_bounds=None, hold="position", handover="orbit", num_envs=None,
                        **lqr_options))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        vehicle: PyVehicle,
        control_dt: &Bound<'_, PyAny>,
        laws: &Bound<'_, PyAny>,
        nominal_thrust_reading: &Bound<'_, PyAny>,
        nominal_inertia_reading: Option<&Bound<'_, PyAny>>,
        each: Option<&Bound<'_, PyAny>>,
        yaw_rate_bounds: Option<Bound<'_, PyAny>>,
        inertia_bounds: Option<Bound<'_, PyAny>>,
        hold: &str,
        handover: &str,
        num_envs: Option<&Bound<'_, PyAny>>,
        lqr_options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let max = propfail_core::env::limits::MAX_NUM_ENVS as u64;
        let dt = crate::convert::number("control_dt", control_dt)?;
        let laws = self::laws(laws)?;
        let hold = match hold {
            "position" => Hold::Position,
            "velocity" => Hold::Velocity,
            "arrest" => Hold::Arrest,
            other => {
                return Err(PyValueError::new_err(format!(
                    "hold: expected 'position', 'velocity' or 'arrest', got {other:?}"
                )))
            }
        };
        let handover = match handover {
            "orbit" => Handover::Orbit,
            "arrest" => Handover::Arrest,
            other => {
                return Err(PyValueError::new_err(format!("handover: expected 'orbit' or 'arrest', got {other:?}")))
            }
        };
        let settings = SpinUpSettings {
            control_dt: dt,
            hold,
            handover,
            nominal_thrust_reading: crate::convert::number("nominal_thrust_reading", nominal_thrust_reading)?,
            nominal_inertia_reading: match nominal_inertia_reading.filter(|o| !o.is_none()) {
                Some(v) => crate::convert::number("nominal_inertia_reading", v)?,
                None => f64::NAN,
            },
        };
        let (assignment, n) = match each.filter(|e| !e.is_none()) {
            Some(e) => {
                let each = crate::convert::count("each", e, 1, max)? as usize;
                (Assignment::Population { each }, laws.len().saturating_mul(each))
            }
            None => {
                let yaw = numbers("yaw_rate_bounds", yaw_rate_bounds)?;
                let yaw = if yaw.is_empty() { vec![f64::INFINITY] } else { yaw };
                (
                    Assignment::Schedule {
                        yaw_rate_bounds: yaw,
                        inertia_bounds: numbers("inertia_bounds", inertia_bounds)?,
                    },
                    1,
                )
            }
        };
        let n = match num_envs.filter(|n| !n.is_none()) {
            Some(k) => crate::convert::count("num_envs", k, 1, max)? as usize,
            None => n,
        };
        let lost = LostSet::from_propellers(&[2, 3, 4]).map_err(errors::param)?;
        let mut o = LqrOptions::paper(lost, dt).map_err(errors::analysis)?;
        if let Some(d) = lqr_options {
            for (k, v) in d.iter() {
                crate::control::set_option(&mut o, &crate::convert::text("option name", &k)?, &v)?;
            }
        }
        let v = vehicle.inner.clone();
        let design = errors::guard(|| py.detach(|| LqrDesign::new(&v, lost, o)).map_err(errors::analysis))?;
        let inner = errors::guard(|| {
            SpinUpController::new(&vehicle.inner, design, &laws, assignment, settings, n).map_err(errors::param)
        })?;
        Ok(PySpinUpController { inner: Mutex::new(inner) })
    }

    #[getter]
    fn num_envs(&self) -> PyResult<usize> {
        Ok(self.lock()?.num_envs())
    }

    /// Fresh memory for `num_envs` envs (a population: its own count).
    fn start(&self, num_envs: &Bound<'_, PyAny>) -> PyResult<()> {
        let n = crate::convert::count("num_envs", num_envs, 1, propfail_core::env::limits::MAX_NUM_ENVS as u64)?;
        self.lock()?.start(n as usize).map_err(errors::param)
    }

    /// A population's laws replaced (law dicts, the same envs per law); fresh memory.
    fn set_population(&self, laws: &Bound<'_, PyAny>) -> PyResult<()> {
        let laws = self::laws(laws)?;
        self.lock()?.set_population(&laws).map_err(errors::param)
    }

    /// Starts the episodes of the envs in `mask` (bool (n,); all when None) afresh.
    #[pyo3(signature = (mask=None))]
    fn reset(&self, mask: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let mut c = self.lock()?;
        let n = c.num_envs();
        let m = match mask.filter(|m| !m.is_none()) {
            None => vec![true; n],
            Some(m) => m
                .cast::<PyArray1<bool>>()
                .map_err(|_| PyTypeError::new_err(format!("mask: expected a bool array of shape ({n},)")))?
                .readonly()
                .as_array()
                .to_vec(),
        };
        c.reset(&m).map_err(errors::param)
    }

    /// Actions (n, 4) float32 for observations (n, 26) float32; `laws`: {env index: law dict},
    /// the law those envs fly from this step on. The GIL is released while the batch is flown.
    #[pyo3(signature = (obs, laws=None))]
    fn act<'py>(
        &self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
        laws: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let mut guard = self.lock()?;
        let n = guard.num_envs();
        let o = observations(obs, n)?;
        let mut over = Vec::new();
        if let Some(d) = laws {
            for (k, v) in d.iter() {
                let e = crate::convert::count("env_index", &k, 0, n.saturating_sub(1) as u64)? as usize;
                let l = law(&v)?;
                l.validate().map_err(errors::param)?;
                over.push((e, LawRow::from(&l)));
            }
        }
        let mut a = vec![0f32; 4 * n];
        let c = &mut *guard;
        errors::guard(|| py.detach(|| c.act(&o, &over, &mut a)).map_err(errors::param))?;
        Ok(Array2::from_shape_vec((n, 4), a).expect("n * 4").into_pyarray(py))
    }

    /// (the index of the law env `env_index` flies, that law's row as a dict: t_full, t_coast,
    /// rate_error, up, hold_s, knots, weights) at this step, for its observation `obs` (26,),
    /// after this step's readings; nothing changes.
    fn law_at_step<'py>(
        &self,
        py: Python<'py>,
        env_index: &Bound<'py, PyAny>,
        obs: &Bound<'py, PyAny>,
    ) -> PyResult<(usize, Bound<'py, PyDict>)> {
        let c = self.lock()?;
        let e = crate::convert::count("env_index", env_index, 0, c.num_envs().saturating_sub(1) as u64)? as usize;
        let o = numbers("obs", Some(obs.clone()))?;
        if o.len() != OBS_DIM {
            return Err(PyValueError::new_err(format!("obs: expected {OBS_DIM} values, got {}", o.len())));
        }
        let o32: Vec<f32> = o.iter().map(|&v| v as f32).collect();
        let (regime, row) = c.law_at_step(e, &o32).map_err(errors::param)?;
        Ok((regime, row_dict(py, &row)?))
    }

    /// Every env's memory as numbers (per env: [its memory, its law row, its LQR's]), for pickling.
    fn memory(&self) -> PyResult<Vec<[Vec<f64>; 3]>> {
        Ok(self.lock()?.memory_state())
    }

    /// The inverse of `memory` for as many envs as the controller flies (see `start`); checked
    /// before anything changes.
    fn set_memory(&self, state: Vec<[Vec<f64>; 3]>) -> PyResult<()> {
        self.lock()?.set_memory_state(&state).map_err(errors::param)
    }

    /// Which envs fly on the LQR now.
    fn latched<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        Ok(Array1::from_iter(self.lock()?.memory().iter().map(|m| m.latched)).into_pyarray(py))
    }

    /// Per env the position the LQR holds (relative to the setpoint, m), (n, 3).
    fn hold_positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let c = self.lock()?;
        let v: Vec<f64> = c.memory().iter().flat_map(|m| m.hold).collect();
        Ok(Array2::from_shape_vec((c.num_envs(), 3), v).expect("n * 3").into_pyarray(py))
    }

    /// Per env the law it flies: a regime's index, or past the regimes' count a band's.
    fn regimes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i64>>> {
        Ok(Array1::from_iter(self.lock()?.memory().iter().map(|m| m.regime as i64)).into_pyarray(py))
    }

    /// Per env the control steps since its episode started.
    fn steps<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i64>>> {
        Ok(Array1::from_iter(self.lock()?.memory().iter().map(|m| m.steps as i64)).into_pyarray(py))
    }

    /// Flies env i of `env` (a `BatchEnv`, each env at its start state, no autoreset) with
    /// this controller's env i for `steps` control steps, episodes started afresh, and returns
    /// per flight (z_min (m, relative to the start), flown steps, terminated, settled over the
    /// last `tail_steps` (|v_z| < `max_vz`, |v_xy| < `max_vxy`, m/s), max |v_z| over them).
    /// One call, the GIL released.
    fn fly<'py>(
        &self,
        py: Python<'py>,
        env: &Bound<'py, PyBatchEnv>,
        steps: &Bound<'py, PyAny>,
        tail_steps: &Bound<'py, PyAny>,
        max_vz: &Bound<'py, PyAny>,
        max_vxy: &Bound<'py, PyAny>,
    ) -> PyResult<Flown<'py>> {
        let steps = crate::convert::count("steps", steps, 0, u32::MAX as u64)? as usize;
        let tail = TailRule {
            steps: crate::convert::count("tail_steps", tail_steps, 1, u32::MAX as u64)? as usize,
            max_vz: crate::convert::number("max_vz", max_vz)? as f32,
            max_vxy: crate::convert::number("max_vxy", max_vxy)? as f32,
        };
        let env = env.borrow();
        let mut c = self.lock()?;
        let mut e = env.lock()?;
        let (c, e) = (&mut *c, &mut *e);
        let f = errors::guard(|| py.detach(|| c.fly(e, steps, &tail)).map_err(errors::param))?;
        Ok((
            f.z_min.into_pyarray(py),
            f.flown.into_pyarray(py),
            f.terminated.into_pyarray(py),
            f.settled.into_pyarray(py),
            f.vz_tail.into_pyarray(py),
        ))
    }
}

/// Registers the class in `_core.control`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySpinUpController>()
}
