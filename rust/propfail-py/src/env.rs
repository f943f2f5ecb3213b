//! `propfail._core.BatchEnv`: converts arrays, calls the core batched env with the GIL
//! released, converts back. No physics here.

use crate::config::PyEnvConfig;
use crate::convert;
use crate::errors;
use crate::vehicle::PyVehicle;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use propfail_core::dynamics::STATE_DIM;
use propfail_core::env::{limits, obs, Autoreset, BatchEnv, SlotState, OBS_DIM};
use propfail_core::LostSet;
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::sync::{Mutex, MutexGuard, TryLockError};

/// Actions as f64, shape checked: accepts float32 or float64 arrays.
fn actions_f64(a: &Bound<'_, PyAny>, n: usize, single: bool) -> PyResult<Vec<f64>> {
    let mut out = vec![0.0; 4 * n];
    actions_into(a, n, single, &mut out)?;
    Ok(out)
}

/// The actions `a` (shape (4,) when `single`, else (n, 4); float32 or float64) into `out`
/// (4 n values), checked for shape and dtype (finiteness is the core's check). The single env
/// passes a stack array: no allocation per step.
fn actions_into(a: &Bound<'_, PyAny>, n: usize, single: bool, out: &mut [f64]) -> PyResult<()> {
    let expected = || if single { "(4,)".to_string() } else { format!("({n}, 4)") };
    let arr = a.cast::<numpy::PyUntypedArray>().map_err(|_| {
        PyTypeError::new_err(format!("action: expected a numpy array of shape {}, got {}", expected(), a.get_type()))
    })?;
    let shape = arr.shape();
    let ok = if single { shape == [4] } else { shape == [n, 4] };
    if !ok {
        return Err(PyValueError::new_err(format!("action: expected shape {}, got {shape:?}", expected())));
    }
    // The values are copied out at once, with the GIL held: no Rust view of any array of
    // this module outlives a call, so none can be writing this one. That is what a `readonly()`
    // borrow would check, through numpy's shared borrow table, at ~0.1 us of a 2 us single step.
    if let Ok(x) = a.cast::<numpy::PyArrayDyn<f32>>() {
        // SAFETY: see above; no mutable view of `x` exists while it is read.
        for (o, &v) in out.iter_mut().zip(unsafe { x.as_array() }.iter()) {
            *o = v as f64;
        }
        return Ok(());
    }
    if let Ok(x) = a.cast::<numpy::PyArrayDyn<f64>>() {
        // SAFETY: as above.
        for (o, &v) in out.iter_mut().zip(unsafe { x.as_array() }.iter()) {
            *o = v;
        }
        return Ok(());
    }
    Err(PyTypeError::new_err(format!(
        "action: expected dtype float32 or float64 with shape {}, got dtype {}",
        expected(),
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
    /// Locked for every call: a second thread gets a clear error instead of racing (pyo3 would
    /// say only "Already borrowed").
    inner: Mutex<BatchEnv>,
    config: Py<PyEnvConfig>,
    num_threads: Option<usize>,
    /// The truth `step_single` last handed out, as Python tuples: they are immutable, so while
    /// the truth is the same (it changes at a failure, a few times an episode at most) the same
    /// objects go out again instead of eight new floats and two tuples per step.
    truth_tuples: Mutex<Option<TruthTuples>>,
}

struct TruthTuples {
    bits: [u64; 8],
    effectiveness: Py<PyTuple>,
    failure_time: Py<PyTuple>,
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

/// (effectiveness, failure_time), each (num_envs, 4).
type Truth<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// (obs, reward, terminated, truncated, reason code, effectiveness, failure times) of one env;
/// the truth as tuples, immutable, so the env can hand them out without copies.
type SingleStep<'py> = (Bound<'py, PyArray1<f32>>, f64, bool, bool, u8, Py<PyTuple>, Py<PyTuple>);

/// A single env's step keeps the GIL below this many substeps (the cheap, common path);
/// longer steps release it.
const SINGLE_STEP_GIL_SUBSTEPS: u32 = 100;

/// A seed: an integer in [0, 2^64) (no aliasing of larger ones, no bools or strings).
fn seed_arg(obj: &Bound<'_, PyAny>) -> PyResult<u64> {
    convert::count("seed", obj, 0, u64::MAX)
}

fn optional_seed(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<u64>> {
    match obj {
        Some(o) if !o.is_none() => Ok(Some(seed_arg(o)?)),
        _ => Ok(None),
    }
}

fn env_index_arg(obj: &Bound<'_, PyAny>, n: usize) -> PyResult<usize> {
    Ok(convert::count("env_index", obj, 0, n as u64 - 1)? as usize)
}

fn mask_arg(mask: Option<&Bound<'_, PyAny>>, n: usize) -> PyResult<Option<Vec<bool>>> {
    let Some(m) = mask.filter(|m| !m.is_none()) else { return Ok(None) };
    let arr = m
        .cast::<numpy::PyArray1<bool>>()
        .map_err(|_| PyTypeError::new_err(format!("mask: expected a bool array of shape ({n},)")))?;
    let v = arr.readonly().as_array().to_vec();
    if v.len() != n {
        return Err(PyValueError::new_err(format!("mask: expected shape ({n},), got ({},)", v.len())));
    }
    Ok(Some(v))
}

impl PyBatchEnv {
    /// The truth (effectiveness, failure times) as tuples of 4 floats: the last ones handed
    /// out where it has not changed (bit for bit), else new ones, kept for the next step.
    fn truth_tuples(&self, py: Python<'_>, e: [f64; 4], t: [f64; 4]) -> PyResult<(Py<PyTuple>, Py<PyTuple>)> {
        let mut bits = [0u64; 8];
        for (b, v) in bits.iter_mut().zip(e.iter().chain(t.iter())) {
            *b = v.to_bits();
        }
        let mut cache = self
            .truth_tuples
            .lock()
            .map_err(|_| errors::InternalError::new_err("BatchEnv: a previous call panicked"))?;
        if let Some(c) = cache.as_ref().filter(|c| c.bits == bits) {
            return Ok((c.effectiveness.clone_ref(py), c.failure_time.clone_ref(py)));
        }
        let effectiveness = PyTuple::new(py, e)?.unbind();
        let failure_time = PyTuple::new(py, t)?.unbind();
        let out = (effectiveness.clone_ref(py), failure_time.clone_ref(py));
        *cache = Some(TruthTuples { bits, effectiveness, failure_time });
        Ok(out)
    }

    pub(crate) fn lock(&self) -> PyResult<MutexGuard<'_, BatchEnv>> {
        self.inner.try_lock().map_err(|e| match e {
            TryLockError::WouldBlock => PyRuntimeError::new_err(
                "BatchEnv: in use by another thread; one env (or vector env) cannot be stepped or reset \
                 concurrently (give each thread its own env)",
            ),
            TryLockError::Poisoned(_) => {
                errors::InternalError::new_err("BatchEnv: a previous call panicked; the env state is unusable")
            }
        })
    }
}

#[pymethods]
impl PyBatchEnv {
    /// `num_envs` envs of the task `config` (an `EnvConfig`); env i is seeded with `seed + i`;
    /// `num_threads=None` uses rayon's global pool.
    #[new]
    #[pyo3(signature = (config, num_envs, seed, num_threads=None))]
    fn new(
        config: Bound<'_, PyEnvConfig>,
        num_envs: &Bound<'_, PyAny>,
        seed: &Bound<'_, PyAny>,
        num_threads: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        // Checked before anything is allocated (Linux does not reliably refuse a huge one).
        let max = limits::MAX_NUM_ENVS as u64;
        let num_envs = convert::count("num_envs", num_envs, 1, max)? as usize;
        let seed = seed_arg(seed)?;
        let num_threads = match num_threads.filter(|t| !t.is_none()) {
            None => None,
            Some(t) => Some(convert::count("num_threads", t, 1, 1024)? as usize),
        };
        let cfg = config.get().task.clone();
        let inner = errors::guard(|| BatchEnv::new(cfg, num_envs, seed, num_threads).map_err(errors::param))?;
        Ok(PyBatchEnv {
            inner: Mutex::new(inner),
            config: config.unbind(),
            num_threads,
            truth_tuples: Mutex::new(None),
        })
    }

    /// The task's configuration.
    #[getter]
    fn config(&self, py: Python<'_>) -> Py<PyEnvConfig> {
        self.config.clone_ref(py)
    }

    #[getter]
    fn num_envs(&self) -> PyResult<usize> {
        Ok(self.lock()?.num_envs())
    }

    /// Resets all envs (or those in `mask`); returns observations (num_envs, 26) float32.
    /// `seed`: env i restarts from `seed + i`; `seeds`: env i from `seeds[i]` (None: continue).
    /// Every argument is checked before any env changes.
    #[pyo3(signature = (seed=None, mask=None, seeds=None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: Option<&Bound<'py, PyAny>>,
        mask: Option<&Bound<'py, PyAny>>,
        seeds: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let mut env = self.lock()?;
        let n = env.num_envs();
        let mask = mask_arg(mask, n)?;
        let seed = optional_seed(seed)?;
        let per_env: Option<Vec<Option<u64>>> = match seeds.filter(|s| !s.is_none()) {
            None => None,
            Some(list) => {
                if seed.is_some() {
                    return Err(PyTypeError::new_err("reset: give `seed` or `seeds`, not both"));
                }
                let items: Vec<Bound<'py, PyAny>> = list
                    .try_iter()
                    .map_err(|_| PyTypeError::new_err("seed: expected an int or a sequence of ints"))?
                    .collect::<PyResult<_>>()?;
                Some(items.iter().map(|o| optional_seed(Some(o))).collect::<PyResult<_>>()?)
            }
        };
        errors::guard(|| {
            match &per_env {
                Some(s) => env.reset_each(s, mask.as_deref()),
                None => env.reset(seed, mask.as_deref()),
            }
            .map_err(errors::param)
        })?;
        Ok(observe(py, &env))
    }

    /// Current observations (num_envs, 26) float32.
    fn observe<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        Ok(observe(py, &*self.lock()?))
    }

    /// One control period for every env. Returns (obs, reward, terminated, truncated, reason,
    /// reset_mask, final_obs); `final_obs` is None unless autoreset is 'same_step'.
    #[pyo3(signature = (actions, autoreset_mode="next_step"))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        autoreset_mode: &str,
    ) -> PyResult<StepArrays<'py>> {
        let mode = autoreset(autoreset_mode)?;
        let mut guard = self.lock()?;
        let n = guard.num_envs();
        let acts = actions_f64(actions, n, false)?;
        let env = &mut *guard;
        errors::guard(|| py.detach(|| env.step(&acts, mode).map(|_| ())).map_err(errors::param))?;
        let outs = guard.outputs();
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
    /// (obs (26,), reward, terminated, truncated, reason code, effectiveness (4 floats),
    /// failure times (4 floats, s, inf while intact)). Releases the GIL when the step is long
    /// (many substeps).
    fn step_single<'py>(&self, py: Python<'py>, action: &Bound<'py, PyAny>) -> PyResult<SingleStep<'py>> {
        let mut guard = self.lock()?;
        if guard.num_envs() != 1 {
            return Err(PyValueError::new_err("step_single needs num_envs == 1"));
        }
        let mut acts = [0.0; 4];
        actions_into(action, 1, true, &mut acts)?;
        let env = &mut *guard;
        let long = env.config().substeps() >= SINGLE_STEP_GIL_SUBSTEPS;
        let out = errors::guard(|| {
            let mut run = || env.step(&acts, Autoreset::Disabled).map(|o| o[0]);
            if long { py.detach(run) } else { run() }.map_err(errors::param)
        })?;
        let r = out.result;
        let (e, t) = env.slots()[0].flight.truth();
        let (eff, times) = self.truth_tuples(py, e, t)?;
        Ok((PyArray1::from_slice(py, &out.obs), r.reward, r.terminated, r.truncated, r.reason as u8, eff, times))
    }

    /// Full states (num_envs, 17) float64: position, velocity, quaternion (w, x, y, z),
    /// body rates, signed propeller speeds.
    fn states<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let env = self.lock()?;
        let v: Vec<f64> = env.slots().iter().flat_map(|s| s.x.iter().copied()).collect();
        Ok(to_2d(py, v, STATE_DIM))
    }

    /// Overwrites env `env_index`'s full state (17 values, as in `states`).
    fn set_state(&self, env_index: &Bound<'_, PyAny>, state: &Bound<'_, PyAny>) -> PyResult<()> {
        let state: [f64; 17] = convert::array("state", state)?;
        // Magnitudes the observation (float32) and the integrator can take.
        if state.iter().any(|v| !(v.is_finite() && v.abs() <= limits::MAX_DISTANCE)) {
            return Err(PyValueError::new_err(format!(
                "state: every value must be finite with |x| <= {:e}",
                limits::MAX_DISTANCE
            )));
        }
        if state[6..10].iter().all(|q| *q == 0.0) {
            return Err(PyValueError::new_err("state: the quaternion (values 6:10) must not be zero"));
        }
        let mut env = self.lock()?;
        let i = env_index_arg(env_index, env.num_envs())?;
        let slot = env.slot_mut(i).map_err(errors::param)?;
        slot.x.copy_from_slice(&state);
        propfail_core::integrator::normalize_quaternion(&mut slot.x);
        Ok(())
    }

    /// The setpoint each env holds (num_envs, 3) float64, m: the true one, not the observed
    /// position error (which carries sensor noise, drift and delay).
    fn setpoints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let env = self.lock()?;
        let v: Vec<f64> = env.slots().iter().flat_map(|s| s.setpoint).collect();
        Ok(to_2d(py, v, 3))
    }

    /// Simulated time since each env's reset (s).
    fn time<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(Array1::from_iter(self.lock()?.slots().iter().map(|s| s.t)).into_pyarray(py))
    }

    /// Whether each env is resting on the ground (ground='contact').
    fn on_ground<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        Ok(Array1::from_iter(self.lock()?.slots().iter().map(|s| s.on_ground)).into_pyarray(py))
    }

    /// The failure truth of each env, for metrics (never observed by a policy): effectiveness
    /// of each propeller now (num_envs, 4; 1 = intact) and when it last changed (num_envs, 4;
    /// s since the episode start, inf while intact).
    fn truth<'py>(&self, py: Python<'py>) -> PyResult<Truth<'py>> {
        let env = self.lock()?;
        let mut eff = Vec::with_capacity(4 * env.num_envs());
        let mut times = Vec::with_capacity(4 * env.num_envs());
        for s in env.slots() {
            let (e, t) = s.flight.truth();
            eff.extend_from_slice(&e);
            times.extend_from_slice(&t);
        }
        Ok((to_2d(py, eff, 4), to_2d(py, times, 4)))
    }

    /// Each env's (randomised) vehicle of the current episode.
    fn vehicles(&self) -> PyResult<Vec<PyVehicle>> {
        Ok(self.lock()?.slots().iter().map(|s| PyVehicle { inner: s.model.vehicle.clone() }).collect())
    }

    /// Moves the setpoint (m) of one env, or of all when `env_index` is None.
    #[pyo3(signature = (setpoint, env_index=None))]
    fn set_setpoint(&self, setpoint: &Bound<'_, PyAny>, env_index: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let setpoint: [f64; 3] = convert::array("setpoint", setpoint)?;
        if setpoint.iter().any(|v| !(v.is_finite() && v.abs() <= limits::MAX_DISTANCE)) {
            return Err(PyValueError::new_err(format!(
                "setpoint: must be finite with |x| <= {:e} m, got {setpoint:?}",
                limits::MAX_DISTANCE
            )));
        }
        let mut env = self.lock()?;
        let n = env.num_envs();
        let env_index = env_index.filter(|i| !i.is_none()).map(|i| env_index_arg(i, n)).transpose()?;
        match env_index {
            Some(i) => env.slot_mut(i).map_err(errors::param)?.setpoint = setpoint,
            None => {
                for i in 0..env.num_envs() {
                    env.slot_mut(i).map_err(errors::param)?.setpoint = setpoint;
                }
            }
        }
        Ok(())
    }

    /// Rebuilding for pickle and copy: the task, size and thread setting ...
    fn __getnewargs__(&self, py: Python<'_>) -> PyResult<(Py<PyEnvConfig>, usize, u64, Option<usize>)> {
        Ok((self.config.clone_ref(py), self.lock()?.num_envs(), 0, self.num_threads))
    }

    /// ... and every env's state (its random stream included), so a copy continues bit-identically.
    fn __getstate__<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.lock()?.slots().iter().map(|s| slot_state_dict(py, &s.snapshot())).collect()
    }

    fn __setstate__(&self, state: Vec<Bound<'_, PyDict>>) -> PyResult<()> {
        let states: Vec<SlotState> = state.iter().map(slot_state_from).collect::<PyResult<_>>()?;
        self.lock()?.restore(&states).map_err(errors::param)
    }
}

