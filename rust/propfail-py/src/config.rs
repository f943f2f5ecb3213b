//! `propfail._core.EnvConfig`: the environment keyword arguments, converted strictly, resolved
//! and validated once by the core (`EnvSpec::build`). Python keeps only the Gymnasium glue.

use crate::convert;
use crate::errors;
use crate::vehicle::{self, PyVehicle};
use propfail_core::dynamics::RigidBody;
use propfail_core::env::realism::{
    paper_thrust_loss, FailureCase, FailureEvent, FailureSpec, ObserveFailure, SensorModel, WindModel,
};
use propfail_core::env::spec::DEFAULT_VEHICLE;
use propfail_core::env::{
    EnvSpec, GroundKind, Named, ParamDoc, RewardWeights, StartKind, StartMode, TaskConfig, PARAMETERS,
    REWARD_PARAMETERS,
};
use propfail_core::Vehicle;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

#[pyclass(name = "EnvConfig", module = "propfail._core", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyEnvConfig {
    pub spec: EnvSpec,
    pub task: TaskConfig,
}

fn reward_overrides(w: &mut RewardWeights, obj: &Bound<'_, PyAny>) -> PyResult<()> {
    let d = obj
        .cast::<PyDict>()
        .map_err(|_| PyTypeError::new_err(format!("reward: expected a dict of weights, got {}", obj.get_type())))?;
    for (k, v) in d.iter() {
        let name = convert::text("reward weight name", &k)?;
        let slot = w.get_mut(&name).map_err(errors::param)?;
        *slot = convert::number(&format!("reward[{name:?}]"), &v)?;
    }
    Ok(())
}

fn dict_arg<'py>(name: &str, obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    obj.cast::<PyDict>()
        .cloned()
        .map_err(|_| PyTypeError::new_err(format!("{name}: expected a dict, got {}", obj.get_type())))
}

fn item<'py>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
    Ok(d.get_item(key)?.filter(|v| !v.is_none()))
}

fn known_keys(name: &str, d: &Bound<'_, PyDict>, known: &[&str]) -> PyResult<()> {
    for k in d.keys() {
        let k = convert::text(&format!("{name} key"), &k)?;
        if !known.contains(&k.as_str()) {
            return Err(PyValueError::new_err(format!("{name}: unknown key {k:?}; known: {}", known.join(", "))));
        }
    }
    Ok(())
}

/// `failures`: a list of events `{"time", "propeller" (1..4), "effectiveness"}` or a draw
/// `{"case", "time": [t0, t1], "gap": [g0, g1]}`, a mixture's with optional `"weights"`
/// `{case name: relative weight}` (a case not named keeps weight 1).
/// A mixture's `"weights"` dict, in the order of [`FailureCase::components`] (range checks are
/// the core's).
fn case_weights(case: FailureCase, obj: &Bound<'_, PyAny>) -> PyResult<[f64; 4]> {
    let d = obj
        .cast::<PyDict>()
        .map_err(|_| PyTypeError::new_err("failures['weights']: expected a dict {case name: relative weight}"))?;
    let cases = case.components();
    if cases.is_empty() {
        // Not a mixture: the core's check rejects any weights for it, with the reason.
        return Ok([1.0; 4]);
    }
    let names: Vec<&str> = cases.iter().map(|c| c.name()).collect();
    let mut w = [0.0; 4];
    w[..cases.len()].fill(1.0);
    for (k, v) in d.iter() {
        let k = convert::text("failures['weights'] key", &k)?;
        let Some(i) = names.iter().position(|n| *n == k) else {
            return Err(PyValueError::new_err(format!(
                "failures['weights']: {k:?} is not a case of {:?}; its cases: {}",
                case.name(),
                names.join(", ")
            )));
        };
        w[i] = convert::number(&format!("failures['weights'][{k:?}]"), &v)?;
    }
    Ok(w)
}

