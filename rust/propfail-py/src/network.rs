//! `propfail._core.control.HistoryFeatures` and `NetworkPolicy`: the networks' feature map and a
//! whole trained network policy, batched in the core.

use crate::convert::{count, flag, number, text};
use crate::errors;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use propfail_core::control::{
    Activation, Dense, FeatureSettings, Handover, HistoryFeatures, LqrController, Mlp, NetworkPolicy, Normalizer,
    Residual,
};
use propfail_core::env::OBS_DIM;
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use std::sync::{Mutex, MutexGuard, TryLockError};

/// The feature map's keywords.
const FEATURE_KEYS: [&str; 7] =
    ["history", "integral_band", "integral_limit", "clock_max", "clock_thrust", "arrest_point", "fine_tau"];

fn feature_settings(d: Option<&Bound<'_, PyDict>>) -> PyResult<FeatureSettings> {
    let mut s = FeatureSettings::default();
    if let Some(d) = d {
        for (k, v) in d.iter() {
            let key = text("feature setting name", &k)?;
            match key.as_str() {
                "history" => s.history = count("history", &v, 1, 16)? as usize,
                "integral_band" => s.integral_band = number("integral_band", &v)?,
                "integral_limit" => s.integral_limit = number("integral_limit", &v)?,
                "clock_max" => s.clock_max = number("clock_max", &v)?,
                "clock_thrust" => s.clock_thrust = number("clock_thrust", &v)?,
                "arrest_point" => s.arrest_point = flag("arrest_point", &v)?,
                "fine_tau" => s.fine_tau = number("fine_tau", &v)?,
                other => {
                    return Err(PyTypeError::new_err(format!(
                        "unknown feature setting {other:?}; known: {}",
                        FEATURE_KEYS.join(", ")
                    )))
                }
            }
        }
    }
    s.check().map_err(errors::param)?;
    Ok(s)
}

fn lock<'a, T>(m: &'a Mutex<T>, name: &str) -> PyResult<MutexGuard<'a, T>> {
    m.try_lock().map_err(|e| match e {
        TryLockError::WouldBlock => {
            PyRuntimeError::new_err(format!("{name}: in use by another thread; give each thread its own"))
        }
        TryLockError::Poisoned(_) => errors::InternalError::new_err(format!("{name}: a previous call panicked")),
    })
}