fn slot_state_dict<'py>(py: Python<'py>, s: &SlotState) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("x", s.x.to_vec())?;
    d.set_item("vehicle", PyVehicle { inner: s.vehicle.clone() })?;
    d.set_item("lost_now", s.lost_now.bits())?;
    d.set_item("steps", s.steps)?;
    d.set_item("t", s.t)?;
    d.set_item("setpoint", s.setpoint.to_vec())?;
    d.set_item("rng", &s.rng)?;
    d.set_item("on_ground", s.on_ground)?;
    d.set_item("done", s.done)?;
    d.set_item("flight", &s.flight)?;
    Ok(d)
}

fn slot_state_from(d: &Bound<'_, PyDict>) -> PyResult<SlotState> {
    let item = |k: &str| -> PyResult<Bound<'_, PyAny>> {
        d.get_item(k)?.ok_or_else(|| PyValueError::new_err(format!("state: missing {k:?}")))
    };
    let x: Vec<f64> = item("x")?.extract()?;
    let setpoint: Vec<f64> = item("setpoint")?.extract()?;
    Ok(SlotState {
        x: x.try_into().map_err(|_| PyValueError::new_err("state: x must have 17 values"))?,
        vehicle: item("vehicle")?.extract::<PyVehicle>()?.inner,
        lost_now: LostSet::from_bits(item("lost_now")?.extract()?).map_err(errors::param)?,
        steps: item("steps")?.extract()?,
        t: item("t")?.extract()?,
        setpoint: setpoint.try_into().map_err(|_| PyValueError::new_err("state: setpoint must have 3 values"))?,
        rng: item("rng")?.extract()?,
        on_ground: item("on_ground")?.extract()?,
        done: item("done")?.extract()?,
        flight: item("flight")?.extract()?,
    })
}