fn failures_arg(obj: &Bound<'_, PyAny>) -> PyResult<FailureSpec> {
    if let Ok(d) = obj.cast::<PyDict>() {
        known_keys("failures", d, &["case", "time", "gap", "weights"])?;
        let case = item(d, "case")?.ok_or_else(|| PyValueError::new_err("failures: a draw needs a 'case'"))?;
        let case = FailureCase::from_name(&convert::text("failures['case']", &case)?).map_err(errors::param)?;
        let time = match item(d, "time")? {
            Some(t) => convert::range("failures['time']", &t)?,
            None => return Err(PyValueError::new_err("failures: a draw needs a 'time' range (s)")),
        };
        let gap = match item(d, "gap")? {
            Some(g) => convert::range("failures['gap']", &g)?,
            None if case == FailureCase::Successive => {
                return Err(PyValueError::new_err("failures: 'successive' needs a 'gap' range (s)"))
            }
            None => [0.0, 0.0],
        };
        let weights = match item(d, "weights")? {
            Some(w) => Some(case_weights(case, &w)?),
            None => None,
        };
        return Ok(FailureSpec::Random { case, time, gap, weights });
    }
    if convert::is_text(obj) {
        return Err(PyTypeError::new_err("failures: expected a list of event dicts or a draw dict, got str"));
    }
    let list = obj.try_iter().map_err(|_| {
        PyTypeError::new_err(format!("failures: expected a list of event dicts or a draw dict, got {}", obj.get_type()))
    })?;
    let mut events = Vec::new();
    for (k, e) in list.enumerate() {
        let e = e?;
        let name = format!("failures[{k}]");
        let d = dict_arg(&name, &e)?;
        known_keys(&name, &d, &["time", "propeller", "effectiveness"])?;
        let time = item(&d, "time")?.ok_or_else(|| PyValueError::new_err(format!("{name}: needs a 'time' (s)")))?;
        let prop = item(&d, "propeller")?
            .ok_or_else(|| PyValueError::new_err(format!("{name}: needs a 'propeller' (1..4)")))?;
        let p = convert::count(&format!("{name}['propeller']"), &prop, 1, 4)? as usize;
        let eff = match item(&d, "effectiveness")? {
            Some(v) => convert::number(&format!("{name}['effectiveness']"), &v)?,
            None => 0.0,
        };
        events.push(FailureEvent {
            time: convert::number(&format!("{name}['time']"), &time)?,
            propeller: p - 1,
            effectiveness: eff,
        });
    }
    Ok(FailureSpec::Schedule(events))
}

/// `sensors`: a preset name or a dict of the model's fields (over "ideal", or over the dict's
/// "preset").
fn sensors_arg(obj: &Bound<'_, PyAny>) -> PyResult<SensorModel> {
    let preset = |name: &str| {
        SensorModel::PRESETS.iter().find(|(n, _)| *n == name).map(|(_, m)| *m).ok_or_else(|| {
            let known: Vec<&str> = SensorModel::PRESETS.iter().map(|(n, _)| *n).collect();
            PyValueError::new_err(format!("sensors: unknown preset {name:?}; known: {}", known.join(", ")))
        })
    };
    if convert::is_text(obj) {
        return preset(&convert::text("sensors", obj)?);
    }
    let d = dict_arg("sensors", obj)?;
    let mut m = match item(&d, "preset")? {
        Some(p) => preset(&convert::text("sensors['preset']", &p)?)?,
        None => SensorModel::IDEAL,
    };
    for (k, v) in d.iter() {
        let k = convert::text("sensors key", &k)?;
        if k == "preset" {
            continue;
        }
        let slot = m.get_mut(&k).map_err(errors::param)?;
        *slot = convert::number(&format!("sensors[{k:?}]"), &v)?;
    }
    Ok(m)
}

fn wind_arg(obj: &Bound<'_, PyAny>) -> PyResult<WindModel> {
    let d = dict_arg("wind", obj)?;
    known_keys("wind", &d, &WindModel::FIELDS)?;
    Ok(WindModel {
        mean: match item(&d, "mean")? {
            Some(v) => convert::array("wind['mean']", &v)?,
            None => [0.0; 3],
        },
        gust_std: match item(&d, "gust_std")? {
            Some(v) => convert::number("wind['gust_std']", &v)?,
            None => 0.0,
        },
        gust_time: match item(&d, "gust_time")? {
            Some(v) => convert::number("wind['gust_time']", &v)?,
            None => 1.0,
        },
    })
}