/// Observations (n, 26) float32, finite, as a flat vector.
fn observations(obs: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<f32>> {
    let arr = obs
        .cast::<PyArray2<f32>>()
        .map_err(|_| PyTypeError::new_err(format!("obs: expected a float32 array of shape ({n}, {OBS_DIM})")))?;
    if arr.shape() != [n, OBS_DIM] {
        return Err(PyValueError::new_err(format!("obs: expected shape ({n}, {OBS_DIM}), got {:?}", arr.shape())));
    }
    let o: Vec<f32> = arr.readonly().as_array().iter().copied().collect();
    if o.iter().any(|v| !v.is_finite()) {
        return Err(PyValueError::new_err("obs: must be finite"));
    }
    Ok(o)
}

fn mask(mask: Option<PyReadonlyArray1<'_, bool>>, n: usize) -> PyResult<Vec<bool>> {
    match mask {
        None => Ok(vec![true; n]),
        Some(m) => {
            let v = m.as_array().to_vec();
            if v.len() != n {
                return Err(PyValueError::new_err(format!("mask: expected shape ({n},), got ({},)", v.len())));
            }
            Ok(v)
        }
    }
}

fn max_envs() -> u64 {
    propfail_core::env::limits::MAX_NUM_ENVS as u64
}

#[pyclass(name = "HistoryFeatures", module = "propfail._core.control")]
pub struct PyHistoryFeatures {
    inner: Mutex<HistoryFeatures>,
}

#[pymethods]
impl PyHistoryFeatures {
    /// The feature map at control period `control_dt` (s) for `num_envs` envs; keywords as
    /// `propfail.policies.HistoryFeatures`.
    #[new]
    #[pyo3(signature = (control_dt, num_envs, **settings))]
    fn new(
        control_dt: &Bound<'_, PyAny>,
        num_envs: &Bound<'_, PyAny>,
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let dt = number("control_dt", control_dt)?;
        let n = count("num_envs", num_envs, 1, max_envs())? as usize;
        let f = HistoryFeatures::new(feature_settings(settings)?, dt, n).map_err(errors::param)?;
        Ok(PyHistoryFeatures { inner: Mutex::new(f) })
    }

    #[getter]
    fn num_envs(&self) -> PyResult<usize> {
        Ok(lock(&self.inner, "HistoryFeatures")?.num_envs())
    }

    /// Features per env.
    #[getter]
    fn size(&self) -> PyResult<usize> {
        Ok(lock(&self.inner, "HistoryFeatures")?.size())
    }

    /// Starts the envs of `mask` (all when None) afresh.
    #[pyo3(signature = (mask=None))]
    fn reset(&self, mask: Option<PyReadonlyArray1<'_, bool>>) -> PyResult<()> {
        let mut f = lock(&self.inner, "HistoryFeatures")?;
        let m = self::mask(mask, f.num_envs())?;
        f.reset(&m);
        Ok(())
    }

    /// The memory as float64 numbers (see the core's `memory`), for pickling.
    fn memory(&self) -> PyResult<Vec<f64>> {
        Ok(lock(&self.inner, "HistoryFeatures")?.memory())
    }

    /// Restores `memory()`; ValueError (nothing changed) for numbers that are not one.
    fn set_memory(&self, memory: Vec<f64>) -> PyResult<()> {
        lock(&self.inner, "HistoryFeatures")?.set_memory(&memory).map_err(errors::param)
    }

    /// Observations (num_envs, 26) float32 -> features (num_envs, size) float32; advances the memory.
    fn step<'py>(&self, py: Python<'py>, obs: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let mut guard = lock(&self.inner, "HistoryFeatures")?;
        let (n, size) = (guard.num_envs(), guard.size());
        let o = observations(obs, n)?;
        let mut out = vec![0.0f32; n * size];
        let f = &mut *guard;
        py.detach(|| f.step(&o, &mut out));
        Ok(Array2::from_shape_vec((n, size), out).expect("n * size").into_pyarray(py))
    }
}

#[pyclass(name = "NetworkPolicy", module = "propfail._core.control")]
pub struct PyNetworkPolicy {
    inner: Mutex<NetworkPolicy>,
}

fn layers(list: &Bound<'_, PyAny>) -> PyResult<Vec<Dense>> {
    let list = list
        .cast::<PyList>()
        .map_err(|_| PyTypeError::new_err("layers: expected a list of (weight, bias) float32 arrays"))?;
    let mut out = Vec::with_capacity(list.len());
    for (k, item) in list.iter().enumerate() {
        let pair = item
            .cast::<PyTuple>()
            .map_err(|_| PyTypeError::new_err(format!("layers[{k}]: expected a (weight, bias) tuple")))?;
        if pair.len() != 2 {
            return Err(PyValueError::new_err(format!(
                "layers[{k}]: expected (weight, bias), got {} items",
                pair.len()
            )));
        }
        let w = pair.get_item(0)?;
        let w = w.cast::<PyArray2<f32>>().map_err(|_| {
            PyTypeError::new_err(format!("layers[{k}]: weight: expected a float32 array (outputs, inputs)"))
        })?;
        let b = pair.get_item(1)?;
        let b = b
            .cast::<numpy::PyArray1<f32>>()
            .map_err(|_| PyTypeError::new_err(format!("layers[{k}]: bias: expected a float32 vector")))?;
        let [outputs, inputs] = [w.shape()[0], w.shape()[1]];
        if b.len() != outputs {
            return Err(PyValueError::new_err(format!(
                "layers[{k}]: bias of {} values for a weight of {outputs} rows",
                b.len()
            )));
        }
        out.push(Dense {
            weight: w.readonly().as_array().iter().copied().collect(),
            bias: b.readonly().as_array().iter().copied().collect(),
            inputs,
            outputs,
        });
    }
    Ok(out)
}

