//! `propfail._core.BatchEnv`: converts arrays, calls the core batched env with the GIL
//! released, converts back. No physics here.

use crate::config::PyEnvConfig;
use crate::errors;
use crate::vehicle::PyVehicle;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use propfail_core::env::{Autoreset, BatchEnv, OBS_DIM};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// Actions as f64, shape checked: accepts float32 or float64 arrays.
fn actions_f64(a: &Bound<'_, PyAny>, n: usize, single: bool) -> PyResult<Vec<f64>> {
    let expected = if single { "(4,)".to_string() } else { format!("({n}, 4)") };
    let arr = a
        .cast::<numpy::PyUntypedArray>()
        .map_err(|_| PyValueError::new_err(format!("action: expected a numpy array of shape {expected}")))?;
    let shape = arr.shape().to_vec();
    let ok = if single { shape == [4] } else { shape == [n, 4] };
    if !ok {
        return Err(PyValueError::new_err(format!("action: expected shape {expected}, got {shape:?}")));
    }
    if let Ok(x) = a.cast::<numpy::PyArrayDyn<f32>>() {
        let ro = x.readonly();
        return Ok(ro.as_array().iter().map(|&v| v as f64).collect());
    }
    if let Ok(x) = a.cast::<numpy::PyArrayDyn<f64>>() {
        let ro = x.readonly();
        return Ok(ro.as_array().iter().copied().collect());
    }
    Err(PyValueError::new_err(format!(
        "action: expected dtype float32 or float64 with shape {expected}, got dtype {}",
        arr.dtype()
    )))
}

fn autoreset(mode: &str) -> PyResult<Autoreset> {
    match mode {
        "next_step" => Ok(Autoreset::NextStep),
        "same_step" => Ok(Autoreset::SameStep),
        "disabled" => Ok(Autoreset::Disabled),
        other => Err(PyValueError::new_err(format!(
            "autoreset_mode: must be 'next_step', 'same_step' or 'disabled', got {other:?}"
        ))),
    }
}

#[pyclass(name = "BatchEnv", module = "propfail._core")]
pub struct PyBatchEnv {
    inner: BatchEnv,
}

type StepArrays<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<u8>>,
    Bound<'py, PyArray1<bool>>,
    Option<Bound<'py, PyArray2<f32>>>,
);

/// (obs, reward, terminated, truncated, reason code) of one env.
type SingleStep<'py> = (Bound<'py, PyArray1<f32>>, f64, bool, bool, u8);

#[pymethods]
impl PyBatchEnv {
    /// `num_envs` envs of the task `config` (an `EnvConfig`); env i is seeded with `seed + i`;
    /// `num_threads=None` uses rayon's global pool.
    #[new]
    #[pyo3(signature = (config, num_envs, seed, num_threads=None))]
    fn new(config: PyRef<'_, PyEnvConfig>, num_envs: usize, seed: u64, num_threads: Option<usize>) -> PyResult<Self> {
        let cfg = config.task.clone();
        Ok(PyBatchEnv { inner: BatchEnv::new(cfg, num_envs, seed, num_threads).map_err(errors::param)? })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }

