//! `propfail._core.BatchEnv`: converts arrays, calls the core batched env with the GIL
//! released, converts back. No physics here.

use crate::errors;
use crate::vehicle::PyVehicle;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use propfail_core::dynamics::Aero;
use propfail_core::env::{
    Autoreset, BatchEnv, Ground, PeriodicStart, RewardWeights, StartDistribution, StartMode, TaskConfig, OBS_DIM,
};
use propfail_core::LostSet;
use pyo3::exceptions::{PyKeyError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn get<'py, T: for<'a> FromPyObjectOwned<'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<T> {
    let v = d.get_item(key)?.ok_or_else(|| PyKeyError::new_err(format!("config is missing '{key}'")))?;
    v.extract::<T>().map_err(|e| PyTypeError::new_err(format!("{key}: {}", Into::<PyErr>::into(e))))
}

fn arr<const N: usize>(d: &Bound<'_, PyDict>, key: &str) -> PyResult<[f64; N]> {
    let v: Vec<f64> = get(d, key)?;
    v.try_into().map_err(|v: Vec<f64>| PyValueError::new_err(format!("{key}: expected {N} values, got {}", v.len())))
}

/// Builds the core task from the dict that `propfail.envs._config` assembles.
fn task_config(d: &Bound<'_, PyDict>) -> PyResult<TaskConfig> {
    let vehicle: PyVehicle = get(d, "vehicle")?;
    let lost: Vec<i64> = get(d, "lost")?;
    let mode = match get::<String>(d, "start")?.as_str() {
        "hover" => StartMode::Hover,
        "periodic" => {
            let p: Bound<PyDict> = get(d, "periodic")?;
            StartMode::Periodic(PeriodicStart {
                omega_body: arr(&p, "omega_body")?,
                primary_axis: arr(&p, "primary_axis")?,
                propeller_speeds: arr(&p, "propeller_speeds")?,
            })
        }
        other => return Err(PyValueError::new_err(format!("start: must be 'hover' or 'periodic', got {other:?}"))),
    };
    let r: Bound<PyDict> = get(d, "reward")?;
    let ground = match get::<String>(d, "ground")?.as_str() {
        "crash" => Ground::Crash,
        "contact" => Ground::Contact { max_landing_speed: get(d, "max_landing_speed")? },
        other => return Err(PyValueError::new_err(format!("ground: must be 'crash' or 'contact', got {other:?}"))),
    };
    let rigid_body = crate::dynamics::parse_rigid_body(&get::<String>(d, "rigid_body")?)?;
    let setpoint: Option<Vec<f64>> = get(d, "setpoint")?;
    let setpoint = match setpoint {
        None => None,
        Some(v) => Some(<[f64; 3]>::try_from(v).map_err(|_| PyValueError::new_err("setpoint: expected 3 values (m)"))?),
    };
    Ok(TaskConfig {
        vehicle: vehicle.inner,
        lost: LostSet::from_propellers(&lost).map_err(errors::param)?,
        failure_time: get(d, "failure_time")?,
        control_dt: get(d, "control_dt")?,
        physics_dt: get(d, "physics_dt")?,
        max_episode_steps: get(d, "max_episode_steps")?,
        start: StartDistribution {
            mode,
            height: get(d, "start_height")?,
            offset: arr(d, "start_offset")?,
            pos_max: get(d, "init_pos_max")?,
            tilt_max: get(d, "init_tilt_max")?,
            rate_max: get(d, "init_rate_max")?,
            vel_max: get(d, "init_vel_max")?,
            yaw_rate: arr(d, "start_yaw_rate")?,
            random_yaw: get(d, "random_yaw")?,
            mass_scale: arr(d, "mass_scale")?,
            inertia_scale: arr(d, "inertia_scale")?,
        },
        setpoint,
        reward: RewardWeights {
            alive: get(&r, "alive")?,
            pos: get(&r, "pos")?,
            vel: get(&r, "vel")?,
            tilt: get(&r, "tilt")?,
            action: get(&r, "action")?,
            crash: get(&r, "crash")?,
            pos_clip: get(&r, "pos_clip")?,
            vel_clip: get(&r, "vel_clip")?,
        },
        bounds: arr(d, "bounds")?,
        max_body_rate: get(d, "max_body_rate")?,
        aero: Aero { linear_drag: get(d, "linear_drag")?, rotational_damping: get(d, "rotational_damping")? },
        rigid_body,
        ground,
    })
}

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

#[pymethods]
impl PyBatchEnv {
    /// `config`: the dict built by `propfail.envs._config.build_config`; env i is seeded with
    /// `seed + i`; `num_threads=None` uses rayon's global pool.
    #[new]
    #[pyo3(signature = (config, num_envs, seed, num_threads=None))]
    fn new(config: &Bound<'_, PyDict>, num_envs: usize, seed: u64, num_threads: Option<usize>) -> PyResult<Self> {
        let cfg = task_config(config)?;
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
    fn step<'py>(&mut self, py: Python<'py>, actions: &Bound<'py, PyAny>, autoreset_mode: &str) -> PyResult<StepArrays<'py>> {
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
    fn step_single<'py>(&mut self, py: Python<'py>, action: &Bound<'py, PyAny>) -> PyResult<(Bound<'py, PyArray1<f32>>, f64, bool, bool, u8)> {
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
