//! Everything that defines a task: vehicle, failure, timing, start distribution, reward, limits.

use super::spec::ParamDoc;
use crate::dynamics::{Aero, RigidBody};
use crate::error::ParamError;
use crate::failure::LostSet;
use crate::vehicle::Vehicle;

/// Attitude, body rates and propeller speeds along a periodic solution (Section III), used to
/// start an episode on it (as in Fig. 6). Computed by `analysis::periodic`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeriodicStart {
    /// Body rates (p, q, r) (rad/s).
    pub omega_body: [f64; 3],
    /// Primary axis n in the body frame (unit, n_z > 0); it is placed pointing up.
    pub primary_axis: [f64; 3],
    /// Signed propeller speeds (rad/s).
    pub propeller_speeds: [f64; 4],
}

/// How an episode starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StartMode {
    /// Level hover on four propellers (all at m g / 4), then the failure at `failure_time`.
    Hover,
    /// On the periodic solution of the lost set, with the orbit centred on the start position.
    Periodic(PeriodicStart),
}

/// What touching the ground (z <= 0) does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Ground {
    /// Any contact ends the episode as a crash (the RL tasks' default).
    Crash,
    /// The vehicle can rest on the ground and lift off. Touching down with a vertical speed
    /// up to `max_landing_speed` (m/s) is a landing; faster is a crash.
    Contact { max_landing_speed: f64 },
}

/// Start-state distribution. Each quantity is drawn independently, uniformly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartDistribution {
    pub mode: StartMode,
    /// Nominal start height (m); the default setpoint is (0, 0, start_height).
    pub height: f64,
    /// Deterministic offset of the start position from the setpoint (m).
    pub offset: [f64; 3],
    /// Largest random position offset per axis (m).
    pub pos_max: f64,
    /// Largest tilt of the body z axis from vertical (rad); direction uniform.
    pub tilt_max: f64,
    /// Largest random |p|, |q| (and extra |r|) (rad/s).
    pub rate_max: f64,
    /// Largest random speed per axis (m/s).
    pub vel_max: f64,
    /// Yaw rate at the start (rad/s), uniform in [lo, hi]: failure while yawing.
    pub yaw_rate: [f64; 2],
    /// Uniform random heading.
    pub random_yaw: bool,
    /// Mass scale range, uniform in [lo, hi] (1.0 = nominal).
    pub mass_scale: [f64; 2],
    /// Inertia scale range (I_xx = I_yy share one draw, I_zz another).
    pub inertia_scale: [f64; 2],
}

impl Default for StartDistribution {
    /// The start of the default task ([`super::spec::EnvSpec`]'s defaults).
    fn default() -> Self {
        TaskConfig::default().start
    }
}

/// The reward weights, declared once: `name = default, "unit", "meaning";`, expanded into
/// [`RewardWeights`], its default, [`REWARD_PARAMETERS`] and the lookups by name.
macro_rules! reward_weights {
    ($($name:ident = $default:expr, $unit:literal, $meaning:literal;)*) => {
        /// Shaped position-hold reward. Per control step the reward is
        /// `dt * (alive - pos * min(|e|, pos_clip) - vel * min(|v|, vel_clip) - tilt * (1 - n_up) - action * mean(a^2))`
        /// with `e` the position error (m), `v` the velocity (m/s), `n_up` the vertical component of the
        /// body z axis, `a` the normalised action; `crash` (unitless) is subtracted once on a terminal
        /// failure. Scaling by dt makes returns independent of the control rate (units: seconds). The
        /// defaults keep the shaping terms below `alive`, so staying in the air always pays more than
        /// ending the episode. The clips let far-away or fast states still rank by survival.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct RewardWeights {
            $(
                #[doc = $meaning]
                #[doc = concat!("(", $unit, ")")]
                pub $name: f64,
            )*
        }

        impl RewardWeights {
            /// The default weights.
            pub const DEFAULT: RewardWeights = RewardWeights { $($name: $default,)* };

            /// The weight called `name` (as in [`REWARD_PARAMETERS`]).
            pub fn get_mut(&mut self, name: &str) -> Result<&mut f64, ParamError> {
                match name {
                    $(stringify!($name) => Ok(&mut self.$name),)*
                    other => {
                        let known: Vec<&str> = REWARD_PARAMETERS.iter().map(|p| p.name).collect();
                        Err(ParamError::new(
                            "reward",
                            format!("unknown weight {other:?}; known: {}", known.join(", ")),
                        ))
                    }
                }
            }

            /// (name, value) in [`REWARD_PARAMETERS`] order.
            pub fn items(&self) -> Vec<(&'static str, f64)> {
                vec![$((stringify!($name), self.$name),)*]
            }

            /// (keyword, value) of each weight, the keyword named as its errors name it.
            fn fields(&self) -> Vec<(&'static str, f64)> {
                vec![$((concat!("reward_", stringify!($name)), self.$name),)*]
            }
        }

        /// Name, unit and meaning of each weight of [`RewardWeights`] (see its docs for the formula).
        pub const REWARD_PARAMETERS: &[ParamDoc] = &[$(ParamDoc { name: stringify!($name), unit: $unit, meaning: $meaning },)*];
    };
}