    /// Resets all envs (or those in `mask`); returns observations (num_envs, 26) float32.
    #[pyo3(signature = (seed=None, mask=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        mask: Option<PyReadonlyArray1<'py, bool>>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let mask: Option<Vec<bool>> = mask.map(|m| m.as_array().to_vec());
        self.inner.reset(seed, mask.as_deref()).map_err(errors::param)?;
        Ok(self.observe(py))
    }

    /// Current observations (num_envs, 26) float32.
    fn observe<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        let mut obs = vec![0f32; self.inner.num_envs() * OBS_DIM];
        self.inner.observe_into(&mut obs);
        to_2d(py, obs, OBS_DIM)
    }

    /// One control period for every env. Returns (obs, reward, terminated, truncated, reason,
    /// reset_mask, final_obs); `final_obs` is None unless autoreset is 'same_step'.
    #[pyo3(signature = (actions, autoreset_mode="next_step"))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        autoreset_mode: &str,
    ) -> PyResult<StepArrays<'py>> {
        let mode = autoreset(autoreset_mode)?;
        let n = self.inner.num_envs();
        let acts = actions_f64(actions, n, false)?;
        let inner = &mut self.inner;
        py.detach(|| inner.step(&acts, mode).map(|_| ())).map_err(errors::param)?;
        let outs = self.inner.outputs();
        let mut obs = Vec::with_capacity(n * OBS_DIM);
        let mut fin = if mode == Autoreset::SameStep { Some(vec![0f32; n * OBS_DIM]) } else { None };
        for (i, o) in outs.iter().enumerate() {
            obs.extend_from_slice(&o.obs);
            if let (Some(f), true) = (fin.as_mut(), o.reset) {
                f[i * OBS_DIM..(i + 1) * OBS_DIM].copy_from_slice(&o.final_obs);
            }
        }
        let col = |f: &dyn Fn(&propfail_core::env::EnvOutput) -> f64| Array1::from_iter(outs.iter().map(f));
        let reward = col(&|o| o.result.reward).into_pyarray(py);
        let term = Array1::from_iter(outs.iter().map(|o| o.result.terminated)).into_pyarray(py);
        let trunc = Array1::from_iter(outs.iter().map(|o| o.result.truncated)).into_pyarray(py);
        let reason = Array1::from_iter(outs.iter().map(|o| o.result.reason as u8)).into_pyarray(py);
        let reset = Array1::from_iter(outs.iter().map(|o| o.reset)).into_pyarray(py);
        Ok((to_2d(py, obs, OBS_DIM), reward, term, trunc, reason, reset, fin.map(|f| to_2d(py, f, OBS_DIM))))
    }

    /// Fast path of a single env (num_envs == 1, no autoreset): action (4,) ->
    /// (obs (26,), reward, terminated, truncated, reason code).
    fn step_single<'py>(&mut self, py: Python<'py>, action: &Bound<'py, PyAny>) -> PyResult<SingleStep<'py>> {
        if self.inner.num_envs() != 1 {
            return Err(PyValueError::new_err("step_single needs num_envs == 1"));
        }
        let acts = actions_f64(action, 1, true)?;
        let out = self.inner.step(&acts, Autoreset::Disabled).map_err(errors::param)?[0];
        let r = out.result;
        Ok((PyArray1::from_slice(py, &out.obs), r.reward, r.terminated, r.truncated, r.reason as u8))
    }

    /// Full states (num_envs, 17) float64: position, velocity, quaternion (w, x, y, z),
    /// body rates, signed propeller speeds.
    fn states<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let v: Vec<f64> = self.inner.slots().iter().flat_map(|s| s.x.iter().copied()).collect();
        to_2d(py, v, 17)
    }

    /// Overwrites env `env_index`'s full state (17 values, as in `states`).
    fn set_state(&mut self, env_index: usize, state: Vec<f64>) -> PyResult<()> {
        if state.len() != 17 || state.iter().any(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!("state: expected 17 finite values, got {}", state.len())));
        }
        let slot = self.inner.slot_mut(env_index).map_err(errors::param)?;
        slot.x.copy_from_slice(&state);
        propfail_core::integrator::normalize_quaternion(&mut slot.x);
        Ok(())
    }

    /// Simulated time since each env's reset (s).
    fn time<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from_iter(self.inner.slots().iter().map(|s| s.t)).into_pyarray(py)
    }

    /// Whether each env is resting on the ground (ground='contact').
    fn on_ground<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        Array1::from_iter(self.inner.slots().iter().map(|s| s.on_ground)).into_pyarray(py)
    }

    /// Each env's (randomised) vehicle of the current episode.
    fn vehicles(&self) -> Vec<PyVehicle> {
        self.inner.slots().iter().map(|s| PyVehicle { inner: s.model.vehicle.clone() }).collect()
    }

    /// Moves the setpoint (m) of one env, or of all when `env_index` is None.
    #[pyo3(signature = (setpoint, env_index=None))]
    fn set_setpoint(&mut self, setpoint: [f64; 3], env_index: Option<usize>) -> PyResult<()> {
        if setpoint.iter().any(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!("setpoint: must be finite, got {setpoint:?}")));
        }
        match env_index {
            Some(i) => self.inner.slot_mut(i).map_err(errors::param)?.setpoint = setpoint,
            None => {
                for i in 0..self.inner.num_envs() {
                    self.inner.slot_mut(i).map_err(errors::param)?.setpoint = setpoint;
                }
            }
        }
        Ok(())
    }
}

fn to_2d<T: numpy::Element>(py: Python<'_>, v: Vec<T>, cols: usize) -> Bound<'_, PyArray2<T>> {
    let rows = v.len() / cols;
    // The length is rows * cols by construction.
    Array2::from_shape_vec((rows, cols), v).expect("rows * cols").into_pyarray(py)
}
