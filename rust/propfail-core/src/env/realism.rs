//! Flight as it happens: failures at any time (partial or complete, successive, drawn over the
//! vehicle's symmetry), sensors (noise, bias, drift, gyro range), latency, wind gusts and thrust
//! lost at high body rates. Every option defaults to off, and off leaves the paper's model and
//! the existing episodes bit for bit unchanged (their random draws come from a second stream).

use crate::error::ParamError;
use crate::failure::LostSet;
use rand::RngExt;
use rand_pcg::Pcg64Mcg;

/// At most this many failure events per episode.
pub const MAX_EVENTS: usize = 8;

/// One failure: from `time` (s) on, propeller `propeller` (0-based) gives `effectiveness`
/// (0 = complete loss, 1 = intact) of its thrust and reaction torque.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FailureEvent {
    pub time: f64,
    pub propeller: usize,
    pub effectiveness: f64,
}

/// Which failures a random draw produces, over the vehicle's symmetry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FailureCase {
    /// One propeller, uniform over the four.
    AnyOne,
    /// An opposing pair, (1, 3) or (2, 4).
    AnyOpposingPair,
    /// Three propellers: the one left running uniform over the four.
    AnyThree,
    /// One propeller, then the opposite one, then one of the other two, each `gap` apart.
    Successive,
    /// `AnyOne` or `AnyOpposingPair`, half the episodes each: every case a 3.8 N vehicle can
    /// hold, for one policy that is not told which.
    AnyOneOrPair,
    /// `AnyOne`, `AnyOpposingPair`, `AnyThree` or `Successive`, a quarter of the episodes each.
    Any,
}

impl FailureCase {
    pub const NAMES: [(&'static str, FailureCase); 6] = [
        ("any-one", FailureCase::AnyOne),
        ("any-opposing-pair", FailureCase::AnyOpposingPair),
        ("any-three", FailureCase::AnyThree),
        ("successive", FailureCase::Successive),
        ("any-one-or-pair", FailureCase::AnyOneOrPair),
        ("any", FailureCase::Any),
    ];

    pub fn from_name(name: &str) -> Result<Self, ParamError> {
        Self::NAMES.iter().find(|(n, _)| *n == name).map(|(_, c)| *c).ok_or_else(|| {
            let known: Vec<&str> = Self::NAMES.iter().map(|(n, _)| *n).collect();
            ParamError::new("failures", format!("unknown case {name:?}; known: {}", known.join(", ")))
        })
    }

    pub fn name(self) -> &'static str {
        Self::NAMES.iter().find(|(_, c)| *c == self).map(|(n, _)| *n).unwrap_or("?")
    }

    /// The single cases a mixture draws from (empty for a single case).
    pub fn components(self) -> &'static [FailureCase] {
        use FailureCase::*;
        match self {
            AnyOneOrPair => &[AnyOne, AnyOpposingPair],
            Any => &[AnyOne, AnyOpposingPair, AnyThree, Successive],
            AnyOne | AnyOpposingPair | AnyThree | Successive => &[],
        }
    }
}

/// The failures of an episode.
#[derive(Clone, Debug, PartialEq)]
pub enum FailureSpec {
    /// The same events every episode (the `lost` / `failure_time` shorthand gives one at
    /// `failure_time` per lost propeller, effectiveness 0).
    Schedule(Vec<FailureEvent>),
    /// Drawn per episode: the first failure uniform in `time` (s), later ones `gap` (s) apart.
    /// A mixture's case is drawn with `weights` (relative, one per [`FailureCase::components`]
    /// entry, the rest 0; `None`: equal shares). Each failing propeller keeps `effectiveness`
    /// of its thrust (uniform in the range per propeller; [0, 0]: a complete loss).
    Random { case: FailureCase, time: [f64; 2], gap: [f64; 2], weights: Option<[f64; 4]>, effectiveness: [f64; 2] },
}

/// The case of a mixture that a uniform draw `u` in [0, 1) picks: the first whose cumulative
/// weight exceeds `u` times the total. Equal weights (`None`) give exactly the case
/// `floor(u n)`, as mixtures drew before they had weights (u n and the sums are exact).
fn pick(u: f64, cases: &[FailureCase], weights: Option<&[f64; 4]>) -> FailureCase {
    let n = cases.len();
    let w = |k: usize| weights.map_or(1.0, |w| w[k]);
    let total: f64 = (0..n).map(w).sum();
    let target = u * total;
    let mut cum = 0.0;
    for (k, c) in cases.iter().enumerate() {
        cum += w(k);
        if target < cum {
            return *c;
        }
    }
    // Rounding at the top end: the last case with a weight.
    *(0..n).rev().find(|&k| w(k) > 0.0).map(|k| &cases[k]).unwrap_or(&cases[n - 1])
}