reward_weights! {
    alive = 1.0, "1/s", "paid per second airborne";
    pos = 0.04, "1/(m s)", "times the position error, clipped at `pos_clip`";
    vel = 0.01, "1/(m/s s)", "times the speed, clipped at `vel_clip`";
    tilt = 0.0, "1/s", "times 1 - n_up (n_up: vertical component of the body z axis)";
    action = 0.0, "1/s", "times the mean squared normalised action";
    crash = 10.0, "-", "subtracted once when the episode terminates";
    pos_clip = 10.0, "m", "position error clip";
    vel_clip = 20.0, "m/s", "speed clip";
}

impl Default for RewardWeights {
    fn default() -> Self {
        RewardWeights::DEFAULT
    }
}

/// A complete task description, shared by every env of a batch.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskConfig {
    pub vehicle: Vehicle,
    pub lost: LostSet,
    /// Time of the failure (s); 0 means the episode starts with the propellers lost.
    pub failure_time: f64,
    /// Control period (s): one env step.
    pub control_dt: f64,
    /// RK4 step (s); must divide `control_dt`.
    pub physics_dt: f64,
    /// Truncation after this many env steps.
    pub max_episode_steps: u32,
    pub start: StartDistribution,
    /// Setpoint (m); `None` = (0, 0, start height).
    pub setpoint: Option<[f64; 3]>,
    pub reward: RewardWeights,
    /// Half-widths of the box around the setpoint that ends the episode when left (m).
    pub bounds: [f64; 3],
    /// Largest body rate magnitude before the state counts as diverged (rad/s).
    pub max_body_rate: f64,
    pub aero: Aero,
    pub rigid_body: RigidBody,
    pub ground: Ground,
    /// Failures as they happen, sensors, latency, randomisation, wind, thrust loss.
    pub realism: super::realism::Realism,
}

impl Default for TaskConfig {
    /// The task of the default keywords ([`super::spec::EnvSpec`], the one place of defaults).
    fn default() -> Self {
        super::spec::EnvSpec::default().build().expect("the default keywords are valid")
    }
}

/// Caps on work and memory, checked before anything is allocated or stepped.
pub mod limits {
    /// Largest batch (envs); 2^20 envs of the default task use about 1.9 GB
    /// ([`super::TaskConfig::bytes_per_env`]).
    pub const MAX_NUM_ENVS: usize = 1 << 20;
    /// Largest memory of a batch's per-env buffers (bytes): `num_envs *`
    /// [`super::TaskConfig::bytes_per_env`] must not exceed it (4 GiB: the default task at
    /// [`MAX_NUM_ENVS`], or about 2,400 envs of the longest delays at the fastest rate).
    pub const MAX_BATCH_BYTES: usize = 1 << 32;
    /// Slowest control rate (Hz): one step per 1000 s (RK4 substeps and the stiffness limits
    /// bound it tighter for most vehicles).
    pub const MIN_CONTROL_HZ: f64 = 1e-3;
    /// Largest number of RK4 substeps per control step (work per env step, GIL held or not).
    pub const MAX_SUBSTEPS: u32 = 10_000;
    /// Fastest control rate (Hz): ten times the paper's 1 kHz.
    pub const MAX_CONTROL_HZ: f64 = 10_000.0;
    /// Largest `max_body_rate` (rad/s): RK4 at 0.1 ms still turns less than 1 rad per step.
    pub const MAX_BODY_RATE: f64 = 1e4;
    /// Largest distance (m) any position setting may have: far inside float32's range.
    pub const MAX_DISTANCE: f64 = 1e6;
    /// Largest speed (m/s) of the start distribution.
    pub const MAX_SPEED: f64 = 1e3;
    /// Largest |reward weight|, so that a reward stays finite.
    pub const MAX_WEIGHT: f64 = 1e6;
    /// Explicit RK4 is stable for real eigenvalues with |lambda| dt < 2.78; settings whose
    /// damping would exceed this are rejected instead of producing an overflow.
    pub const MAX_STIFFNESS: f64 = 2.5;
}

