//! One environment instance: state, its own random stream, reset and step. The batched env is
//! a vector of these, so a single env and env i of a batch run exactly the same code.

use super::config::{Ground, TaskConfig};
use super::flight::Flight;
use super::realism::ObserveFailure;
use super::reset::sample_start;
use crate::dynamics::{rotation_matrix, speed_commands, to_array, Model, State, OMEGA, POS, PROP, QUAT, VEL};
use crate::error::ParamError;
use crate::failure::LostSet;
use crate::kernel;
use crate::vehicle::Vehicle;
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

use super::obs;
pub use super::obs::{Obs, OBS_DIM};

/// Why an episode terminated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum Reason {
    #[default]
    None = 0,
    /// Ground contact (any contact with `Ground::Crash`, a hard one with `Ground::Contact`).
    Crash = 1,
    /// Left the bounding box around the setpoint.
    OutOfBounds = 2,
    /// Non-finite state or body rate above `max_body_rate`; the last finite state is kept.
    Diverged = 3,
}

impl Reason {
    /// All reasons, indexed by their code.
    pub const ALL: [Reason; 4] = [Reason::None, Reason::Crash, Reason::OutOfBounds, Reason::Diverged];

    pub fn name(self) -> &'static str {
        match self {
            Reason::None => "none",
            Reason::Crash => "crash",
            Reason::OutOfBounds => "out_of_bounds",
            Reason::Diverged => "diverged",
        }
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepResult {
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub reason: Reason,
}

/// Everything an env carries between steps, for pickling and copying; `rng` is the random
/// stream's state in JSON (PCG's u128 state and increment).
#[derive(Clone, Debug, PartialEq)]
pub struct SlotState {
    pub x: [f64; 17],
    pub vehicle: Vehicle,
    pub lost_now: LostSet,
    pub steps: u32,
    pub t: f64,
    pub setpoint: [f64; 3],
    pub rng: String,
    pub on_ground: bool,
    pub done: bool,
    /// The flight-as-it-happens state in JSON.
    pub flight: String,
}

#[derive(Clone, Debug)]
pub struct Slot {
    pub x: State,
    /// Model of this episode's (possibly randomised) vehicle.
    pub model: Model,
    /// Propellers lost so far (empty before the failure time).
    pub lost_now: LostSet,
    pub steps: u32,
    /// Simulated time since reset (s).
    pub t: f64,
    pub setpoint: [f64; 3],
    pub rng: Pcg64Mcg,
    /// Resting on the ground (only with `Ground::Contact`).
    pub on_ground: bool,
    /// The episode ended; the batch resets it according to its autoreset mode.
    pub done: bool,
    /// Failures, sensors, delays and gusts of this episode (second random stream).
    pub flight: Flight,
}

/// A failed allocation of an env's delay lines, as the error the caller gets.
fn no_memory(cfg: &TaskConfig, e: std::collections::TryReserveError) -> ParamError {
    ParamError::out_of_memory(
        "num_envs",
        format!("cannot allocate an env's delay lines ({} bytes per env): {e}", cfg.bytes_per_env()),
    )
}

impl Slot {
    /// A new env of task `cfg` (see [`Slot::try_new`]; this panics where that fails).
    pub fn new(cfg: &TaskConfig, seed: u64) -> Self {
        Self::try_new(cfg, seed).expect("the env's memory")
    }

    /// A new env of task `cfg`, its delay lines reserved at their full length (stepping never
    /// allocates); a failed allocation is an out-of-memory error.
    pub fn try_new(cfg: &TaskConfig, seed: u64) -> Result<Self, ParamError> {
        let mut slot = Slot {
            x: State::zeros(),
            model: Model::new(cfg.vehicle.clone(), cfg.aero, cfg.rigid_body),
            lost_now: LostSet::NONE,
            steps: 0,
            t: 0.0,
            setpoint: cfg.setpoint(),
            rng: Pcg64Mcg::seed_from_u64(seed),
            on_ground: false,
            done: false,
            flight: Flight::new(seed),
        };
        slot.flight.reserve_lines(cfg).map_err(|e| no_memory(cfg, e))?;
        slot.reset(cfg, None);
        Ok(slot)
    }