fn thrust_loss_arg(obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    if convert::is_text(obj) {
        return match convert::text("thrust_loss", obj)?.as_str() {
            "paper" => Ok(paper_thrust_loss(&Vehicle::paper())),
            other => {
                Err(PyValueError::new_err(format!("thrust_loss: a coefficient (s^2/rad^2) or 'paper', got {other:?}")))
            }
        };
    }
    convert::number("thrust_loss", obj)
}

/// Sets keyword `name` of `s` from a Python value (None where the keyword is optional).
fn set(s: &mut EnvSpec, name: &str, v: &Bound<'_, PyAny>) -> PyResult<()> {
    let none = v.is_none();
    match name {
        "lost" => s.lost = convert::lost(v)?,
        "failure_time" => s.failure_time = convert::number(name, v)?,
        "vehicle" => s.vehicle = vehicle::from_arg(v)?,
        "f_max" => s.f_max = if none { None } else { Some(convert::range(name, v)?) },
        "failures" => s.failures = if none { None } else { Some(failures_arg(v)?) },
        "observe_failure" => s.observe_failure = convert::named::<ObserveFailure>(v)?,
        "sensors" => s.sensors = sensors_arg(v)?,
        "obs_delay" => s.obs_delay = convert::number(name, v)?,
        "action_delay" => s.action_delay = convert::number(name, v)?,
        "motor_time_scale" => s.motor_time_scale = convert::range(name, v)?,
        "kappa_f_scale" => s.kappa_f_scale = convert::range(name, v)?,
        "arm_length_scale" => s.arm_length_scale = convert::range(name, v)?,
        "com_offset_max" => s.com_offset_max = convert::number(name, v)?,
        "wind" => s.wind = if none { None } else { Some(wind_arg(v)?) },
        "thrust_loss" => s.thrust_loss = thrust_loss_arg(v)?,
        "control_hz" => s.control_hz = convert::number(name, v)?,
        "physics_dt" => s.physics_dt = convert::number(name, v)?,
        "start_height" => s.start_height = convert::number(name, v)?,
        "episode_seconds" => s.episode_seconds = convert::number(name, v)?,
        "max_episode_steps" => {
            s.max_episode_steps = if none { None } else { Some(convert::count(name, v, 1, u32::MAX as u64)?) }
        }
        "setpoint" => s.setpoint = if none { None } else { Some(convert::array(name, v)?) },
        "start" => s.start = convert::named::<StartKind>(v)?,
        "periodic_rho" => s.periodic_rho = convert::number(name, v)?,
        "start_offset" => s.start_offset = convert::array(name, v)?,
        "start_yaw_rate" => s.start_yaw_rate = convert::range(name, v)?,
        "init_pos_max" => s.init_pos_max = convert::number(name, v)?,
        "init_tilt_max" => s.init_tilt_max = convert::number(name, v)?,
        "init_rate_max" => s.init_rate_max = convert::number(name, v)?,
        "init_vel_max" => s.init_vel_max = convert::number(name, v)?,
        "random_yaw" => s.random_yaw = convert::flag(name, v)?,
        "mass_scale" => s.mass_scale = convert::range(name, v)?,
        "inertia_scale" => s.inertia_scale = convert::range(name, v)?,
        "reward" => {
            s.reward = RewardWeights::default();
            if !none {
                reward_overrides(&mut s.reward, v)?;
            }
        }
        "bounds" => s.bounds = convert::array(name, v)?,
        "max_body_rate" => s.max_body_rate = convert::number(name, v)?,
        "linear_drag" => s.linear_drag = convert::number(name, v)?,
        "rotational_damping" => s.rotational_damping = convert::number(name, v)?,
        "rigid_body" => s.rigid_body = convert::named::<RigidBody>(v)?,
        "ground" => s.ground = convert::named::<GroundKind>(v)?,
        "max_landing_speed" => s.max_landing_speed = convert::number(name, v)?,
        other => {
            let known: Vec<&str> = PARAMETERS.iter().map(|p| p.name).collect();
            return Err(PyTypeError::new_err(format!(
                "unexpected keyword argument '{other}'; known: {}",
                known.join(", ")
            )));
        }
    }
    Ok(())
}

