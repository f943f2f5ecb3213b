//! One env's memory of the `RecoveryController` (`recovery`), its switch to a lost set, and
//! its form as numbers for pickling.

use super::design::LqrDesign;
use super::detector;
use super::policy::ControllerState;
use crate::ParamError;

/// One env's memory.
#[derive(Clone, Debug)]
pub struct RecoveryState {
    /// Flying the recovery controller of `flown` (else healthy).
    pub recovering: bool,
    /// Identified lost set, and the set the controller flies (bits).
    pub lost: u8,
    pub flown: u8,
    /// Control step of the latest detection (-1: none), and every (step, lost set) of the episode.
    pub detected_at: i64,
    pub detections: Vec<(u64, u8)>,
    /// Control steps of the episode so far; the detector is disarmed before `quiet_until`.
    pub steps: u64,
    pub quiet_until: u64,
    /// The latest residual (force units) and the size of the predicted torque it was judged by.
    pub last_residual: [f64; 3],
    pub last_scale: f64,
    pub(super) prev_rates: [f64; 3],
    pub(super) prev_thrust: [f64; 4],
    /// Motor model speeds |omega_i| (rad/s), and the commanded forces (N), latest first.
    pub(super) w: [f64; 4],
    pub(super) hist: Vec<[f64; 4]>,
    /// The alarm's run: its length and its sums of residual and predicted thrust.
    pub(super) run: u64,
    pub(super) run_r: [f64; 3],
    pub(super) run_f: [f64; 4],
    /// a_I (m/s^2), kept over the switch.
    pub(super) integral: [f64; 3],
    /// Residual bias (force units).
    pub(super) bias: [f64; 3],
    /// Restarted, no observation of the episode yet.
    pub(super) fresh: bool,
    /// The recovery controller's memory while recovering.
    pub(super) controller: Option<ControllerState>,
}

/// Numbers of a [`RecoveryState`] before its command history (see [`RecoveryState::to_vec`]).
const FIXED: usize = 36;

impl RecoveryState {
    pub(super) fn new(delay_steps: usize) -> Self {
        RecoveryState {
            recovering: false,
            lost: 0,
            flown: 0,
            detected_at: -1,
            detections: Vec::new(),
            steps: 0,
            quiet_until: 0,
            last_residual: [0.0; 3],
            last_scale: 0.0,
            prev_rates: [0.0; 3],
            prev_thrust: [0.0; 4],
            w: [0.0; 4],
            hist: vec![[0.0; 4]; delay_steps + 2],
            run: 0,
            run_r: [0.0; 3],
            run_f: [0.0; 4],
            integral: [0.0; 3],
            bias: [0.0; 3],
            fresh: true,
            controller: None,
        }
    }

    /// An episode start: what the first observation does not overwrite.
    pub(super) fn restart(&mut self) {
        let hist = std::mem::take(&mut self.hist);
        let (w, prev_rates, prev_thrust, last_scale) = (self.w, self.prev_rates, self.prev_thrust, self.last_scale);
        *self = RecoveryState { hist, w, prev_rates, prev_thrust, last_scale, ..RecoveryState::new(0) };
    }

    pub(super) fn clear_run(&mut self) {
        self.run = 0;
        self.run_r = [0.0; 3];
        self.run_f = [0.0; 4];
    }

    pub(super) fn switch(&mut self, bits: u8, designs: &[Option<LqrDesign>], holdoff_steps: u64) {
        let flown = detector::flown_set(bits);
        self.lost = bits;
        self.flown = flown;
        self.recovering = true;
        self.detected_at = self.steps as i64;
        self.detections.push((self.steps, bits));
        self.quiet_until = self.steps.saturating_add(holdoff_steps);
        self.clear_run();
        self.bias = [0.0; 3];
        let design = designs[flown as usize].as_ref().expect("a design for every flown set");
        self.controller = Some(ControllerState::new(design));
        // The motor model: the newly lost propellers have stopped.
        for (i, w) in self.w.iter_mut().enumerate() {
            if bits >> i & 1 == 1 {
                *w = 0.0;
            }
        }
    }

