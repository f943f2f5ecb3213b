//! A slot's flight-as-it-happens state: this episode's failures and how far they have come,
//! the sensors' bias, drift and noise, the gusts, and the delay lines. All of it draws from the
//! slot's second random stream, so the first stream (start states) is the same with or
//! without these options.

use super::config::TaskConfig;
use super::obs::{self, Obs};
use super::realism::{FailureEvent, ObserveFailure, MAX_EVENTS};
use crate::dynamics::{Model, Perturbation, State, PROP};
use crate::failure::LostSet;
use crate::vehicle::Vehicle;
use nalgebra::{Rotation3, Vector3};
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Most substeps one lane plan covers (a longer control step is planned in pieces).
pub(crate) const PLAN: usize = 16;

/// Substeps of a control step as planned by [`Flight::plan`].
#[derive(Clone)]
pub(crate) struct SubstepPlan {
    /// Substeps planned.
    pub m: usize,
    /// Thrust command (N) after the action delay, per substep.
    pub f_now: [[f64; 4]; PLAN],
    /// The thrust command (N) of this control step.
    f_cmd: [f64; 4],
}

impl Default for SubstepPlan {
    fn default() -> Self {
        SubstepPlan { m: 0, f_now: [[0.0; 4]; PLAN], f_cmd: [0.0; 4] }
    }
}

/// A standard normal draw (Ziggurat, exact: [`rand_distr::StandardNormal`]).
#[inline]
fn normal(aux: &mut Pcg64Mcg) -> f64 {
    aux.sample(StandardNormal)
}

/// One exact Ornstein-Uhlenbeck step of the three gust components.
fn gust_step(aux: &mut Pcg64Mcg, gust: &mut [f64; 3], decay: f64, scale: f64) {
    for g in gust.iter_mut() {
        let n = normal(aux);
        *g = decay * *g + scale * n;
    }
}