impl FailureSpec {
    /// The `lost` / `failure_time` shorthand.
    pub fn from_lost(lost: LostSet, failure_time: f64) -> Self {
        FailureSpec::Schedule(
            (0..4)
                .filter(|&i| lost.is_lost(i))
                .map(|propeller| FailureEvent { time: failure_time, propeller, effectiveness: 0.0 })
                .collect(),
        )
    }

    /// The events of a schedule in the order an episode applies them: by time, stable for
    /// equal times.
    fn in_time_order(events: &[FailureEvent]) -> Vec<FailureEvent> {
        let mut v = events.to_vec();
        v.sort_by(|a, b| a.time.total_cmp(&b.time));
        v
    }

    /// Each propeller's effectiveness after the whole schedule (events in time order).
    pub fn final_effectiveness(events: &[FailureEvent]) -> [f64; 4] {
        let mut eff = [1.0; 4];
        for e in Self::in_time_order(events) {
            if e.propeller < 4 {
                eff[e.propeller] = e.effectiveness;
            }
        }
        eff
    }

    /// Whether a draw can give successive failures (`successive`, or `any` unless its weights
    /// give `successive` 0).
    pub fn can_draw_successive(&self) -> bool {
        match self {
            FailureSpec::Schedule(_) => false,
            FailureSpec::Random { case, weights, .. } => match case {
                FailureCase::Successive => true,
                c => c
                    .components()
                    .iter()
                    .enumerate()
                    .any(|(k, x)| *x == FailureCase::Successive && weights.is_none_or(|w| w[k] > 0.0)),
            },
        }
    }