    /// The memory as numbers, for pickling: recovering, lost, flown, detected_at, steps, the
    /// holdoff left, prev_rates (3), prev_thrust (4), w (4), run, run_r (3), run_f (4),
    /// integral (3), last_residual (3), last_scale, bias (3), fresh, the history (4 per step),
    /// the number of detections and (step, lost) of each, then the recovery controller's memory.
    pub fn to_vec(&self) -> Vec<f64> {
        let flag = |b: bool| f64::from(u8::from(b));
        let mut v = vec![
            flag(self.recovering),
            f64::from(self.lost),
            f64::from(self.flown),
            self.detected_at as f64,
            self.steps as f64,
            self.quiet_until.saturating_sub(self.steps) as f64,
        ];
        v.extend_from_slice(&self.prev_rates);
        v.extend_from_slice(&self.prev_thrust);
        v.extend_from_slice(&self.w);
        v.push(self.run as f64);
        v.extend_from_slice(&self.run_r);
        v.extend_from_slice(&self.run_f);
        v.extend_from_slice(&self.integral);
        v.extend_from_slice(&self.last_residual);
        v.push(self.last_scale);
        v.extend_from_slice(&self.bias);
        v.push(flag(self.fresh));
        debug_assert_eq!(v.len(), FIXED);
        for h in &self.hist {
            v.extend_from_slice(h);
        }
        v.push(self.detections.len() as f64);
        for &(step, bits) in &self.detections {
            v.extend_from_slice(&[step as f64, f64::from(bits)]);
        }
        if let Some(c) = &self.controller {
            v.extend(c.to_vec());
        }
        v
    }

    /// The inverse of [`Self::to_vec`]; checked.
    pub(super) fn from_vec(v: &[f64], delay_steps: usize, designs: &[Option<LqrDesign>]) -> Result<Self, ParamError> {
        let bad = |why: &str| ParamError::new("state", format!("recovery memory: {why}"));
        if !v.iter().all(|x| x.is_finite()) {
            return Err(bad("must be finite"));
        }
        let count = |x: f64, max: f64| -> Result<u64, ParamError> {
            if x >= 0.0 && x.fract() == 0.0 && x <= max {
                Ok(x as u64)
            } else {
                Err(bad("counter out of range"))
            }
        };
        let hist_end = FIXED + 4 * (delay_steps + 2);
        if v.len() <= hist_end {
            return Err(bad("too short"));
        }
        let mut s = RecoveryState::new(delay_steps);
        let big = 2f64.powi(53);
        s.recovering = count(v[0], 1.0)? == 1;
        s.lost = count(v[1], 14.0)? as u8;
        s.flown = count(v[2], 14.0)? as u8;
        let consistent = if s.recovering {
            s.lost != 0 && s.flown == detector::flown_set(s.lost)
        } else {
            s.lost == 0 && s.flown == 0
        };
        if !consistent {
            return Err(bad("lost and flown sets do not match the mode"));
        }
        s.detected_at = if v[3] == -1.0 { -1 } else { count(v[3], big)? as i64 };
        s.steps = count(v[4], big)?;
        s.quiet_until = s.steps.saturating_add(count(v[5], big)?);
        let arr = |at: usize, out: &mut [f64]| out.copy_from_slice(&v[at..at + out.len()]);
        arr(6, &mut s.prev_rates);
        arr(9, &mut s.prev_thrust);
        arr(13, &mut s.w);
        s.run = count(v[17], big)?;
        arr(18, &mut s.run_r);
        arr(21, &mut s.run_f);
        arr(25, &mut s.integral);
        arr(28, &mut s.last_residual);
        s.last_scale = v[31];
        arr(32, &mut s.bias);
        s.fresh = count(v[35], 1.0)? == 1;
        for (k, h) in s.hist.iter_mut().enumerate() {
            arr(FIXED + 4 * k, h);
        }
        let n_det = count(v[hist_end], ((v.len() - hist_end - 1) / 2) as f64)? as usize;
        for k in 0..n_det {
            let at = hist_end + 1 + 2 * k;
            let bits = count(v[at + 1], 14.0)? as u8;
            if bits == 0 {
                return Err(bad("a detection of no propeller"));
            }
            s.detections.push((count(v[at], big)?, bits));
        }
        let rest = &v[hist_end + 1 + 2 * n_det..];
        if s.recovering {
            let design = designs[s.flown as usize].as_ref().ok_or_else(|| bad("no design for the flown set"))?;
            s.controller = Some(ControllerState::from_vec(design, rest)?);
        } else if !rest.is_empty() {
            return Err(bad("controller memory while healthy"));
        }
        Ok(s)
    }
}