fn observe<'py>(py: Python<'py>, env: &BatchEnv) -> Bound<'py, PyArray2<f32>> {
    let mut obs = vec![0f32; env.num_envs() * OBS_DIM];
    env.observe_into(&mut obs);
    to_2d(py, obs, OBS_DIM)
}

fn to_2d<T: numpy::Element>(py: Python<'_>, v: Vec<T>, cols: usize) -> Bound<'_, PyArray2<T>> {
    let rows = v.len() / cols;
    // The length is rows * cols by construction.
    Array2::from_shape_vec((rows, cols), v).expect("rows * cols").into_pyarray(py)
}

/// `array` as float64 broadcast to `shape`: a ValueError naming `name` when it cannot be.
fn broadcast<'py>(name: &str, array: &Bound<'py, PyAny>, shape: (usize, usize), what: &str) -> PyResult<Vec<f64>> {
    let py = array.py();
    let np = py.import("numpy")?;
    let kw = PyDict::new(py);
    kw.set_item("dtype", np.getattr("float64")?)?;
    let a = np.getattr("asarray")?.call((array,), Some(&kw))?;
    let b = np.getattr("broadcast_to")?.call1((&a, shape)).map_err(|_| {
        PyValueError::new_err(format!(
            "{name}: expected {what}, got shape {}",
            a.getattr("shape").and_then(|s| s.repr()).map(|r| r.to_string()).unwrap_or_default()
        ))
    })?;
    let b: numpy::PyReadonlyArray2<'_, f64> = b.extract()?;
    Ok(b.as_array().iter().copied().collect())
}