    pub fn validate(&self) -> Result<(), ParamError> {
        let time_ok = |t: f64| t.is_finite() && (0.0..=1e6).contains(&t);
        match self {
            FailureSpec::Schedule(events) => {
                if events.len() > MAX_EVENTS {
                    return Err(ParamError::new(
                        "failures",
                        format!("at most {MAX_EVENTS} events, got {}", events.len()),
                    ));
                }
                for e in events {
                    if !time_ok(e.time) {
                        return Err(ParamError::new("failures", format!("time must be in [0, 1e6] s, got {}", e.time)));
                    }
                    if e.propeller > 3 {
                        return Err(ParamError::new(
                            "failures",
                            format!("propeller must be in 1..4, got {}", e.propeller + 1),
                        ));
                    }
                    if !(e.effectiveness.is_finite() && (0.0..=1.0).contains(&e.effectiveness)) {
                        return Err(ParamError::new(
                            "failures",
                            format!("effectiveness must be in [0, 1], got {}", e.effectiveness),
                        ));
                    }
                }
                // A failure is permanent: in time order (as the episode applies them), no event
                // raises a propeller's effectiveness back (a "restore" would leave the propeller
                // stopped while the effectiveness said otherwise).
                let mut eff = [1.0; 4];
                for e in Self::in_time_order(events) {
                    let before = eff[e.propeller];
                    if e.effectiveness > before {
                        return Err(ParamError::new(
                            "failures",
                            format!(
                                "a failure is permanent: the event at {} s raises propeller {}'s effectiveness from {} \
                                 to {} (events in time order may only lower it)",
                                crate::error::py_float(e.time),
                                e.propeller + 1,
                                crate::error::py_float(before),
                                crate::error::py_float(e.effectiveness)
                            ),
                        ));
                    }
                    eff[e.propeller] = e.effectiveness;
                }
                // Four propellers lost at once leave nothing to fly with: the same rule as `lost`
                // (losses being permanent, the end of the schedule is its worst point in time).
                if eff.iter().all(|&x| x == 0.0) {
                    return Err(ParamError::new("failures", "at most three propellers can be lost completely"));
                }
            }
            FailureSpec::Random { case, time, gap, weights, effectiveness: e } => {
                if !(e[0].is_finite() && e[1].is_finite() && 0.0 <= e[0] && e[0] <= e[1] && e[1] < 1.0) {
                    return Err(ParamError::new(
                        "failures",
                        format!("effectiveness must be a range [lo, hi] with 0 <= lo <= hi < 1, got {e:?}"),
                    ));
                }
                if let Some(w) = weights {
                    let n = case.components().len();
                    if n == 0 {
                        return Err(ParamError::new(
                            "failures",
                            format!("weights apply to a mixture (any-one-or-pair, any), not to {:?}", case.name()),
                        ));
                    }
                    if !w.iter().all(|x| x.is_finite() && *x >= 0.0) || w[n..].iter().any(|&x| x != 0.0) {
                        return Err(ParamError::new(
                            "failures",
                            format!("weights must be finite and >= 0, one per case of {:?}, got {w:?}", case.name()),
                        ));
                    }
                    let total: f64 = w.iter().sum();
                    if !(total > 0.0 && total.is_finite()) {
                        return Err(ParamError::new("failures", format!("weights must not all be 0, got {w:?}")));
                    }
                }
                for (what, r) in [("time", time), ("gap", gap)] {
                    if !(time_ok(r[0]) && time_ok(r[1]) && r[0] <= r[1]) {
                        return Err(ParamError::new(
                            "failures",
                            format!("{what} must be a range [lo, hi] with 0 <= lo <= hi <= 1e6 s, got {r:?}"),
                        ));
                    }
                }
                // Successive failures `gap` apart: a gap of 0 would lose three at once.
                if self.can_draw_successive() && !(gap[0] > 0.0) {
                    return Err(ParamError::new(
                        "failures",
                        format!(
                            "case {:?} draws successive failures: 'gap' must be a range (s) with 0 < lo <= hi, got \
                             {gap:?} (no default: give the time between failures)",
                            case.name()
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// This episode's events, in time order (stable for equal times).
    pub fn draw(&self, rng: &mut Pcg64Mcg) -> ([FailureEvent; MAX_EVENTS], usize) {
        // Unused slots never come due (f64::MAX, not infinity: the state pickles as JSON).
        let none = FailureEvent { time: f64::MAX, propeller: 0, effectiveness: 1.0 };
        let mut out = [none; MAX_EVENTS];
        let n = match self {
            FailureSpec::Schedule(events) => {
                out[..events.len()].copy_from_slice(events);
                out[..events.len()].sort_by(|a, b| a.time.total_cmp(&b.time));
                events.len()
            }
            FailureSpec::Random { case, time, gap, weights, effectiveness } => {
                let u = |rng: &mut Pcg64Mcg, lo: f64, hi: f64| lo + (hi - lo) * rng.random::<f64>();
                let t0 = u(rng, time[0], time[1]);
                let first = (rng.random::<f64>() * 4.0) as usize % 4;
                let other = |k: usize| (first + 1 + 2 * k) % 4; // the two side propellers
                let side = (rng.random::<f64>() * 2.0) as usize % 2;
                let ev = |t: f64, p: usize| FailureEvent { time: t, propeller: p, effectiveness: 0.0 };
                // A mixture draws its case after the draws every case makes, so that the
                // single cases' episodes are what they were before mixtures existed.
                let cases = case.components();
                let case = if cases.is_empty() { *case } else { pick(rng.random::<f64>(), cases, weights.as_ref()) };
                use FailureCase::*;
                let props: Vec<(f64, usize)> = match case {
                    FailureCase::AnyOne => vec![(t0, first)],
                    FailureCase::AnyOpposingPair => vec![(t0, first), (t0, (first + 2) % 4)],
                    FailureCase::AnyThree => (0..4).filter(|&p| p != first).map(|p| (t0, p)).collect(),
                    FailureCase::Successive => {
                        let t1 = t0 + u(rng, gap[0], gap[1]);
                        let t2 = t1 + u(rng, gap[0], gap[1]);
                        vec![(t0, first), (t1, (first + 2) % 4), (t2, other(side))]
                    }
                    AnyOneOrPair | Any => unreachable!("a mixture picks a single case above"),
                };
                for (k, (t, p)) in props.iter().enumerate() {
                    out[k] = ev(*t, *p);
                }
                // Partial failures draw last (and only from a range), so that complete losses
                // draw what they drew before partial ones existed.
                if effectiveness[0] != effectiveness[1] {
                    for e in out[..props.len()].iter_mut() {
                        e.effectiveness = u(rng, effectiveness[0], effectiveness[1]);
                    }
                } else {
                    out[..props.len()].iter_mut().for_each(|e| e.effectiveness = effectiveness[0]);
                }
                props.len()
            }
        };
        (out, n)
    }
}

/// What the observation reveals of a failure (`observe_failure`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ObserveFailure {
    /// The lost mask shows the lost fraction 1 - e of each propeller.
    #[default]
    Mask,
    /// Nothing: the mask reads 0 and the thrust channels report the motor model's thrust as if
    /// the propeller were intact (what a speed controller's telemetry gives).
    Hidden,
}

impl ObserveFailure {
    pub const NAMES: [(&'static str, ObserveFailure); 2] =
        [("mask", ObserveFailure::Mask), ("none", ObserveFailure::Hidden)];
}

/// Measurement model of the observation (all standard deviations per control step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorModel {
    /// White position noise (m).
    pub pos_std: f64,
    /// Position drift: a random walk of this std per sqrt(s) (m/sqrt(s)), onboard estimation.
    pub pos_drift: f64,
    /// White velocity noise (m/s).
    pub vel_std: f64,
    /// Attitude noise: a random body-frame rotation with this std per axis (rad).
    pub att_std: f64,
    /// White gyro noise (rad/s).
    pub gyro_std: f64,
    /// Gyro bias, constant per episode, drawn with this std per axis (rad/s).
    pub gyro_bias_std: f64,
    /// Gyro bias random walk (rad/s per sqrt(s)).
    pub gyro_bias_walk: f64,
    /// Gyro full scale (rad/s): readings saturate there; infinity for none.
    pub gyro_range: f64,
}

impl SensorModel {
    /// Perfect state.
    pub const IDEAL: SensorModel = SensorModel {
        pos_std: 0.0,
        pos_drift: 0.0,
        vel_std: 0.0,
        att_std: 0.0,
        gyro_std: 0.0,
        gyro_bias_std: 0.0,
        gyro_bias_walk: 0.0,
        gyro_range: f64::INFINITY,
    };

    /// A motion-capture arena like the paper's test bed: sub-millimetre position and
    /// milliradian attitude (Vicon; Merriaux et al. 2017), velocity from differencing at
    /// 100-200 Hz (~1 cm/s), a MEMS gyro (MPU-6000: 0.05 deg/s RMS at 100 Hz, turn-on bias
    /// ~0.5 deg/s, RotorS' ADIS16448 bias walk); no saturation modelled (a +-4000 deg/s part).
    pub const MOCAP: SensorModel = SensorModel {
        pos_std: 1e-3,
        pos_drift: 0.0,
        vel_std: 0.01,
        att_std: 1e-3,
        gyro_std: 1e-3,
        gyro_bias_std: 8.7e-3,
        gyro_bias_walk: 3.9e-5,
        gyro_range: f64::INFINITY,
    };

    /// Onboard estimation (VIO / optical flow as in PX4 EKF2's noise floors): 5 cm position
    /// noise with 2 cm/sqrt(s) drift, 5 cm/s velocity, 10 mrad attitude, and a gyro that
    /// saturates at the common MEMS full scale of +-2000 deg/s = 34.9 rad/s (MPU-6000, BMI088),
    /// below the 36 rad/s of the three-lost hold; BMI055-class noise.
    pub const ONBOARD: SensorModel = SensorModel {
        pos_std: 0.05,
        pos_drift: 0.02,
        vel_std: 0.05,
        att_std: 0.01,
        gyro_std: 3e-3,
        gyro_bias_std: 8.7e-3,
        gyro_bias_walk: 3.9e-5,
        gyro_range: 34.9,
    };

    pub const PRESETS: [(&'static str, SensorModel); 3] =
        [("ideal", SensorModel::IDEAL), ("mocap", SensorModel::MOCAP), ("onboard", SensorModel::ONBOARD)];

    /// Names of the fields (the `sensors` dict's keys).
    pub const FIELDS: [&'static str; 8] =
        ["pos_std", "pos_drift", "vel_std", "att_std", "gyro_std", "gyro_bias_std", "gyro_bias_walk", "gyro_range"];

    pub fn get_mut(&mut self, name: &str) -> Result<&mut f64, ParamError> {
        Ok(match name {
            "pos_std" => &mut self.pos_std,
            "pos_drift" => &mut self.pos_drift,
            "vel_std" => &mut self.vel_std,
            "att_std" => &mut self.att_std,
            "gyro_std" => &mut self.gyro_std,
            "gyro_bias_std" => &mut self.gyro_bias_std,
            "gyro_bias_walk" => &mut self.gyro_bias_walk,
            "gyro_range" => &mut self.gyro_range,
            other => {
                return Err(ParamError::new(
                    "sensors",
                    format!("unknown field {other:?}; known: {}", Self::FIELDS.join(", ")),
                ))
            }
        })
    }

    pub fn values(&self) -> [f64; 8] {
        let s = self;
        [s.pos_std, s.pos_drift, s.vel_std, s.att_std, s.gyro_std, s.gyro_bias_std, s.gyro_bias_walk, s.gyro_range]
    }

    pub fn is_ideal(&self) -> bool {
        *self == SensorModel::IDEAL
    }

    pub fn validate(&self) -> Result<(), ParamError> {
        for (name, v) in Self::FIELDS.iter().zip(self.values()) {
            let ok =
                if *name == "gyro_range" { v > 0.0 && !v.is_nan() } else { v.is_finite() && (0.0..=1e3).contains(&v) };
            if !ok {
                return Err(ParamError::new(
                    "sensors",
                    format!("{name} must be finite and in [0, 1e3] (gyro_range > 0), got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// Wind: a mean plus gusts, each world axis an Ornstein-Uhlenbeck process (the first-order
/// Dryden filter at a fixed airspeed: correlation time `gust_time`, stationary std `gust_std`,
/// per axis x, y, z; sampled exactly at the control rate and held over the substeps); it acts
/// through `linear_drag` on the air-relative velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindModel {
    pub mean: [f64; 3],
    pub gust_std: [f64; 3],
    pub gust_time: [f64; 3],
}

/// MIL-F-8785C's turbulence levels by the wind at 20 ft, W20 (m/s): light 15 kt, moderate
/// 30 kt, severe 45 kt.
pub const TURBULENCE_W20: [(&str, f64); 3] = [("light", 7.716), ("moderate", 15.433), ("severe", 23.150)];

/// The slowest airspeed (m/s) that carries the frozen Dryden field past a hovering vehicle
/// (rotorpy fixes 1 m/s); the model itself does not hold for hover, this keeps it finite.
pub const DRYDEN_MIN_AIRSPEED: f64 = 1.0;

impl WindModel {
    pub const FIELDS: [&'static str; 5] = ["mean", "gust_std", "gust_time", "turbulence", "height"];

    /// Dryden low-altitude turbulence (MIL-F-8785C, MIL-HDBK-1797; h in feet below 1000 ft):
    /// sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4, L_w = h,
    /// L_u = L_v = h / (0.177 + 0.000823 h)^1.2, each axis first order with the correlation
    /// time L / V at V = max(|mean|, 1 m/s). `w20` (m/s) is the wind at 20 ft that names the
    /// level, `height` (m) the flight height above ground.
    pub fn dryden(mean: [f64; 3], w20: f64, height: f64) -> Result<WindModel, ParamError> {
        if !(w20.is_finite() && (0.0..=100.0).contains(&w20)) {
            return Err(ParamError::new("wind", format!("turbulence W20 must be in [0, 100] m/s, got {w20}")));
        }
        if !(height.is_finite() && (0.5..=300.0).contains(&height)) {
            return Err(ParamError::new(
                "wind",
                format!("height must be in [0.5, 300] m (the low-altitude Dryden model), got {height}"),
            ));
        }
        const FT: f64 = 0.3048;
        let h = height / FT;
        let k = 0.177 + 0.000823 * h;
        let sigma_w = 0.1 * w20;
        let sigma_u = sigma_w / k.powf(0.4);
        let l_u = h / k.powf(1.2) * FT;
        let l_w = height;
        let v = (mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2]).sqrt().max(DRYDEN_MIN_AIRSPEED);
        Ok(WindModel { mean, gust_std: [sigma_u, sigma_u, sigma_w], gust_time: [l_u / v, l_u / v, l_w / v] })
    }

    pub fn validate(&self) -> Result<(), ParamError> {
        if !self.mean.iter().all(|v| v.is_finite() && v.abs() <= 100.0) {
            return Err(ParamError::new("wind", format!("mean must be finite, |v| <= 100 m/s, got {:?}", self.mean)));
        }
        if !self.gust_std.iter().all(|s| s.is_finite() && (0.0..=50.0).contains(s)) {
            return Err(ParamError::new("wind", format!("gust_std must be in [0, 50] m/s, got {:?}", self.gust_std)));
        }
        if !self.gust_time.iter().all(|t| t.is_finite() && *t > 0.0 && *t <= 1e4) {
            return Err(ParamError::new("wind", format!("gust_time must be in (0, 1e4] s, got {:?}", self.gust_time)));
        }
        Ok(())
    }
}

/// The total thrust the paper measured holding two-lost hover ((60)-(61): f1 + f3 = 2.98 +
/// 3.10 N) for a vehicle of 4.9 N weight.
pub const PAPER_TWO_LOST_HOLD_THRUST: f64 = 6.1;

/// The thrust-loss coefficient c (s^2/rad^2) of the "paper" preset: with thrust times
/// 1 / (1 + c |omega|^2), the two-lost hover of `vehicle` (p = q = 0, n_z = 1, yaw rate from the
/// reaction torque of the commanded thrust, gamma r = kappa_tau (f1 + f3)) needs
/// [`PAPER_TWO_LOST_HOLD_THRUST`] instead of its weight. For the paper's vehicle c = 1.73e-4
/// at r = 37.5 rad/s (thrust factor 0.80).
pub fn paper_thrust_loss(vehicle: &crate::vehicle::Vehicle) -> f64 {
    let f = PAPER_TWO_LOST_HOLD_THRUST;
    let r = vehicle.kappa_tau * f / vehicle.gamma;
    (f / vehicle.weight() - 1.0) / (r * r)
}

/// Everything of flight-as-it-happens in a task (all off by default).
#[derive(Clone, Debug, PartialEq)]
pub struct Realism {
    pub failures: FailureSpec,
    pub observe_failure: ObserveFailure,
    pub sensors: SensorModel,
    /// Delays in physics substeps.
    pub obs_delay: u32,
    pub action_delay: u32,
    /// Per-episode scale ranges (uniform): motor time constant, thrust coefficient (one draw per
    /// propeller), arm length; `f_max` range (N) or None for the vehicle's; CoM offset per axis (m).
    pub motor_time_scale: [f64; 2],
    pub kappa_f_scale: [f64; 2],
    pub arm_length_scale: [f64; 2],
    pub f_max: Option<[f64; 2]>,
    pub com_offset_max: f64,
    pub wind: Option<WindModel>,
    pub thrust_loss: f64,
}

impl Default for Realism {
    fn default() -> Self {
        Realism {
            failures: FailureSpec::Schedule(Vec::new()),
            observe_failure: ObserveFailure::Mask,
            sensors: SensorModel::IDEAL,
            obs_delay: 0,
            action_delay: 0,
            motor_time_scale: [1.0, 1.0],
            kappa_f_scale: [1.0, 1.0],
            arm_length_scale: [1.0, 1.0],
            f_max: None,
            com_offset_max: 0.0,
            wind: None,
            thrust_loss: 0.0,
        }
    }
}

impl Realism {
    /// Whether the episode draws anything from the second random stream.
    pub fn draws(&self) -> bool {
        matches!(self.failures, FailureSpec::Random { .. })
            || !self.sensors.is_ideal()
            || self.motor_time_scale[0] != self.motor_time_scale[1]
            || self.kappa_f_scale[0] != self.kappa_f_scale[1]
            || self.arm_length_scale[0] != self.arm_length_scale[1]
            || self.f_max.is_some_and(|r| r[0] != r[1])
            || self.com_offset_max > 0.0
            || self.wind.is_some_and(|w| w.gust_std.iter().any(|s| *s > 0.0))
    }

    pub fn validate(&self) -> Result<(), ParamError> {
        self.failures.validate()?;
        self.sensors.validate()?;
        for (field, r, lo, hi) in [
            ("motor_time_scale", self.motor_time_scale, 0.0, 10.0),
            ("kappa_f_scale", self.kappa_f_scale, 1e-3, 10.0),
            ("arm_length_scale", self.arm_length_scale, 1e-3, 10.0),
        ] {
            if !(r[0].is_finite() && r[1].is_finite() && lo <= r[0] && r[0] <= r[1] && r[1] <= hi) {
                return Err(ParamError::new(
                    field,
                    format!("must be a range [lo, hi] with {lo} <= lo <= hi <= {hi}, got {r:?}"),
                ));
            }
        }
        if let Some(r) = self.f_max {
            if !(r[0].is_finite() && r[1].is_finite() && 0.0 < r[0] && r[0] <= r[1] && r[1] <= 1e5) {
                return Err(ParamError::new("f_max", format!("must be a value or range in (0, 1e5] N, got {r:?}")));
            }
        }
        if !(self.com_offset_max.is_finite() && (0.0..=1.0).contains(&self.com_offset_max)) {
            return Err(ParamError::new("com_offset_max", format!("must be in [0, 1] m, got {}", self.com_offset_max)));
        }
        if let Some(w) = &self.wind {
            w.validate()?;
        }
        if !(self.thrust_loss.is_finite() && (0.0..=1.0).contains(&self.thrust_loss)) {
            return Err(ParamError::new(
                "thrust_loss",
                format!("must be in [0, 1] s^2/rad^2, got {}", self.thrust_loss),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn dryden_gives_the_handbook_numbers() {
        // realism-sources.md, worked numbers: at 10 m, L_u = 67 m and sigma_u / sigma_w = 1.89.
        let w = WindModel::dryden([2.0, 0.0, 0.0], 7.716, 10.0).unwrap();
        assert!((w.gust_std[2] - 0.7716).abs() < 1e-12);
        assert!((w.gust_std[0] / w.gust_std[2] - 1.89).abs() < 0.005, "{:?}", w.gust_std);
        assert!((w.gust_time[0] * 2.0 - 67.0).abs() < 0.5, "{:?}", w.gust_time);
        assert!((w.gust_time[2] - 5.0).abs() < 1e-12);
        // At 2 m: L_u = 15.4 m; hovering in still air the field passes at 1 m/s.
        let w = WindModel::dryden([0.0; 3], 7.716, 2.0).unwrap();
        assert!((w.gust_time[0] - 15.4).abs() < 0.1 && w.gust_time[2] == 2.0, "{:?}", w.gust_time);
        assert!(WindModel::dryden([0.0; 3], 7.7, 0.0).is_err());
        assert!(WindModel::dryden([0.0; 3], -1.0, 10.0).is_err());
    }

    #[test]
    fn partial_draws_stay_in_their_range_and_leave_complete_losses_alone() {
        let spec = |e| FailureSpec::Random {
            case: FailureCase::AnyOpposingPair,
            time: [1.0, 4.0],
            gap: [0.0, 0.0],
            weights: None,
            effectiveness: e,
        };
        let mut a = Pcg64Mcg::seed_from_u64(5);
        let mut b = Pcg64Mcg::seed_from_u64(5);
        let (full, n) = spec([0.0, 0.0]).draw(&mut a);
        let (part, _) = spec([0.0, 0.9]).draw(&mut b);
        for k in 0..n {
            assert_eq!((full[k].time, full[k].propeller), (part[k].time, part[k].propeller));
            assert_eq!(full[k].effectiveness, 0.0);
            assert!((0.0..0.9).contains(&part[k].effectiveness));
        }
        assert_ne!(part[0].effectiveness, part[1].effectiveness);
        assert!(spec([0.5, 1.0]).validate().is_err());
        assert!(spec([0.6, 0.5]).validate().is_err());
        assert!(spec([0.7, 0.7]).validate().is_ok());
    }

    #[test]
    fn paper_thrust_loss_gives_the_measured_hold() {
        let v = crate::vehicle::Vehicle::paper();
        let c = paper_thrust_loss(&v);
        assert!((c - 1.7336e-4).abs() < 1e-8, "{c}");
        let r = v.kappa_tau * 6.1 / v.gamma;
        assert!((6.1 / (1.0 + c * r * r) - v.weight()).abs() < 1e-12);
    }

    /// A drawn failure of `case` at 1-4 s (2-4 s apart), unweighted and complete.
    fn spec(case: FailureCase) -> FailureSpec {
        FailureSpec::Random { case, time: [1.0, 4.0], gap: [2.0, 4.0], weights: None, effectiveness: [0.0, 0.0] }
    }

    #[test]
    fn random_cases_follow_the_symmetry() {
        let mut rng = Pcg64Mcg::seed_from_u64(3);
        let mut firsts = [0usize; 4];
        for _ in 0..400 {
            let (ev, n) = spec(FailureCase::Successive).draw(&mut rng);
            assert_eq!(n, 3);
            assert!((1.0..=4.0).contains(&ev[0].time));
            assert_eq!(ev[1].propeller, (ev[0].propeller + 2) % 4, "the opposite one second");
            assert!(ev[2].propeller % 2 != ev[0].propeller % 2, "then a side one");
            assert!((2.0..=4.0).contains(&(ev[1].time - ev[0].time)) && ev[2].time > ev[1].time);
            firsts[ev[0].propeller] += 1;
            let (ev, n) = spec(FailureCase::AnyThree).draw(&mut rng);
            assert_eq!(n, 3);
            assert!(ev[..3].iter().all(|e| e.time == ev[0].time && e.effectiveness == 0.0));
            let (ev, n) = spec(FailureCase::AnyOpposingPair).draw(&mut rng);
            assert_eq!((n, ev[1].propeller), (2, (ev[0].propeller + 2) % 4));
        }
        assert!(firsts.iter().all(|&k| k > 70), "uniform over the four: {firsts:?}");
    }

    #[test]
    fn mixtures_draw_their_cases_and_leave_the_single_ones_alone() {
        let (mut one_or_pair, mut any) = ([0usize; 4], [0usize; 4]);
        let mut rng = Pcg64Mcg::seed_from_u64(5);
        for _ in 0..800 {
            let (ev, n) = spec(FailureCase::AnyOneOrPair).draw(&mut rng);
            if n == 2 {
                assert_eq!(ev[1].propeller, (ev[0].propeller + 2) % 4);
            }
            one_or_pair[n] += 1;
            let (ev, n) = spec(FailureCase::Any).draw(&mut rng);
            // three at once or three in turn (successive: later ones `gap` apart)
            any[if n == 3 && ev[1].time > ev[0].time { 0 } else { n }] += 1;
        }
        assert_eq!(one_or_pair[0] + one_or_pair[3], 0);
        assert!(one_or_pair[1] > 340 && one_or_pair[2] > 340, "{one_or_pair:?}");
        assert!(any.iter().all(|&k| k > 160), "a quarter each (successive, one, pair, three): {any:?}");
        // Drawn from the same stream state, a mixture's first failure is the single case's.
        for seed in 0..50 {
            let (a, _) = spec(FailureCase::AnyOne).draw(&mut Pcg64Mcg::seed_from_u64(seed));
            let (b, _) = spec(FailureCase::AnyOneOrPair).draw(&mut Pcg64Mcg::seed_from_u64(seed));
            assert_eq!((a[0].time, a[0].propeller), (b[0].time, b[0].propeller));
        }
        assert_eq!(FailureCase::from_name("any").unwrap(), FailureCase::Any);
        assert_eq!(FailureCase::AnyOneOrPair.name(), "any-one-or-pair");
    }

    #[test]
    fn mixture_weights_set_the_shares_and_equal_ones_change_nothing() {
        let spec = |case, weights| FailureSpec::Random {
            case,
            time: [1.0, 4.0],
            gap: [2.0, 4.0],
            weights,
            effectiveness: [0.0, 0.0],
        };
        // The case of a draw: 0 one, 1 pair, 2 three at once, 3 successive.
        let kind = |ev: &[FailureEvent], n: usize| match n {
            1 => 0,
            2 => 1,
            _ if ev[1].time == ev[0].time => 2,
            _ => 3,
        };
        for seed in 0..200 {
            for (case, equal) in [(FailureCase::Any, [1.0; 4]), (FailureCase::AnyOneOrPair, [2.5, 2.5, 0.0, 0.0])] {
                let plain = spec(case, None).draw(&mut Pcg64Mcg::seed_from_u64(seed));
                assert_eq!(plain, spec(case, Some(equal)).draw(&mut Pcg64Mcg::seed_from_u64(seed)));
            }
        }
        let mut counts = [0usize; 4];
        let mut rng = Pcg64Mcg::seed_from_u64(9);
        let weighted = spec(FailureCase::Any, Some([1.0, 0.0, 2.0, 1.0]));
        assert!(weighted.validate().is_ok());
        for _ in 0..2000 {
            let (ev, n) = weighted.draw(&mut rng);
            counts[kind(&ev, n)] += 1;
        }
        assert_eq!(counts[1], 0, "a case of weight 0 is never drawn: {counts:?}");
        assert!((900..1100).contains(&counts[2]), "half three at once: {counts:?}");
        assert!((400..600).contains(&counts[0]) && (400..600).contains(&counts[3]), "{counts:?}");
        for bad in [[1.0, -1.0, 1.0, 1.0], [0.0; 4], [1.0, f64::NAN, 1.0, 1.0], [1.0, f64::INFINITY, 1.0, 1.0]] {
            let e = spec(FailureCase::Any, Some(bad)).validate().unwrap_err();
            assert!(e.to_string().contains("weights"), "{e}");
        }
        assert!(spec(FailureCase::AnyOneOrPair, Some([1.0, 1.0, 1.0, 0.0])).validate().is_err(), "two cases only");
        assert!(spec(FailureCase::AnyThree, Some([1.0, 0.0, 0.0, 0.0])).validate().is_err(), "not a mixture");
    }

    #[test]
    fn bad_failure_settings_name_the_field() {
        let ev = |t, p, e| FailureEvent { time: t, propeller: p, effectiveness: e };
        assert!(FailureSpec::Schedule(vec![ev(1.0, 0, 1.5)]).validate().is_err());
        assert!(FailureSpec::Schedule(vec![ev(f64::NAN, 0, 0.0)]).validate().is_err());
        assert!(FailureSpec::Schedule((0..4).map(|p| ev(1.0, p, 0.0)).collect()).validate().is_err());
        assert!(FailureSpec::Random {
            case: FailureCase::AnyOne,
            time: [4.0, 1.0],
            gap: [0.0, 0.0],
            weights: None,
            effectiveness: [0.0, 0.0]
        }
        .validate()
        .is_err());
        assert_eq!(FailureCase::from_name("any-two").unwrap_err().field, "failures");
    }

    #[test]
    fn failures_are_permanent_and_successive_draws_need_a_gap() {
        let ev = |t, p, e| FailureEvent { time: t, propeller: p, effectiveness: e };
        // A restore (lose 4, restore 4, lose 1, 2, 3) is refused, naming the event.
        let restore = vec![ev(1.0, 3, 0.0), ev(2.0, 3, 1.0), ev(3.0, 0, 0.0), ev(3.0, 1, 0.0), ev(3.0, 2, 0.0)];
        let e = FailureSpec::Schedule(restore).validate().unwrap_err();
        assert!(e.field == "failures" && e.message.contains("permanent"), "{e}");
        // Listed out of time order: the order in time counts, as the episode applies them.
        let late_loss = vec![ev(2.0, 0, 0.0), ev(1.0, 0, 0.5)];
        assert!(FailureSpec::Schedule(late_loss.clone()).validate().is_ok());
        assert_eq!(FailureSpec::final_effectiveness(&late_loss)[0], 0.0);
        assert!(FailureSpec::Schedule(vec![ev(1.0, 0, 0.5), ev(2.0, 0, 0.3), ev(3.0, 0, 0.0)]).validate().is_ok());
        assert!(FailureSpec::Schedule(vec![ev(1.0, 0, 0.3), ev(2.0, 0, 0.5)]).validate().is_err());
        let draw = |case, gap, weights| FailureSpec::Random {
            case,
            time: [0.5, 0.5],
            gap,
            weights,
            effectiveness: [0.0, 0.0],
        };
        for case in [FailureCase::Any, FailureCase::Successive] {
            let e = draw(case, [0.0, 0.0], None).validate().unwrap_err();
            assert!(e.message.contains("gap"), "{e}");
            assert!(draw(case, [0.1, 0.2], None).validate().is_ok());
        }
        assert!(
            draw(FailureCase::Any, [0.0, 0.0], Some([1.0, 1.0, 1.0, 0.0])).validate().is_ok(),
            "no successive share"
        );
        assert!(draw(FailureCase::AnyOne, [0.0, 0.0], None).validate().is_ok());
    }
}