/// A range as the user writes it: a value when lo == hi, else (lo, hi).
fn range_value<'py>(py: Python<'py>, r: [f64; 2]) -> PyResult<Bound<'py, PyAny>> {
    if r[0] == r[1] {
        Ok(r[0].into_pyobject(py)?.into_any())
    } else {
        Ok(PyTuple::new(py, r)?.into_any())
    }
}

fn reward_dict<'py>(py: Python<'py>, w: &RewardWeights) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in w.items() {
        d.set_item(k, v)?;
    }
    Ok(d)
}

/// Keyword `name` of `s` as a Python value (what passing it back would reproduce).
fn value<'py>(py: Python<'py>, s: &EnvSpec, name: &str) -> PyResult<Bound<'py, PyAny>> {
    let tuple = |v: &[f64]| -> PyResult<Bound<'py, PyAny>> { Ok(PyTuple::new(py, v)?.into_any()) };
    let f = |v: f64| -> PyResult<Bound<'py, PyAny>> { Ok(v.into_pyobject(py)?.into_any()) };
    Ok(match name {
        "lost" => PyTuple::new(py, s.lost.propellers())?.into_any(),
        "failure_time" => f(s.failure_time)?,
        "vehicle" => Bound::new(py, PyVehicle { inner: s.vehicle.clone() })?.into_any(),
        "f_max" => match s.f_max {
            None => py.None().into_bound(py),
            Some(r) => range_value(py, r)?,
        },
        "failures" => failures_value(py, s.failures.as_ref())?,
        "observe_failure" => s.observe_failure.name().into_pyobject(py)?.into_any(),
        "sensors" => sensors_value(py, &s.sensors)?,
        "obs_delay" => f(s.obs_delay)?,
        "action_delay" => f(s.action_delay)?,
        "motor_time_scale" => range_value(py, s.motor_time_scale)?,
        "kappa_f_scale" => range_value(py, s.kappa_f_scale)?,
        "arm_length_scale" => range_value(py, s.arm_length_scale)?,
        "com_offset_max" => f(s.com_offset_max)?,
        "wind" => match s.wind {
            None => py.None().into_bound(py),
            Some(w) => {
                let d = PyDict::new(py);
                d.set_item("mean", PyTuple::new(py, w.mean)?)?;
                d.set_item("gust_std", w.gust_std)?;
                d.set_item("gust_time", w.gust_time)?;
                d.into_any()
            }
        },
        "thrust_loss" => f(s.thrust_loss)?,
        "control_hz" => f(s.control_hz)?,
        "physics_dt" => f(s.physics_dt)?,
        "start_height" => f(s.start_height)?,
        "episode_seconds" => f(s.episode_seconds)?,
        "max_episode_steps" => s.max_episode_steps.into_pyobject(py)?.into_any(),
        "setpoint" => match s.setpoint {
            None => py.None().into_bound(py),
            Some(p) => tuple(&p)?,
        },
        "start" => s.start.name().into_pyobject(py)?.into_any(),
        "periodic_rho" => f(s.periodic_rho)?,
        "start_offset" => tuple(&s.start_offset)?,
        "start_yaw_rate" => range_value(py, s.start_yaw_rate)?,
        "init_pos_max" => f(s.init_pos_max)?,
        "init_tilt_max" => f(s.init_tilt_max)?,
        "init_rate_max" => f(s.init_rate_max)?,
        "init_vel_max" => f(s.init_vel_max)?,
        "random_yaw" => s.random_yaw.into_pyobject(py)?.to_owned().into_any(),
        "mass_scale" => range_value(py, s.mass_scale)?,
        "inertia_scale" => range_value(py, s.inertia_scale)?,
        "reward" => reward_dict(py, &s.reward)?.into_any(),
        "bounds" => tuple(&s.bounds)?,
        "max_body_rate" => f(s.max_body_rate)?,
        "linear_drag" => f(s.linear_drag)?,
        "rotational_damping" => f(s.rotational_damping)?,
        "rigid_body" => s.rigid_body.name().into_pyobject(py)?.into_any(),
        "ground" => s.ground.name().into_pyobject(py)?.into_any(),
        "max_landing_speed" => f(s.max_landing_speed)?,
        other => unreachable!("undocumented keyword {other}"),
    })
}