/// What one step hands the caller per env (bytes): observation and final observation
/// (float32), reward (f64), terminated / truncated / reset flags and the reason code (one byte
/// each), effectiveness and failure times (f64, 4 each).
pub const STEP_OUTPUT_BYTES: usize = 2 * super::obs::OBS_DIM * 4 + 8 + 4 + 2 * 4 * 8;

/// `failure_time`: finite and >= 0 s.
pub(crate) fn check_failure_time(t: f64) -> Result<(), ParamError> {
    if t.is_finite() && t >= 0.0 {
        Ok(())
    } else {
        Err(ParamError::new("failure_time", format!("must be finite and >= 0 s, got {t}")))
    }
}

/// `max_landing_speed` (m/s): finite and > 0, and at most [`limits::MAX_SPEED`] where the
/// contact model uses it (`used`).
pub(crate) fn check_landing_speed(v: f64, used: bool) -> Result<(), ParamError> {
    if !(v.is_finite() && v > 0.0) {
        return Err(ParamError::new("max_landing_speed", format!("must be finite and > 0 m/s, got {v}")));
    }
    if used && v > limits::MAX_SPEED {
        return Err(ParamError::new(
            "max_landing_speed",
            format!("must be in (0, {}] m/s, got {v}", limits::MAX_SPEED),
        ));
    }
    Ok(())
}

/// The number of env steps before truncation: a whole number in 1..=u32::MAX.
pub(crate) fn check_episode_steps(steps: f64) -> Result<(), ParamError> {
    if steps >= 1.0 && steps <= u32::MAX as f64 {
        Ok(())
    } else {
        Err(ParamError::new("max_episode_steps", format!("must be in 1..={}, got {steps}", u32::MAX)))
    }
}

/// `control_hz`: finite, in [[`limits::MIN_CONTROL_HZ`], [`limits::MAX_CONTROL_HZ`]].
pub(crate) fn check_control_hz(hz: f64) -> Result<(), ParamError> {
    if hz.is_finite() && (limits::MIN_CONTROL_HZ..=limits::MAX_CONTROL_HZ).contains(&hz) {
        Ok(())
    } else {
        Err(ParamError::new(
            "control_hz",
            format!(
                "must be finite and in [{}, {}] Hz, got {}",
                crate::error::py_float(limits::MIN_CONTROL_HZ),
                crate::error::py_float(limits::MAX_CONTROL_HZ),
                crate::error::py_float(hz)
            ),
        ))
    }
}

/// `physics_dt` on its own: finite and > 0 s, at most the control period `control_dt`.
pub(crate) fn check_physics_dt(dt: f64, control_dt: f64) -> Result<(), ParamError> {
    if dt.is_finite() && dt > 0.0 && dt <= control_dt {
        Ok(())
    } else {
        Err(ParamError::new(
            "physics_dt",
            format!(
                "must be in (0, control period = {} s], got {}",
                crate::error::py_float(control_dt),
                crate::error::py_float(dt)
            ),
        ))
    }
}

fn range(field: &'static str, r: [f64; 2], lo: f64) -> Result<(), ParamError> {
    if r[0].is_finite() && r[1].is_finite() && r[0] <= r[1] && r[0] >= lo {
        Ok(())
    } else {
        Err(ParamError::new(field, format!("must be a range [lo, hi] with {lo} <= lo <= hi, got {r:?}")))
    }
}