    /// Everything this env carries between steps.
    pub fn snapshot(&self) -> SlotState {
        let mut x = [0.0; 17];
        x.copy_from_slice(self.x.as_slice());
        SlotState {
            x,
            vehicle: self.model.vehicle.clone(),
            lost_now: self.lost_now,
            steps: self.steps,
            t: self.t,
            setpoint: self.setpoint,
            rng: serde_json::to_string(&self.rng).expect("a PCG state serialises"),
            on_ground: self.on_ground,
            done: self.done,
            flight: serde_json::to_string(&self.flight).expect("the flight state serialises"),
        }
    }

    /// An env of task `cfg` in the state `s` (validated: a bad state is an error, not a panic).
    pub fn restore(cfg: &TaskConfig, s: &SlotState) -> Result<Self, ParamError> {
        s.vehicle.validate()?;
        if !(s.x.iter().all(|v| v.is_finite()) && s.t.is_finite() && s.setpoint.iter().all(|v| v.is_finite())) {
            return Err(ParamError::new("state", "must be finite"));
        }
        let rng: Pcg64Mcg = serde_json::from_str(&s.rng)
            .map_err(|e| ParamError::new("state", format!("random stream state unreadable: {e}")))?;
        let mut flight: Flight = serde_json::from_str(&s.flight)
            .map_err(|e| ParamError::new("state", format!("flight state unreadable: {e}")))?;
        flight.reserve_lines(cfg).map_err(|e| no_memory(cfg, e))?;
        let mut model = Model::new(s.vehicle.clone(), cfg.aero, cfg.rigid_body);
        model.set_perturbation(flight.perturbation(cfg));
        Ok(Slot {
            flight,
            x: State::from_column_slice(&s.x),
            model,
            lost_now: s.lost_now,
            steps: s.steps,
            t: s.t,
            setpoint: s.setpoint,
            rng,
            on_ground: s.on_ground,
            done: s.done,
        })
    }

    /// Starts a new episode; `seed` restarts this env's random stream first.
    pub fn reset(&mut self, cfg: &TaskConfig, seed: Option<u64>) {
        if let Some(s) = seed {
            self.rng = Pcg64Mcg::seed_from_u64(s);
        }
        let (mut x, mut vehicle) = sample_start(cfg, &mut self.rng);
        let perturbation = self.flight.reset(cfg, seed, &mut vehicle, &mut x);
        self.x = x;
        self.model = Model::new(vehicle, cfg.aero, cfg.rigid_body);
        self.model.set_perturbation(perturbation);
        self.lost_now = LostSet::NONE;
        self.steps = 0;
        self.t = 0.0;
        self.setpoint = cfg.setpoint();
        self.on_ground = matches!(cfg.ground, Ground::Contact { .. }) && self.x[POS + 2] <= 0.0;
        self.done = false;
        self.flight.apply_due(self.t, &mut self.x, &mut self.lost_now, &mut self.model);
        self.flight.draw_noise(cfg, cfg.control_dt);
        self.flight.record_state(cfg, 0, &self.x);
    }

    /// Substeps since the reset after substep `k` (0-based) of the current control step.
    #[inline]
    pub(crate) fn substep_count(&self, cfg: &TaskConfig, k: u32) -> u64 {
        self.clock_substeps(cfg) + k as u64 + 1
    }

    /// The env's clock in substeps since the reset (whole control steps).
    #[inline]
    fn clock_substeps(&self, cfg: &TaskConfig) -> u64 {
        self.steps as u64 * cfg.substeps() as u64
    }

    /// Thrust commands (N) from a normalised action in [-1, 1] (clipped), linear to [f_min, f_max].
    pub fn thrust_commands(&self, action: &[f64; 4]) -> [f64; 4] {
        let v = &self.model.vehicle;
        std::array::from_fn(|i| v.f_min + 0.5 * (action[i].clamp(-1.0, 1.0) + 1.0) * (v.f_max - v.f_min))
    }

    /// Advances one control period with a normalised action held constant (zero-order hold).
    pub fn step(&mut self, cfg: &TaskConfig, action: &[f64; 4]) -> StepResult {
        let f_cmd = self.thrust_commands(action);
        let x_start = self.x;
        let reason = self.substeps_from(cfg, &f_cmd, 0);
        self.finish_step(cfg, action, &x_start, reason)
    }

    /// The paper's loop, unless a delay line or hidden-failure telemetry need per-substep work
    /// (the wind is held over a control step: the gusts move between steps).
    #[inline]
    pub(crate) fn plain(cfg: &TaskConfig) -> bool {
        Self::no_delays(cfg) && cfg.realism.observe_failure == ObserveFailure::Mask
    }