fn failures_value<'py>(py: Python<'py>, spec: Option<&FailureSpec>) -> PyResult<Bound<'py, PyAny>> {
    Ok(match spec {
        None => py.None().into_bound(py),
        Some(FailureSpec::Random { case, time, gap, weights }) => {
            let d = PyDict::new(py);
            d.set_item("case", case.name())?;
            d.set_item("time", PyTuple::new(py, time)?)?;
            d.set_item("gap", PyTuple::new(py, gap)?)?;
            if let Some(w) = weights {
                let wd = PyDict::new(py);
                for (c, x) in case.components().iter().zip(w) {
                    wd.set_item(c.name(), x)?;
                }
                d.set_item("weights", wd)?;
            }
            d.into_any()
        }
        Some(FailureSpec::Schedule(events)) => {
            let l = pyo3::types::PyList::empty(py);
            for e in events {
                let d = PyDict::new(py);
                d.set_item("time", e.time)?;
                d.set_item("propeller", e.propeller + 1)?;
                d.set_item("effectiveness", e.effectiveness)?;
                l.append(d)?;
            }
            l.into_any()
        }
    })
}

/// A preset's name when the model is one, else the dict of its fields.
fn sensors_value<'py>(py: Python<'py>, m: &SensorModel) -> PyResult<Bound<'py, PyAny>> {
    if let Some((name, _)) = SensorModel::PRESETS.iter().find(|(_, p)| p == m) {
        return Ok(name.into_pyobject(py)?.into_any());
    }
    let d = PyDict::new(py);
    for (k, v) in SensorModel::FIELDS.iter().zip(m.values()) {
        d.set_item(k, v)?;
    }
    Ok(d.into_any())
}

fn doc_rows<'py>(
    py: Python<'py>,
    docs: &[ParamDoc],
    default: impl Fn(&str) -> PyResult<Bound<'py, PyAny>>,
) -> PyResult<Vec<Bound<'py, PyTuple>>> {
    docs.iter()
        .map(|p| {
            PyTuple::new(
                py,
                [
                    p.name.into_pyobject(py)?.into_any(),
                    default(p.name)?,
                    p.unit.into_pyobject(py)?.into_any(),
                    p.meaning.into_pyobject(py)?.into_any(),
                ],
            )
        })
        .collect()
}

impl PyEnvConfig {
    pub fn from_kwargs(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut spec = EnvSpec::default();
        if let Some(d) = kwargs {
            for (k, v) in d.iter() {
                set(&mut spec, &convert::text("keyword", &k)?, &v)?;
            }
        }
        let task = errors::guard(|| spec.build().map_err(errors::analysis))?;
        Ok(PyEnvConfig { spec, task })
    }
}

#[pymethods]
impl PyEnvConfig {
    /// Validates and resolves the environment keyword arguments (the README's table; see
    /// `EnvConfig.parameters()`). Raises TypeError / ValueError naming the keyword.
    #[new]
    #[pyo3(signature = (**kwargs))]
    fn new(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Self::from_kwargs(kwargs)
    }