fn residual(r: &Bound<'_, PyAny>, n: usize) -> PyResult<Residual> {
    let what = "residual: expected (LqrController, scale, None or (hold_steps, min_yaw_rate, min_up, max_speed))";
    let t = r.cast::<PyTuple>().map_err(|_| PyTypeError::new_err(what))?;
    if t.len() != 3 {
        return Err(PyValueError::new_err(what));
    }
    let lqr = t.get_item(0)?;
    let lqr = lqr.cast::<crate::control::PyLqrController>().map_err(|_| PyTypeError::new_err(what))?;
    let design = lqr.borrow().lock()?.design.clone();
    let lqr = LqrController::new(design, n).map_err(errors::param)?;
    let scale = number("scale", &t.get_item(1)?)? as f32;
    let h = t.get_item(2)?;
    let handover = if h.is_none() {
        None
    } else {
        let h = h.cast::<PyTuple>().map_err(|_| PyTypeError::new_err(what))?;
        if h.len() != 4 {
            return Err(PyValueError::new_err(what));
        }
        Some(Handover {
            hold_steps: count("hold_steps", &h.get_item(0)?, 0, u64::MAX)?,
            min_yaw_rate: number("min_yaw_rate", &h.get_item(1)?)? as f32,
            min_up: number("min_up", &h.get_item(2)?)? as f32,
            max_speed: number("max_speed", &h.get_item(3)?)? as f32,
        })
    };
    Residual::new(lqr, scale, handover).map_err(errors::param)
}

fn vector(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let a = obj
        .cast::<numpy::PyArray1<f64>>()
        .map_err(|_| PyTypeError::new_err(format!("{name}: expected a float64 vector")))?;
    Ok(a.readonly().as_array().to_vec())
}

