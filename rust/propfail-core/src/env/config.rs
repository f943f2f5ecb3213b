//! Everything that defines a task: vehicle, failure, timing, start distribution, reward, limits.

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

/// Shaped position-hold reward. Per control step the reward is
/// `dt * (alive - pos * min(|e|, pos_clip) - vel * min(|v|, vel_clip) - tilt * (1 - n_up) - action * mean(a^2))`
/// with `e` the position error (m), `v` the velocity (m/s), `n_up` the vertical component of the
/// body z axis, `a` the normalised action; `crash` (unitless) is subtracted once on a terminal
/// failure. Scaling by dt makes returns independent of the control rate (units: seconds). The
/// defaults keep the shaping terms below `alive`, so staying in the air always pays more than
/// ending the episode. Names, units and defaults: [`super::spec::REWARD_PARAMETERS`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RewardWeights {
    pub alive: f64,
    pub pos: f64,
    pub vel: f64,
    pub tilt: f64,
    pub action: f64,
    pub crash: f64,
    /// Position error is clipped at this distance (m) so far-away states still rank by survival.
    pub pos_clip: f64,
    /// Speed is clipped at this value (m/s), for the same reason.
    pub vel_clip: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        RewardWeights {
            alive: 1.0,
            pos: 0.04,
            vel: 0.01,
            tilt: 0.0,
            action: 0.0,
            crash: 10.0,
            pos_clip: 10.0,
            vel_clip: 20.0,
        }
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
}

impl Default for TaskConfig {
    /// The task of the default keywords ([`super::spec::EnvSpec`], the one place of defaults).
    fn default() -> Self {
        super::spec::EnvSpec::default().build().expect("the default keywords are valid")
    }
}

fn finite(field: &'static str, v: f64) -> Result<(), ParamError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ParamError::new(field, format!("must be finite, got {v}")))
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
    /// Number of RK4 substeps per env step.
    pub fn substeps(&self) -> u32 {
        (self.control_dt / self.physics_dt).round() as u32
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
        if !(self.physics_dt.is_finite() && self.physics_dt > 0.0 && self.physics_dt <= self.control_dt) {
            return Err(ParamError::new(
                "physics_dt",
                format!("must be in (0, control period = {} s], got {}", self.control_dt, self.physics_dt),
            ));
        }
        let n = self.control_dt / self.physics_dt;
        if (n - n.round()).abs() > 1e-9 * n {
            return Err(ParamError::new(
                "physics_dt",
                format!(
                    "must divide the control period {} s into whole steps, got {}",
                    self.control_dt, self.physics_dt
                ),
            ));
        }
        if self.max_episode_steps == 0 {
            return Err(ParamError::new("max_episode_steps", "must be >= 1"));
        }
        if !(self.failure_time.is_finite() && self.failure_time >= 0.0) {
            return Err(ParamError::new(
                "failure_time",
                format!("must be finite and >= 0 s, got {}", self.failure_time),
            ));
        }
        let s = &self.start;
        // Starting on the ground (height 0) needs the contact model; otherwise it is a crash.
        let on_ground_ok = matches!(self.ground, Ground::Contact { .. });
        if !(s.height.is_finite() && (s.height > 0.0 || (on_ground_ok && s.height == 0.0))) {
            return Err(ParamError::new(
                "start_height",
                format!("must be finite and > 0 m (or 0 with ground='contact'), got {}", s.height),
            ));
        }
        for v in s.offset {
            finite("start_offset", v)?;
        }
        for (field, v) in [
            ("init_pos_max", s.pos_max),
            ("init_tilt_max", s.tilt_max),
            ("init_rate_max", s.rate_max),
            ("init_vel_max", s.vel_max),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ParamError::new(field, format!("must be finite and >= 0, got {v}")));
            }
        }
        if s.tilt_max >= std::f64::consts::FRAC_PI_2 {
            return Err(ParamError::new("init_tilt_max", format!("must be < pi/2 rad, got {}", s.tilt_max)));
        }
        range("start_yaw_rate", s.yaw_rate, f64::NEG_INFINITY)?;
        range("mass_scale", s.mass_scale, 1e-3)?;
        range("inertia_scale", s.inertia_scale, 1e-3)?;
        if let Some(sp) = self.setpoint {
            for v in sp {
                finite("setpoint", v)?;
            }
        }
        for v in self.bounds {
            if !(v > 0.0) {
                return Err(ParamError::new("bounds", format!("half-widths must be > 0 m, got {:?}", self.bounds)));
            }
        }
        if !(self.max_body_rate > 0.0) {
            return Err(ParamError::new("max_body_rate", format!("must be > 0 rad/s, got {}", self.max_body_rate)));
        }
        let r = &self.reward;
        for (field, v) in [
            ("reward_alive", r.alive),
            ("reward_pos", r.pos),
            ("reward_vel", r.vel),
            ("reward_tilt", r.tilt),
            ("reward_action", r.action),
            ("reward_crash", r.crash),
            ("reward_pos_clip", r.pos_clip),
            ("reward_vel_clip", r.vel_clip),
        ] {
            finite(field, v)?;
        }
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
        if let Ground::Contact { max_landing_speed } = self.ground {
            if !(max_landing_speed > 0.0) {
                return Err(ParamError::new("max_landing_speed", format!("must be > 0 m/s, got {max_landing_speed}")));
            }
        }
        Ok(())
    }
}