    /// (name, default, unit, meaning) of every keyword, from the core.
    #[staticmethod]
    fn parameters(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyTuple>>> {
        let d = EnvSpec::default();
        doc_rows(py, PARAMETERS, |name| match name {
            "vehicle" => Ok(DEFAULT_VEHICLE.into_pyobject(py)?.into_any()),
            "reward" => Ok(py.None().into_bound(py)),
            _ => value(py, &d, name),
        })
    }

    /// (name, default, unit, meaning) of every reward weight, from the core.
    #[staticmethod]
    fn reward_parameters(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyTuple>>> {
        let w = RewardWeights::default();
        let items = w.items();
        doc_rows(py, REWARD_PARAMETERS, |name| {
            let v = items.iter().find(|(n, _)| *n == name).map(|(_, v)| *v).unwrap_or(f64::NAN);
            Ok(v.into_pyobject(py)?.into_any())
        })
    }

    /// The default reward weights (dict, per second).
    #[staticmethod]
    fn default_reward(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        reward_dict(py, &RewardWeights::default())
    }

    /// Every keyword with its value (defaults filled in): `EnvConfig(**cfg.kwargs())` == cfg.
    fn kwargs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for p in PARAMETERS {
            d.set_item(p.name, value(py, &self.spec, p.name)?)?;
        }
        Ok(d)
    }

    /// The vehicle, `f_max` applied.
    #[getter]
    fn vehicle(&self) -> PyVehicle {
        PyVehicle { inner: self.task.vehicle.clone() }
    }
    /// Lost propellers (1-based, ascending).
    #[getter]
    fn lost<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.task.lost.propellers())
    }
    /// Failure time (s).
    #[getter]
    fn failure_time(&self) -> f64 {
        self.task.failure_time
    }
    /// Control rate (Hz).
    #[getter]
    fn control_hz(&self) -> f64 {
        self.spec.control_hz
    }
    /// Control period (s).
    #[getter]
    fn control_dt(&self) -> f64 {
        self.task.control_dt
    }
    /// RK4 step (s).
    #[getter]
    fn physics_dt(&self) -> f64 {
        self.task.physics_dt
    }
    /// RK4 steps per env step.
    #[getter]
    fn substeps(&self) -> u32 {
        self.task.substeps()
    }
    /// Env steps before truncation.
    #[getter]
    fn max_episode_steps(&self) -> u32 {
        self.task.max_episode_steps
    }
    /// 'hover' or 'periodic'.
    #[getter]
    fn start(&self) -> &'static str {
        self.spec.start.name()
    }
    /// Start height (m).
    #[getter]
    fn start_height(&self) -> f64 {
        self.task.start.height
    }
    /// The setpoint (m), resolved.
    #[getter]
    fn setpoint(&self) -> (f64, f64, f64) {
        let p = self.task.setpoint();
        (p[0], p[1], p[2])
    }
    /// Half-widths of the bounding box (m).
    #[getter]
    fn bounds(&self) -> (f64, f64, f64) {
        let b = self.task.bounds;
        (b[0], b[1], b[2])
    }
    /// Divergence limit on |omega_body| (rad/s).
    #[getter]
    fn max_body_rate(&self) -> f64 {
        self.task.max_body_rate
    }
    /// The reward weights in use (dict).
    #[getter]
    fn reward<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        reward_dict(py, &self.task.reward)
    }
    /// 'paper' or 'exact'.
    #[getter]
    fn rigid_body(&self) -> &'static str {
        self.spec.rigid_body.name()
    }
    /// 'crash' or 'contact'.
    #[getter]
    fn ground(&self) -> &'static str {
        self.spec.ground.name()
    }
    /// Whether any propeller can fail in an episode of this task (else the failure truth is
    /// constant: every propeller intact).
    #[getter]
    fn can_fail(&self) -> bool {
        match &*self.task.failures() {
            propfail_core::env::realism::FailureSpec::Schedule(e) => !e.is_empty(),
            propfail_core::env::realism::FailureSpec::Random { .. } => true,
        }
    }
    /// The periodic start, solved by the core: (omega_body rad/s, primary_axis, signed
    /// propeller speeds rad/s), or None for a hover start.
    #[getter]
    #[allow(clippy::type_complexity)]
    fn periodic_start(&self) -> Option<([f64; 3], [f64; 3], [f64; 4])> {
        match self.task.start.mode {
            StartMode::Hover => None,
            StartMode::Periodic(p) => Some((p.omega_body, p.primary_axis, p.propeller_speeds)),
        }
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let d = EnvSpec::default();
        let mut parts = Vec::new();
        for p in PARAMETERS {
            let v = value(py, &self.spec, p.name)?;
            if !v.eq(value(py, &d, p.name)?)? {
                parts.push(format!("{}={}", p.name, v.repr()?));
            }
        }
        Ok(format!("EnvConfig({})", parts.join(", ")))
    }

    /// Pickling and copying rebuild from the keywords.
    fn __getnewargs_ex__<'py>(&self, py: Python<'py>) -> PyResult<((), Bound<'py, PyDict>)> {
        Ok(((), self.kwargs(py)?))
    }
}