#[pymethods]
impl PyNetworkPolicy {
    /// A network policy for `num_envs` envs: `layers` [(weight (out, in) float32, bias (out,)
    /// float32), ...] with `activation` ("tanh" or "relu") after every layer but the last; the
    /// observation normalisation (`obs_mean`, `obs_var` float64, `clip_obs`, `epsilon`,
    /// `norm_obs`); `features` (a dict of `HistoryFeatures` settings, at `control_dt` s) or None;
    /// `residual` None or (an `LqrController` whose design the policy flies under, `scale`,
    /// None or the hand-over (hold_steps, min_yaw_rate, min_up, max_speed)).
    #[new]
    #[pyo3(signature = (layers, activation, obs_mean, obs_var, clip_obs, epsilon, norm_obs, num_envs, control_dt=None, features=None, residual=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        layers: &Bound<'_, PyAny>,
        activation: &Bound<'_, PyAny>,
        obs_mean: &Bound<'_, PyAny>,
        obs_var: &Bound<'_, PyAny>,
        clip_obs: &Bound<'_, PyAny>,
        epsilon: &Bound<'_, PyAny>,
        norm_obs: &Bound<'_, PyAny>,
        num_envs: &Bound<'_, PyAny>,
        control_dt: Option<&Bound<'_, PyAny>>,
        features: Option<&Bound<'_, PyAny>>,
        residual: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let act = Activation::from_name(&text("activation", activation)?).map_err(errors::param)?;
        let mlp = Mlp::new(self::layers(layers)?, act).map_err(errors::param)?;
        let norm = Normalizer::new(
            vector("obs_mean", obs_mean)?,
            vector("obs_var", obs_var)?,
            number("clip_obs", clip_obs)?,
            number("epsilon", epsilon)?,
            flag("norm_obs", norm_obs)?,
        )
        .map_err(errors::param)?;
        let n = count("num_envs", num_envs, 1, max_envs())? as usize;
        let features = match features.filter(|f| !f.is_none()) {
            None => None,
            Some(d) => {
                let d = d
                    .cast::<PyDict>()
                    .map_err(|_| PyTypeError::new_err("features: expected a dict of feature settings or None"))?;
                let dt = control_dt
                    .filter(|x| !x.is_none())
                    .ok_or_else(|| PyValueError::new_err("control_dt: needed with features"))?;
                let f = HistoryFeatures::new(feature_settings(Some(d))?, number("control_dt", dt)?, n)
                    .map_err(errors::param)?;
                Some(f)
            }
        };
        let mut p = NetworkPolicy::new(mlp, norm, features, n).map_err(errors::param)?;
        if let Some(r) = residual.filter(|r| !r.is_none()) {
            p = p.with_residual(self::residual(r, n)?).map_err(errors::param)?;
        }
        Ok(PyNetworkPolicy { inner: Mutex::new(p) })
    }

    #[getter]
    fn num_envs(&self) -> PyResult<usize> {
        Ok(lock(&self.inner, "NetworkPolicy")?.num_envs())
    }

    /// The network's input size (the features', or the observation's).
    #[getter]
    fn input_size(&self) -> PyResult<usize> {
        Ok(lock(&self.inner, "NetworkPolicy")?.input_size())
    }

    /// Starts the envs of `mask` (all when None) afresh.
    #[pyo3(signature = (mask=None))]
    fn reset(&self, mask: Option<PyReadonlyArray1<'_, bool>>) -> PyResult<()> {
        let mut p = lock(&self.inner, "NetworkPolicy")?;
        let m = self::mask(mask, p.num_envs())?;
        p.reset(&m);
        Ok(())
    }

    /// The memory as float64 numbers (see the core's `memory`), for pickling.
    fn memory(&self) -> PyResult<Vec<f64>> {
        Ok(lock(&self.inner, "NetworkPolicy")?.memory())
    }

    /// Restores `memory()`; ValueError (nothing changed) for numbers that are not one.
    fn set_memory(&self, memory: Vec<f64>) -> PyResult<()> {
        lock(&self.inner, "NetworkPolicy")?.set_memory(&memory).map_err(errors::param)
    }

    /// Observations (num_envs, 26) float32 -> the network's normalised inputs (num_envs,
    /// input_size) float32, advancing the feature memory (what `act` feeds the network; for
    /// sampling from the trained model's distribution outside the core).
    fn inputs<'py>(&self, py: Python<'py>, obs: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let mut guard = lock(&self.inner, "NetworkPolicy")?;
        let (n, size) = (guard.num_envs(), guard.input_size());
        let o = observations(obs, n)?;
        let p = &mut *guard;
        let x = py.detach(|| p.inputs(&o));
        Ok(Array2::from_shape_vec((n, size), x).expect("n * size").into_pyarray(py))
    }

    /// Network actions (num_envs, 4) float32 for observations (num_envs, 26) -> env actions:
    /// clipped, then with a residual added to the LQR's (advancing its memory); what `act` does
    /// after the network (for actions sampled outside the core).
    fn finish<'py>(
        &self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let mut guard = lock(&self.inner, "NetworkPolicy")?;
        let n = guard.num_envs();
        let o = observations(obs, n)?;
        let arr = actions
            .cast::<PyArray2<f32>>()
            .map_err(|_| PyTypeError::new_err(format!("actions: expected a float32 array of shape ({n}, 4)")))?;
        if arr.shape() != [n, 4] {
            return Err(PyValueError::new_err(format!("actions: expected shape ({n}, 4), got {:?}", arr.shape())));
        }
        let mut a: Vec<f32> = arr.readonly().as_array().iter().copied().collect();
        if a.iter().any(|v| !v.is_finite()) {
            return Err(PyValueError::new_err("actions: must be finite"));
        }
        let p = &mut *guard;
        py.detach(|| p.finish(&o, &mut a));
        Ok(Array2::from_shape_vec((n, 4), a).expect("n * 4").into_pyarray(py))
    }

    /// Observations (num_envs, 26) float32 -> actions (num_envs, 4) float32 in [-1, 1].
    fn act<'py>(&self, py: Python<'py>, obs: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let mut guard = lock(&self.inner, "NetworkPolicy")?;
        let n = guard.num_envs();
        let o = observations(obs, n)?;
        let mut out = vec![0.0f32; n * 4];
        let p = &mut *guard;
        py.detach(|| p.act(&o, &mut out));
        Ok(Array2::from_shape_vec((n, 4), out).expect("n * 4").into_pyarray(py))
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyHistoryFeatures>()?;
    m.add_class::<PyNetworkPolicy>()?;
    Ok(())
}