impl TaskConfig {
    /// The failures of each episode: `realism.failures`, or (when that is empty) the `lost` /
    /// `failure_time` shorthand.
    pub fn failures(&self) -> std::borrow::Cow<'_, super::realism::FailureSpec> {
        use super::realism::FailureSpec;
        match &self.realism.failures {
            FailureSpec::Schedule(e) if e.is_empty() => {
                std::borrow::Cow::Owned(FailureSpec::from_lost(self.lost, self.failure_time))
            }
            other => std::borrow::Cow::Borrowed(other),
        }
    }

    /// Number of RK4 substeps per env step.
    pub fn substeps(&self) -> u32 {
        (self.control_dt / self.physics_dt).round() as u32
    }

    /// Memory (bytes) one env of this task holds: its slot (state, vehicle, model, random
    /// streams, failures, sensor and gust state), its output record, the observation and action
    /// delay lines at their full length (reserved when the env is made, never grown), and the
    /// arrays one step hands to the caller (observation, final observation, reward, flags,
    /// failure truth). A batch of `n` envs needs `n` times this, at most
    /// [`limits::MAX_BATCH_BYTES`].
    pub fn bytes_per_env(&self) -> usize {
        let (cmd, states) = super::flight::Flight::line_capacities(self);
        std::mem::size_of::<super::slot::Slot>()
            + std::mem::size_of::<super::batch::EnvOutput>()
            + cmd * super::flight::CMD_ENTRY_BYTES
            + states * super::flight::STATE_ENTRY_BYTES
            + STEP_OUTPUT_BYTES
    }

    pub fn setpoint(&self) -> [f64; 3] {
        self.setpoint.unwrap_or([0.0, 0.0, self.start.height])
    }

    /// Rejects nonphysical or inconsistent settings, naming the field.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.vehicle.validate()?;
        if !(self.control_dt.is_finite() && self.control_dt > 0.0) {
            return Err(ParamError::new(
                "control_hz",
                format!("must give a positive period, got {} s", self.control_dt),
            ));
        }
        if self.control_dt < 1.0 / limits::MAX_CONTROL_HZ {
            return Err(ParamError::new(
                "control_hz",
                format!("must be <= {} Hz, got {} Hz", limits::MAX_CONTROL_HZ, 1.0 / self.control_dt),
            ));
        }
        check_physics_dt(self.physics_dt, self.control_dt)?;
        let n = self.control_dt / self.physics_dt;
        if n > limits::MAX_SUBSTEPS as f64 {
            return Err(ParamError::new(
                "physics_dt",
                format!(
                    "gives {n:.0} RK4 substeps per control step; at most {} (physics_dt >= control period / {})",
                    limits::MAX_SUBSTEPS,
                    limits::MAX_SUBSTEPS
                ),
            ));
        }
        if (n - n.round()).abs() > 1e-9 * n {
            return Err(ParamError::new(
                "physics_dt",
                format!(
                    "must divide the control period {} s into whole steps, got {}",
                    self.control_dt, self.physics_dt
                ),
            ));
        }
        check_episode_steps(self.max_episode_steps as f64)?;
        check_failure_time(self.failure_time)?;
        self.validate_start()?;
        if !(self.max_body_rate > 0.0 && self.max_body_rate <= limits::MAX_BODY_RATE) {
            return Err(ParamError::new(
                "max_body_rate",
                format!("must be in (0, {}] rad/s, got {}", limits::MAX_BODY_RATE, self.max_body_rate),
            ));
        }
        for (field, v) in self.reward.fields() {
            if !(v.is_finite() && v.abs() <= limits::MAX_WEIGHT) {
                return Err(ParamError::new(
                    field,
                    format!("must be finite with |w| <= {:e}, got {v}", limits::MAX_WEIGHT),
                ));
            }
        }
        if let Ground::Contact { max_landing_speed } = self.ground {
            check_landing_speed(max_landing_speed, true)?;
        }
        self.validate_stiffness()?;
        self.realism.validate()?;
        if self.realism.wind.is_some() && !(self.aero.linear_drag > 0.0) {
            return Err(ParamError::new("wind", "acts through the linear drag: set linear_drag > 0 N s/m"));
        }
        for (field, d) in [("obs_delay", self.realism.obs_delay), ("action_delay", self.realism.action_delay)] {
            if d > limits::MAX_SUBSTEPS {
                return Err(ParamError::new(field, format!("at most {} physics steps, got {d}", limits::MAX_SUBSTEPS)));
            }
        }
        if let Some(r) = self.realism.f_max {
            if r[0] < self.vehicle.f_min {
                return Err(ParamError::new(
                    "f_max",
                    format!("must be >= f_min = {} N, got {r:?}", self.vehicle.f_min),
                ));
            }
        }
        Ok(())
    }

    /// The start distribution: finite, representable, inside the bounds box and above the
    /// ground, with rates below the divergence limit, and a positive-definite body inertia at
    /// the smallest inertia scale.
    fn validate_start(&self) -> Result<(), ParamError> {
        let s = &self.start;
        // Starting on the ground (height 0) needs the contact model; otherwise it is a crash.
        let on_ground_ok = matches!(self.ground, Ground::Contact { .. });
        if !(s.height.is_finite()
            && (s.height > 0.0 || (on_ground_ok && s.height == 0.0))
            && s.height <= limits::MAX_DISTANCE)
        {
            return Err(ParamError::new(
                "start_height",
                format!(
                    "must be finite, in (0, {:e}] m (or 0 with ground='contact'), got {}",
                    limits::MAX_DISTANCE,
                    s.height
                ),
            ));
        }
        let distance = |field: &'static str, v: f64| -> Result<(), ParamError> {
            if v.is_finite() && v.abs() <= limits::MAX_DISTANCE {
                Ok(())
            } else {
                Err(ParamError::new(field, format!("must be finite with |x| <= {:e} m, got {v}", limits::MAX_DISTANCE)))
            }
        };
        for v in s.offset {
            distance("start_offset", v)?;
        }
        if let Some(sp) = self.setpoint {
            for v in sp {
                distance("setpoint", v)?;
            }
        }
        for v in self.bounds {
            if !(v > 0.0 && v <= limits::MAX_DISTANCE) {
                return Err(ParamError::new(
                    "bounds",
                    format!("half-widths must be in (0, {:e}] m, got {:?}", limits::MAX_DISTANCE, self.bounds),
                ));
            }
        }
        for (field, v, hi) in [
            ("init_pos_max", s.pos_max, limits::MAX_DISTANCE),
            ("init_tilt_max", s.tilt_max, std::f64::consts::FRAC_PI_2),
            ("init_rate_max", s.rate_max, limits::MAX_BODY_RATE),
            ("init_vel_max", s.vel_max, limits::MAX_SPEED),
        ] {
            if !(v.is_finite() && v >= 0.0 && v <= hi) {
                return Err(ParamError::new(field, format!("must be finite and in [0, {hi}], got {v}")));
            }
        }
        if s.tilt_max >= std::f64::consts::FRAC_PI_2 {
            return Err(ParamError::new("init_tilt_max", format!("must be < pi/2 rad, got {}", s.tilt_max)));
        }
        range("start_yaw_rate", s.yaw_rate, -limits::MAX_BODY_RATE)?;
        range("mass_scale", s.mass_scale, 1e-3)?;
        range("inertia_scale", s.inertia_scale, 1e-3)?;
        for (field, r) in [("mass_scale", s.mass_scale), ("inertia_scale", s.inertia_scale)] {
            if r[1] > 1e3 {
                return Err(ParamError::new(field, format!("must be <= 1000, got {r:?}")));
            }
        }
        // The smallest scaled total inertia must still exceed the propellers' (I^B > 0).
        let v = &self.vehicle;
        let lo = s.inertia_scale[0];
        let ib_lo = v.scaled(lo, lo, lo).inertia_body();
        let ib = [ib_lo[0], ib_lo[2]];
        if ib.iter().any(|&i| !(i > 0.0)) {
            return Err(ParamError::new(
                "inertia_scale",
                format!("lo = {lo} leaves a non-positive body inertia (I^B = scale I^T - 4 I^P = {ib:?} kg m^2)"),
            ));
        }
        // Inside the bounds box, with margin for the random offset, and above the ground.
        let sp = self.setpoint();
        let start = [s.offset[0], s.offset[1], s.height + s.offset[2] - sp[2]];
        for (i, axis) in ["x", "y", "z"].iter().enumerate() {
            if start[i].abs() + s.pos_max >= self.bounds[i] {
                return Err(ParamError::new(
                    "bounds",
                    format!(
                        "the start (offset {:.3} m from the setpoint in {axis}, +- init_pos_max {} m) must lie inside \
                         the box half-width {} m",
                        start[i], s.pos_max, self.bounds[i]
                    ),
                ));
            }
        }
        if !on_ground_ok && s.height + s.offset[2] - s.pos_max <= 0.0 {
            return Err(ParamError::new(
                "start_height",
                format!(
                    "the start (height {} m + offset {} m - init_pos_max {} m) must be above the ground",
                    s.height, s.offset[2], s.pos_max
                ),
            ));
        }
        // Start rates below the divergence limit (p, q up to rate_max, r up to |yaw| + rate_max).
        let yaw = s.yaw_rate[0].abs().max(s.yaw_rate[1].abs());
        let mut rate = (2.0 * s.rate_max * s.rate_max + (yaw + s.rate_max).powi(2)).sqrt();
        if let StartMode::Periodic(p) = s.mode {
            rate = rate.max(p.omega_body.iter().map(|w| w * w).sum::<f64>().sqrt());
        }
        if rate >= self.max_body_rate {
            return Err(ParamError::new(
                "start_yaw_rate",
                format!(
                    "the start's body rate can reach {rate:.1} rad/s, not below max_body_rate = {} rad/s",
                    self.max_body_rate
                ),
            ));
        }
        Ok(())
    }

    /// Damping terms that explicit RK4 at `physics_dt` can integrate (see
    /// [`limits::MAX_STIFFNESS`]), at the lightest mass and inertia of the start distribution.
    fn validate_stiffness(&self) -> Result<(), ParamError> {
        let v = &self.vehicle;
        let dt = self.physics_dt;
        if !(self.aero.linear_drag >= 0.0 && self.aero.linear_drag.is_finite()) {
            return Err(ParamError::new(
                "linear_drag",
                format!("must be finite and >= 0 N s/m, got {}", self.aero.linear_drag),
            ));
        }
        if !(self.aero.rotational_damping >= 0.0 && self.aero.rotational_damping.is_finite()) {
            return Err(ParamError::new(
                "rotational_damping",
                format!("must be finite and >= 0 N m s/rad, got {}", self.aero.rotational_damping),
            ));
        }
        let mass = v.mass * self.start.mass_scale[0];
        let lo = self.start.inertia_scale[0];
        let ib = v.inertia_body();
        let ib_lo = v.scaled(lo, lo, lo).inertia_body();
        let i_min = ib_lo[0].min(ib_lo[2]);
        let izz = ib_lo[2].min(ib[2]);
        let checks = [
            ("linear_drag", self.aero.linear_drag / mass, "linear_drag / m"),
            ("rotational_damping", self.aero.rotational_damping / i_min, "rotational_damping / I^B"),
            ("vehicle", v.gamma / izz, "gamma / I_zz^B"),
            ("vehicle", if v.sigma_mot > 0.0 { 1.0 / v.sigma_mot } else { 0.0 }, "1 / sigma_mot"),
        ];
        for (field, rate, what) in checks {
            if rate * dt > limits::MAX_STIFFNESS {
                return Err(ParamError::new(
                    field,
                    format!(
                        "{what} = {rate:.4e} 1/s is too stiff for RK4 at physics_dt = {dt} s (needs rate * dt <= {}); \
                         lower it or the step",
                        limits::MAX_STIFFNESS
                    ),
                ));
            }
        }
        // The motor lag of every episode: the vehicle's sigma_mot times any motor_time_scale
        // drawn (or fixed), the smallest at the range's low end.
        let scale = self.realism.motor_time_scale;
        if v.sigma_mot > 0.0 && scale[1] > 0.0 {
            let sigma_lo = v.sigma_mot * scale[0];
            let rate = if sigma_lo > 0.0 { 1.0 / sigma_lo } else { f64::INFINITY };
            if !(rate * dt <= limits::MAX_STIFFNESS) {
                return Err(ParamError::new(
                    "motor_time_scale",
                    format!(
                        "lo = {} gives sigma_mot = {} s, 1 / sigma_mot = {rate:.4e} 1/s, too stiff for RK4 at \
                         physics_dt = {dt} s (needs dt / sigma_mot <= {}, so lo >= {:.4e} here, or 0 for a fixed \
                         instant motor); got {scale:?}",
                        crate::error::py_float(scale[0]),
                        crate::error::py_float(sigma_lo),
                        limits::MAX_STIFFNESS,
                        dt / (limits::MAX_STIFFNESS * v.sigma_mot)
                    ),
                ));
            }
        }
        Ok(())
    }
}