/// The second stream's seed from the slot's seed (any fixed bijection keeps streams apart).
fn aux_seed(seed: u64) -> u64 {
    seed ^ 0x9E37_79B9_7F4A_7C15
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Flight {
    aux: Pcg64Mcg,
    events: [FailureEvent; MAX_EVENTS],
    n_events: usize,
    next_event: usize,
    /// Effectiveness of each propeller now (1 = intact).
    pub effectiveness: [f64; 4],
    /// When each propeller's effectiveness last changed (s); None while intact.
    failure_time: [Option<f64>; 4],
    kappa_scale: [f64; 4],
    com_offset: [f64; 2],
    /// Motor speed a lost propeller's speed controller would report (rad/s, as if intact).
    telemetry: [f64; 4],
    pos_drift: [f64; 3],
    gyro_bias: [f64; 3],
    /// This step's measurement noise: position, velocity, attitude (rotation vector), gyro.
    noise: [f64; 12],
    gust: [f64; 3],
    /// Thrust commands (N) waiting out the action delay, oldest first.
    cmd_line: VecDeque<[f64; 4]>,
    /// States of the last `obs_delay + 1` substeps, oldest first (the observation is made from
    /// the oldest only when it is read).
    state_line: VecDeque<[f64; 17]>,
    /// Per-episode constants: gust decay and noise scale (per control step), and the
    /// motor-lag gain of the telemetry model (per substep).
    gust_decay: f64,
    gust_scale: f64,
    telemetry_gain: f64,
}

impl Flight {
    pub fn new(seed: u64) -> Self {
        let none = FailureEvent { time: f64::MAX, propeller: 0, effectiveness: 1.0 };
        Flight {
            aux: Pcg64Mcg::seed_from_u64(aux_seed(seed)),
            events: [none; MAX_EVENTS],
            n_events: 0,
            next_event: 0,
            effectiveness: [1.0; 4],
            failure_time: [None; 4],
            kappa_scale: [1.0; 4],
            com_offset: [0.0; 2],
            telemetry: [0.0; 4],
            pos_drift: [0.0; 3],
            gyro_bias: [0.0; 3],
            noise: [0.0; 12],
            gust: [0.0; 3],
            cmd_line: VecDeque::new(),
            state_line: VecDeque::new(),
            gust_decay: 1.0,
            gust_scale: 0.0,
            telemetry_gain: 1.0,
        }
    }

    /// A standard normal draw.
    fn normal(&mut self) -> f64 {
        normal(&mut self.aux)
    }

    fn uniform(&mut self, r: [f64; 2]) -> f64 {
        let u: f64 = self.aux.random();
        r[0] + (r[1] - r[0]) * u
    }

    /// A new episode: `seed` restarts the second stream; the vehicle and the start state get
    /// this episode's parameter draws. Returns the model perturbation to fly with.
    pub fn reset(&mut self, cfg: &TaskConfig, seed: Option<u64>, vehicle: &mut Vehicle, x: &mut State) -> Perturbation {
        if let Some(s) = seed {
            self.aux = Pcg64Mcg::seed_from_u64(aux_seed(s));
        }
        let re = &cfg.realism;
        let (events, n) = cfg.failures().draw(&mut self.aux);
        self.events = events;
        self.n_events = n;
        self.next_event = 0;
        self.effectiveness = [1.0; 4];
        self.failure_time = [None; 4];
        self.kappa_scale = [1.0; 4];
        self.com_offset = [0.0; 2];
        self.pos_drift = [0.0; 3];
        self.gyro_bias = [0.0; 3];
        self.noise = [0.0; 12];
        self.gust = [0.0; 3];
        if re.draws() {
            vehicle.sigma_mot *= self.uniform(re.motor_time_scale);
            vehicle.arm_length *= self.uniform(re.arm_length_scale);
            if let Some(r) = re.f_max {
                vehicle.f_max = self.uniform(r);
            }
            for i in 0..4 {
                self.kappa_scale[i] = self.uniform(re.kappa_f_scale);
                // Keep the start's thrusts: the speed that gives them with this propeller.
                x[PROP + i] /= self.kappa_scale[i].sqrt();
            }
            let c = re.com_offset_max;
            self.com_offset = [self.uniform([-c, c]), self.uniform([-c, c])];
            let b = re.sensors.gyro_bias_std;
            for i in 0..3 {
                self.gyro_bias[i] = b * self.normal();
            }
            if let Some(w) = re.wind {
                for i in 0..3 {
                    self.gust[i] = w.gust_std * self.normal();
                }
            }
        } else if let Some(r) = re.f_max {
            vehicle.f_max = r[0];
        }
        self.telemetry = std::array::from_fn(|i| x[PROP + i]);
        self.cmd_line.clear();
        self.state_line.clear();
        let dt = cfg.physics_dt;
        (self.gust_decay, self.gust_scale) = match re.wind {
            Some(w) => {
                let a = (-cfg.control_dt / w.gust_time).exp();
                (a, w.gust_std * (1.0 - a * a).sqrt())
            }
            None => (1.0, 0.0),
        };
        self.telemetry_gain = if vehicle.sigma_mot > 0.0 { 1.0 - (-dt / vehicle.sigma_mot).exp() } else { 1.0 };
        self.perturbation(cfg)
    }

    /// The model perturbation of this state: thrust gains, CoM offset, thrust loss, wind.
    pub fn perturbation(&self, cfg: &TaskConfig) -> Perturbation {
        let re = &cfg.realism;
        Perturbation {
            gain: std::array::from_fn(|i| self.effectiveness[i] * self.kappa_scale[i]),
            com_offset: self.com_offset,
            thrust_loss: re.thrust_loss,
            wind: match re.wind {
                Some(w) => std::array::from_fn(|i| w.mean[i] + self.gust[i]),
                None => [0.0; 3],
            },
        }
    }

    /// Whether [`Self::apply_due`] at time `t` (or any earlier time) would change anything.
    #[inline]
    pub fn due_by(&self, t: f64) -> bool {
        self.next_event < self.n_events && t + 1e-12 >= self.events[self.next_event].time
    }

    /// Applies the failures due at time `t` (s): effectiveness, the lost set (e = 0 stops the
    /// propeller, as the paper's complete loss), and the model's thrust gains.
    pub fn apply_due(&mut self, t: f64, x: &mut State, lost: &mut LostSet, model: &mut Model) {
        let mut changed = false;
        while self.next_event < self.n_events && t + 1e-12 >= self.events[self.next_event].time {
            let e = self.events[self.next_event];
            self.next_event += 1;
            let i = e.propeller;
            self.effectiveness[i] = e.effectiveness;
            self.failure_time[i] = Some(t);
            if e.effectiveness == 0.0 {
                self.telemetry[i] = x[PROP + i];
                x[PROP + i] = 0.0;
                let mut bits = lost.bits() | (1 << i);
                bits &= 0b1111;
                *lost = LostSet::from_bits(bits).expect("4 bits");
            }
            changed = true;
        }
        if changed {
            let mut p = *model.perturbation();
            p.gain = std::array::from_fn(|i| self.effectiveness[i] * self.kappa_scale[i]);
            model.set_perturbation(p);
        }
    }

    /// The thrust command (N) the motors see this substep: `f_cmd` after the action delay.
    pub fn delayed_command(&mut self, delay: u32, f_cmd: [f64; 4], x: &State, vehicle: &Vehicle) -> [f64; 4] {
        if delay == 0 {
            return f_cmd;
        }
        if self.cmd_line.is_empty() {
            // Before the first delayed command arrives the motors hold the start's thrust.
            let held: [f64; 4] = std::array::from_fn(|i| vehicle.kappa_f * x[PROP + i] * x[PROP + i]);
            self.cmd_line.extend(std::iter::repeat_n(held, delay as usize));
        }
        self.cmd_line.push_back(f_cmd);
        self.cmd_line.pop_front().expect("delay line holds delay + 1 commands")
    }

    /// At the end of a control step: the gusts of the next one (an exact OU step over
    /// `control_dt`, held over its substeps), handed to the model.
    pub fn advance_gusts(&mut self, cfg: &TaskConfig, model: &mut Model) {
        let Some(w) = cfg.realism.wind else { return };
        if !(w.gust_std > 0.0) {
            return;
        }
        gust_step(&mut self.aux, &mut self.gust, self.gust_decay, self.gust_scale);
        let mut p = *model.perturbation();
        p.wind = std::array::from_fn(|i| w.mean[i] + self.gust[i]);
        model.set_perturbation(p);
    }

    /// What substeps `k0..k0 + m` (m <= [`PLAN`]) of a control step with thrust commands `f_cmd`
    /// will see, into `plan`: the command after the action delay, so that the flight state is
    /// unchanged (but for the delay line's first fill, which the scalar loop makes the same
    /// way). `x` is the state before substep k0. The wind is held over the control step: the
    /// model (and so the kernel's constants) already has it.
    pub(crate) fn plan(
        &mut self,
        cfg: &TaskConfig,
        f_cmd: &[f64; 4],
        m: usize,
        x: &State,
        model: &Model,
        plan: &mut SubstepPlan,
    ) {
        let d = cfg.realism.action_delay as usize;
        if d > 0 && self.cmd_line.is_empty() {
            let v = &model.vehicle;
            let held: [f64; 4] = std::array::from_fn(|i| v.kappa_f * x[PROP + i] * x[PROP + i]);
            self.cmd_line.extend(std::iter::repeat_n(held, d));
        }
        // The line holds `d` commands, oldest first: substep i takes line[i], then `f_cmd`.
        let (line_a, line_b) = self.cmd_line.as_slices();
        for i in 0..m.min(d) {
            plan.f_now[i] = if i < line_a.len() { line_a[i] } else { line_b[i - line_a.len()] };
        }
        for f in plan.f_now[m.min(d)..m].iter_mut() {
            *f = *f_cmd;
        }
        plan.m = m;
        plan.f_cmd = *f_cmd;
    }

    /// After the first `done` substeps of `plan` ran (in lanes): the flight state as the scalar
    /// loop leaves it after them (but for the motor telemetry, which the batch runs in lanes).
    /// `states(i, out)` writes the state after substep i of the plan.
    pub(crate) fn commit(
        &mut self,
        cfg: &TaskConfig,
        plan: &SubstepPlan,
        done: usize,
        states: impl Fn(usize, &mut [f64; 17]),
    ) {
        if done == 0 {
            return;
        }
        let re = &cfg.realism;
        // Each substep pushed `f_cmd` and took the oldest of the `action_delay` commands.
        let d = re.action_delay as usize;
        if d > 0 {
            let k = done.min(d);
            self.cmd_line.drain(..k);
            self.cmd_line.extend(std::iter::repeat_n(plan.f_cmd, k));
        }
        // Only the last `obs_delay + 1` states stay in the line.
        let d = re.obs_delay as usize;
        if d > 0 {
            if done > d {
                // Every state the line held is pushed out: the last d + 1 replace it.
                self.state_line.clear();
            }
            for i in done.saturating_sub(d + 1)..done {
                if self.state_line.len() > d {
                    self.state_line.pop_front();
                }
                // Written in place (no 136-byte temporary copied in).
                self.state_line.push_back([0.0; 17]);
                states(i, self.state_line.back_mut().expect("just pushed"));
            }
        }
    }

    /// Whether the motor telemetry moves (hidden failures, a propeller lost): then the lanes
    /// run it ([`Self::telemetry_lane`], [`Self::set_telemetry`]) with the operations of
    /// [`Self::after_substep`] (it depends on the commands only, not on the state).
    #[inline]
    pub(crate) fn telemetry_moves(cfg: &TaskConfig, lost: LostSet) -> bool {
        cfg.realism.observe_failure == ObserveFailure::Hidden && lost != LostSet::NONE
    }

    /// The telemetry (rad/s) and its motor-lag gain per substep.
    #[inline]
    pub(crate) fn telemetry_lane(&self) -> ([f64; 4], f64) {
        (self.telemetry, self.telemetry_gain)
    }

    /// Sets the telemetry of the lost propellers (the others stay as they are).
    #[inline]
    pub(crate) fn set_telemetry(&mut self, lost: LostSet, w: [f64; 4]) {
        for (i, t) in self.telemetry.iter_mut().enumerate() {
            if lost.is_lost(i) {
                *t = w[i];
            }
        }
    }

    /// After a substep: the motor telemetry of lost propellers (their commanded speed, through
    /// the motor lag as if intact) and the observation delay line.
    pub fn after_substep(&mut self, cfg: &TaskConfig, lost: LostSet, f_cmd: &[f64; 4], vehicle: &Vehicle, x: &State) {
        if cfg.realism.observe_failure == ObserveFailure::Hidden && lost != LostSet::NONE {
            let a = self.telemetry_gain;
            for (i, w) in self.telemetry.iter_mut().enumerate() {
                if lost.is_lost(i) {
                    let cmd = vehicle.speed_for_force(i, f_cmd[i].clamp(vehicle.f_min, vehicle.f_max));
                    *w += (cmd - *w) * a;
                }
            }
        }
        self.record_state(cfg, x);
    }

    /// Keeps the last `obs_delay + 1` states for the delayed observation.
    pub fn record_state(&mut self, cfg: &TaskConfig, x: &State) {
        let d = cfg.realism.obs_delay as usize;
        if d > 0 {
            if self.state_line.len() > d {
                self.state_line.pop_front();
            }
            let mut a = [0.0; 17];
            a.copy_from_slice(x.as_slice());
            self.state_line.push_back(a);
        }
    }

    /// The state the observation shows: `obs_delay` substeps old (the current one without delay).
    pub fn observed_state(&self, cfg: &TaskConfig, current: &State) -> State {
        match self.state_line.front() {
            Some(old) if cfg.realism.obs_delay > 0 => State::from_column_slice(old),
            _ => *current,
        }
    }

    /// At the end of a control step (and at reset): this step's sensor noise, and the drift and
    /// bias random walks over `dt`.
    pub fn draw_noise(&mut self, cfg: &TaskConfig, dt: f64) {
        let s = cfg.realism.sensors;
        if s.is_ideal() {
            return;
        }
        let sq = dt.sqrt();
        for i in 0..3 {
            let n = self.normal();
            self.pos_drift[i] += s.pos_drift * sq * n;
            let n = self.normal();
            self.gyro_bias[i] += s.gyro_bias_walk * sq * n;
        }
        let stds = [s.pos_std, s.vel_std, s.att_std, s.gyro_std];
        for (k, std) in stds.iter().enumerate() {
            for i in 0..3 {
                self.noise[3 * k + i] = std * self.normal();
            }
        }
    }

    /// The observation as measured: the (possibly delayed) clean one, the failure display
    /// (mask or telemetry), then the sensor errors. Stays inside the observation space.
    pub fn measure(&self, cfg: &TaskConfig, model: &Model, lost: LostSet, clean: Obs) -> Obs {
        let re = &cfg.realism;
        let mut o = clean;
        let v = &model.vehicle;
        match re.observe_failure {
            ObserveFailure::Mask => {
                for i in 0..4 {
                    o[obs::LOST.start + i] = (1.0 - self.effectiveness[i]) as f32;
                }
            }
            ObserveFailure::Hidden => {
                for i in 0..4 {
                    o[obs::LOST.start + i] = 0.0;
                    if lost.is_lost(i) {
                        let w = self.telemetry[i];
                        o[obs::THRUST.start + i] = (v.kappa_f * w * w).min(v.f_max) as f32;
                    }
                }
            }
        }
        let s = re.sensors;
        if s.is_ideal() {
            return o;
        }
        let n = &self.noise;
        for i in 0..3 {
            o[obs::POS.start + i] += (n[i] + self.pos_drift[i]) as f32;
            o[obs::VEL.start + i] += n[3 + i] as f32;
            let rate = o[obs::RATES.start + i] as f64 + n[9 + i] + self.gyro_bias[i];
            o[obs::RATES.start + i] = rate.clamp(-s.gyro_range, s.gyro_range) as f32;
        }
        if s.att_std > 0.0 {
            let r = obs::ROT.start;
            let m = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_fn(|i, j| o[r + 3 * i + j] as f64));
            let noisy = m * Rotation3::new(Vector3::new(n[6], n[7], n[8]));
            for i in 0..3 {
                for j in 0..3 {
                    o[r + 3 * i + j] = noisy[(i, j)].clamp(-1.0, 1.0) as f32;
                }
            }
        }
        o
    }

    /// The truth for metrics: effectiveness and failure times.
    pub fn truth(&self) -> ([f64; 4], [f64; 4]) {
        (self.effectiveness, self.failure_time.map(|t| t.unwrap_or(f64::INFINITY)))
    }
}