    /// No delay line: the command is the control step's over all of its substeps and no
    /// substep's state is kept, so the substeps can run in lanes with one command (the
    /// hidden-failure telemetry, which depends on the command only, follows them per env:
    /// the batch's `telemetry_lanes`).
    #[inline]
    pub(crate) fn no_delays(cfg: &TaskConfig) -> bool {
        cfg.realism.action_delay == 0 && cfg.realism.obs_delay == 0
    }

    /// Whether no failure event falls into the next control step, so that the model and the
    /// speed commands stay fixed over its substeps (the batch may then run it in lanes).
    #[inline]
    pub(crate) fn quiet_step(&self, cfg: &TaskConfig) -> bool {
        let n_sub = cfg.substeps();
        let last = self.steps as f64 * cfg.control_dt + n_sub.saturating_sub(1) as f64 * cfg.physics_dt;
        !self.flight.due_by(self.t.max(last))
    }

    /// Substeps `k0..` of the current control step with thrust commands `f_cmd` (N); `self.t`
    /// and `self.on_ground` must be as the loop left them after substep `k0 - 1`.
    pub(crate) fn substeps_from(&mut self, cfg: &TaskConfig, f_cmd: &[f64; 4], k0: u32) -> Reason {
        self.substeps_range(cfg, f_cmd, k0, cfg.substeps())
    }

    /// Substeps `k0..k_end` (as [`Self::substeps_from`], stopping after substep `k_end - 1`).
    pub(crate) fn substeps_range(&mut self, cfg: &TaskConfig, f_cmd: &[f64; 4], k0: u32, k_end: u32) -> Reason {
        let re = &cfg.realism;
        let plain = Self::plain(cfg);
        let dt = cfg.physics_dt;
        // The kernel's constants change only when a failure is applied or the wind moves.
        let mut consts = self.model.kernel_consts();
        let mut variant = self.model.variant();
        let mut cmd = speed_commands(&self.model.vehicle, self.lost_now, f_cmd);
        for k in k0..k_end {
            if self.flight.due_by(self.t) {
                self.flight.apply_due(self.t, &mut self.x, &mut self.lost_now, &mut self.model);
                (consts, variant) = (self.model.kernel_consts(), self.model.variant());
                cmd = speed_commands(&self.model.vehicle, self.lost_now, f_cmd);
            }
            let f_now = if plain {
                *f_cmd
            } else {
                let f = self.flight.delayed_command(re.action_delay, *f_cmd, &self.x, &self.model.vehicle);
                cmd = speed_commands(&self.model.vehicle, self.lost_now, &f);
                f
            };
            let next = State::from(kernel::rk4(&consts, variant, &to_array(&self.x), &cmd, dt));
            // Time from the step count, not accumulated, so it does not drift.
            self.t = self.steps as f64 * cfg.control_dt + (k + 1) as f64 * dt;
            if !is_sane(&next, cfg.max_body_rate) {
                return Reason::Diverged;
            }
            self.x = next;
            if !plain {
                let count = self.substep_count(cfg, k);
                self.flight.after_substep(cfg, self.lost_now, &f_now, &self.model.vehicle, &self.x, count);
            }
            if self.x[POS + 2] <= 0.0 {
                match cfg.ground {
                    Ground::Crash => return Reason::Crash,
                    Ground::Contact { max_landing_speed } => {
                        if !self.on_ground && self.x[VEL + 2] < -max_landing_speed {
                            return Reason::Crash;
                        }
                        self.rest_on_ground();
                    }
                }
            } else {
                self.on_ground = false;
            }
        }
        Reason::None
    }

    /// The end of a control step after its substeps: time, bounds, reward, truncation.
    pub(crate) fn finish_step(
        &mut self,
        cfg: &TaskConfig,
        action: &[f64; 4],
        x_start: &State,
        mut reason: Reason,
    ) -> StepResult {
        self.steps += 1;
        self.t = self.steps as f64 * cfg.control_dt;
        if reason == Reason::None && self.out_of_bounds(cfg) {
            reason = Reason::OutOfBounds;
        }
        let mut terminated = reason != Reason::None;
        let mut reward = self.reward(cfg, action, terminated);
        // Whatever leaves the env is finite. The state is (checked every substep), and the
        // validated settings keep positions, speeds and thrusts inside float32's range, so the
        // observation is; a non-finite reward ends the episode as diverged instead.
        debug_assert!(self.observe().iter().all(|v| v.is_finite()));
        if !reward.is_finite() {
            self.x = *x_start;
            reason = Reason::Diverged;
            terminated = true;
            reward = -cfg.reward.crash;
        }
        let truncated = !terminated && self.steps >= cfg.max_episode_steps;
        self.done = terminated || truncated;
        self.flight.draw_noise(cfg, cfg.control_dt);
        self.flight.advance_gusts(cfg, &mut self.model);
        StepResult { reward, terminated, truncated, reason }
    }