/// The true observation (n, 26) float32 of true states (n, 17) (`BatchEnv.states()`): position
/// relative to `setpoint` ((3,) or (n, 3)), velocity, the rotation matrix body-to-inertial
/// row-major, body rates, the thrusts kappa_f omega^2 times the true `effectiveness` ((4,) or
/// (n, 4)), the mask zero; nothing clamped. What an ideal sensor shows, whatever the env's
/// sensors and `observe_failure` hide.
#[pyfunction]
pub fn true_obs<'py>(
    py: Python<'py>,
    states: &Bound<'py, PyAny>,
    setpoint: &Bound<'py, PyAny>,
    kappa_f: &Bound<'py, PyAny>,
    effectiveness: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let np = py.import("numpy")?;
    let kw = PyDict::new(py);
    kw.set_item("dtype", np.getattr("float64")?)?;
    let x = np.getattr("asarray")?.call((states,), Some(&kw))?;
    let shape: Vec<usize> = x.getattr("shape")?.extract()?;
    if shape.len() != 2 || shape[1] != STATE_DIM {
        return Err(PyValueError::new_err(format!(
            "states: expected shape (n, {STATE_DIM}), got {}",
            x.getattr("shape")?.repr()?
        )));
    }
    let n = shape[0];
    let x: numpy::PyReadonlyArray2<'_, f64> = x.extract()?;
    let x: Vec<f64> = x.as_array().iter().copied().collect();
    let sp = broadcast("setpoint", setpoint, (n, 3), "shape (3,) or (n, 3)")?;
    let eff = broadcast("effectiveness", effectiveness, (n, 4), "shape (4,) or (n, 4)")?;
    let kf = convert::real("kappa_f", kappa_f)?;
    let mut out = Vec::with_capacity(n * OBS_DIM);
    for i in 0..n {
        let xi: [f64; STATE_DIM] = x[i * STATE_DIM..(i + 1) * STATE_DIM].try_into().expect("a row");
        let spi: [f64; 3] = sp[3 * i..3 * i + 3].try_into().expect("a row");
        let ei: [f64; 4] = eff[4 * i..4 * i + 4].try_into().expect("a row");
        out.extend_from_slice(&obs::true_obs(&xi, &spi, kf, &ei));
    }
    Ok(Array2::from_shape_vec((n, OBS_DIM), out).expect("n rows of OBS_DIM").into_pyarray(py))
}