    /// Ground contact constraint: level on its legs, no translation, free to yaw; lifts off as
    /// soon as thrust exceeds weight (the RK4 step then carries z above 0).
    fn rest_on_ground(&mut self) {
        self.on_ground = true;
        let r = rotation_matrix(&self.x);
        let yaw = r[3].atan2(r[0]);
        self.x[POS + 2] = 0.0;
        for i in 0..3 {
            self.x[VEL + i] = 0.0;
        }
        self.x[QUAT] = (0.5 * yaw).cos();
        self.x[QUAT + 1] = 0.0;
        self.x[QUAT + 2] = 0.0;
        self.x[QUAT + 3] = (0.5 * yaw).sin();
        self.x[OMEGA] = 0.0;
        self.x[OMEGA + 1] = 0.0;
    }

    fn out_of_bounds(&self, cfg: &TaskConfig) -> bool {
        (0..3).any(|i| (self.x[POS + i] - self.setpoint[i]).abs() > cfg.bounds[i])
    }

    fn reward(&self, cfg: &TaskConfig, action: &[f64; 4], terminated: bool) -> f64 {
        let w = &cfg.reward;
        let e: f64 = (0..3).map(|i| (self.x[POS + i] - self.setpoint[i]).powi(2)).sum::<f64>().sqrt();
        let v: f64 = (0..3).map(|i| self.x[VEL + i].powi(2)).sum::<f64>().sqrt();
        let n_up = rotation_matrix(&self.x)[8];
        let a2 = action.iter().map(|a| a.clamp(-1.0, 1.0).powi(2)).sum::<f64>() / 4.0;
        let rate =
            w.alive - w.pos * e.min(w.pos_clip) - w.vel * v.min(w.vel_clip) - w.tilt * (1.0 - n_up) - w.action * a2;
        cfg.control_dt * rate - if terminated { w.crash } else { 0.0 }
    }

    /// The observation as the policy sees it (layout in `env::obs`): the true one, then the
    /// failure display, delay and sensor model of the task.
    pub fn observe_with(&self, cfg: &TaskConfig) -> Obs {
        let clean = if cfg.realism.obs_delay > 0 {
            self.obs_of(&self.flight.observed_state(cfg, self.clock_substeps(cfg), &self.x))
        } else {
            self.obs_of(&self.x)
        };
        self.flight.measure(cfg, &self.model, self.lost_now, clean)
    }

    /// The noise-free, undelayed observation of the true state (mask showing complete losses).
    pub fn observe(&self) -> Obs {
        self.clean_obs()
    }

    fn clean_obs(&self) -> Obs {
        self.obs_of(&self.x)
    }

    /// The true observation of state `x` (this env's setpoint, vehicle and lost set): the
    /// thrust from the motor speed capped at `f_max` and the rotation inside [-1, 1], the
    /// bounds of the observation space.
    fn obs_of(&self, x: &State) -> Obs {
        let v = &self.model.vehicle;
        let thrust: [f64; 4] = std::array::from_fn(|i| v.thrust(x[PROP + i]).min(v.f_max));
        let lost: [f32; 4] = std::array::from_fn(|i| if self.lost_now.is_lost(i) { 1.0 } else { 0.0 });
        let mut o = obs::observation(&to_array(x), &self.setpoint, &thrust, &lost);
        obs::clamp_rotation(&mut o);
        o
    }
}

#[inline]
fn is_sane(x: &State, max_rate: f64) -> bool {
    let rate2 = x[OMEGA] * x[OMEGA] + x[OMEGA + 1] * x[OMEGA + 1] + x[OMEGA + 2] * x[OMEGA + 2];
    x.iter().all(|v| v.is_finite()) && rate2 <= max_rate * max_rate
}
