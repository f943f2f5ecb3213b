//! The feature map a feed-forward network flies with on the in-flight tasks (Python's
//! `propfail.policies.HistoryFeatures`): from raw observations of a batch to the network's
//! input, with memory per env.
//!
//! A failure in flight shows only in how the vehicle moves, so besides the observation the map
//! gives the recent changes of the body rates, velocity and reported thrusts, an integral of the
//! position error, and optionally the propellers' clocks, the arrest point of a fall and
//! fine-scale copies of the rates and the up direction. Every quantity is computed in f64 in the
//! order numpy computes it, so that the output (f32) is the same bit for bit.

use crate::env::obs::{self, OBS_DIM};
use crate::ParamError;

/// Rates (3), velocity (3), thrusts (4): the observation entries that are differenced.
const N_DIFF: usize = 10;
/// The arrest rule (`propfail.policies.handover.ArrestPoint`): a fall is a vertical velocity
/// below `FALL_VZ` (m/s), arrested at the first step after it with v_z above `ARREST_VZ`.
pub const FALL_VZ: f64 = -5.0;
pub const ARREST_VZ: f64 = -2.0;
/// The largest `history` (steps).
pub const MAX_HISTORY: usize = 16;

/// The map's settings (Python's `FEATURE_DEFAULTS`).
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureSettings {
    /// Control steps of changes kept, 1..=16.
    pub history: usize,
    /// |position error| (m) below which the integral runs, per axis.
    pub integral_band: f64,
    /// The integral's clamp (m s).
    pub integral_limit: f64,
    /// The clocks' clip (s); 0: no clocks.
    pub clock_max: f64,
    /// The thrust (N) above which a propeller's clock restarts.
    pub clock_thrust: f64,
    /// The arrest flag and the position relative to the arrest point.
    pub arrest_point: bool,
    /// The fine-scale copies' time constant (s); 0: none.
    pub fine_tau: f64,
}

impl Default for FeatureSettings {
    fn default() -> Self {
        FeatureSettings {
            history: 2,
            integral_band: 3.0,
            integral_limit: 3.0,
            clock_max: 0.0,
            clock_thrust: 0.3,
            arrest_point: false,
            fine_tau: 0.0,
        }
    }
}

impl FeatureSettings {
    /// Checks every setting (the ranges Python's `HistoryFeatures` documents).
    pub fn check(&self) -> Result<(), ParamError> {
        if !(1..=MAX_HISTORY).contains(&self.history) {
            return Err(ParamError::new("history", format!("expected an int in 1..16, got {}", self.history)));
        }
        for (field, v) in [("integral_band", self.integral_band), ("integral_limit", self.integral_limit)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ParamError::new(field, format!("must be finite and > 0 (m, m s), got {v}")));
            }
        }
        if !(self.clock_max.is_finite() && (0.0..=60.0).contains(&self.clock_max)) {
            return Err(ParamError::new(
                "clock_max",
                format!("must be in [0, 60] s (0: no clocks), got {}", self.clock_max),
            ));
        }
        if !(self.clock_thrust.is_finite() && self.clock_thrust > 0.0) {
            return Err(ParamError::new(
                "clock_thrust",
                format!("must be finite and > 0 (N), got {}", self.clock_thrust),
            ));
        }
        if !(self.fine_tau.is_finite() && (0.0..=60.0).contains(&self.fine_tau)) {
            return Err(ParamError::new(
                "fine_tau",
                format!("must be in [0, 60] s (0: no fine-scale copies), got {}", self.fine_tau),
            ));
        }
        Ok(())
    }

    /// The number of features per env.
    pub fn size(&self) -> usize {
        OBS_DIM
            + self.history * N_DIFF
            + 3
            + if self.clock_max > 0.0 { 4 } else { 0 }
            + if self.arrest_point { 4 } else { 0 }
            + if self.fine_tau > 0.0 { 9 } else { 0 }
    }
}

/// One env's memory.
#[derive(Clone, Debug)]
struct Memory {
    /// The differenced entries of the last `history` observations, latest first.
    past: Vec<[f64; N_DIFF]>,
    integral: [f64; 3],
    clock: [f64; 4],
    /// The exponential means of the rates and the up direction (body axes).
    mean: [f64; 6],
    fell: bool,
    arrested: bool,
    point: [f64; 3],
    /// Restarted: the history fills with the episode's first observation.
    fresh: bool,
}

impl Memory {
    fn new(history: usize) -> Self {
        Memory {
            past: vec![[0.0; N_DIFF]; history],
            integral: [0.0; 3],
            clock: [0.0; 4],
            mean: [0.0; 6],
            fell: false,
            arrested: false,
            point: [0.0; 3],
            fresh: true,
        }
    }

    fn restart(&mut self) {
        self.integral = [0.0; 3];
        self.clock = [0.0; 4];
        self.fell = false;
        self.arrested = false;
        self.point = [0.0; 3];
        self.fresh = true;
    }
}

/// The feature map over a batch of `num_envs` envs at control period `dt`.
#[derive(Clone, Debug)]
pub struct HistoryFeatures {
    settings: FeatureSettings,
    dt: f64,
    /// 1 - exp(-dt / fine_tau): the exponential means' step.
    fine_step: f64,
    memory: Vec<Memory>,
}

impl HistoryFeatures {
    pub fn new(settings: FeatureSettings, dt: f64, num_envs: usize) -> Result<Self, ParamError> {
        settings.check()?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ParamError::new("control_dt", format!("must be finite and > 0 (s), got {dt}")));
        }
        let fine_step = if settings.fine_tau > 0.0 { 1.0 - (-dt / settings.fine_tau).exp() } else { 0.0 };
        let memory = vec![Memory::new(settings.history); num_envs];
        Ok(HistoryFeatures { settings, dt, fine_step, memory })
    }

    pub fn settings(&self) -> &FeatureSettings {
        &self.settings
    }

    pub fn num_envs(&self) -> usize {
        self.memory.len()
    }

    /// Features per env.
    pub fn size(&self) -> usize {
        self.settings.size()
    }

    /// Starts the envs of `mask` afresh.
    pub fn reset(&mut self, mask: &[bool]) {
        for (m, &r) in self.memory.iter_mut().zip(mask) {
            if r {
                m.restart();
            }
        }
    }

    /// Numbers per env in [`Self::memory`].
    pub fn memory_len(&self) -> usize {
        self.settings.history * N_DIFF + 19
    }

    /// The memory as numbers (num_envs x `memory_len`), for pickling: the past changes' entries
    /// (latest first), integral (3), clocks (4), means (6), fell, arrested, arrest point (3),
    /// fresh.
    pub fn memory(&self) -> Vec<f64> {
        let mut v = Vec::with_capacity(self.memory.len() * self.memory_len());
        for m in &self.memory {
            m.past.iter().for_each(|p| v.extend_from_slice(p));
            v.extend_from_slice(&m.integral);
            v.extend_from_slice(&m.clock);
            v.extend_from_slice(&m.mean);
            v.extend([f64::from(u8::from(m.fell)), f64::from(u8::from(m.arrested))]);
            v.extend_from_slice(&m.point);
            v.push(f64::from(u8::from(m.fresh)));
        }
        v
    }

    /// The inverse of [`Self::memory`]; checked (length, finite, flags 0 or 1), unchanged on error.
    pub fn set_memory(&mut self, v: &[f64]) -> Result<(), ParamError> {
        let len = self.memory_len();
        let bad = |why: String| ParamError::new("memory", format!("feature memory: {why}"));
        if v.len() != self.memory.len() * len {
            return Err(bad(format!("expected {} numbers, got {}", self.memory.len() * len, v.len())));
        }
        if !v.iter().all(|x| x.is_finite()) {
            return Err(bad("must be finite".into()));
        }
        let h = self.settings.history * N_DIFF;
        let flag = |x: f64| {
            if x == 0.0 || x == 1.0 {
                Ok(x == 1.0)
            } else {
                Err(bad(format!("a flag must be 0 or 1, got {x}")))
            }
        };
        let mut out = self.memory.clone();
        for (m, c) in out.iter_mut().zip(v.chunks_exact(len)) {
            for (j, p) in m.past.iter_mut().enumerate() {
                p.copy_from_slice(&c[j * N_DIFF..(j + 1) * N_DIFF]);
            }
            m.integral.copy_from_slice(&c[h..h + 3]);
            m.clock.copy_from_slice(&c[h + 3..h + 7]);
            m.mean.copy_from_slice(&c[h + 7..h + 13]);
            m.fell = flag(c[h + 13])?;
            m.arrested = flag(c[h + 14])?;
            m.point.copy_from_slice(&c[h + 15..h + 18]);
            m.fresh = flag(c[h + 18])?;
        }
        self.memory = out;
        Ok(())
    }

    /// One step: observations (num_envs x 26) -> features (num_envs x size), advancing the
    /// memory. `obs` must be finite (the caller checks).
    pub fn step(&mut self, obs: &[f32], out: &mut [f32]) {
        let size = self.size();
        debug_assert_eq!(obs.len(), self.memory.len() * OBS_DIM);
        debug_assert_eq!(out.len(), self.memory.len() * size);
        for ((m, o), f) in self.memory.iter_mut().zip(obs.chunks_exact(OBS_DIM)).zip(out.chunks_exact_mut(size)) {
            step_one(&self.settings, self.dt, self.fine_step, m, o, f);
        }
    }
}

// The per-axis index loops follow the numpy code this replaces, axis by axis.
#[allow(clippy::needless_range_loop)]
fn step_one(s: &FeatureSettings, dt: f64, fine_step: f64, m: &mut Memory, o: &[f32], out: &mut [f32]) {
    let at = |r: std::ops::Range<usize>, i: usize| f64::from(o[r.start + i]);
    let mut now = [0.0f64; N_DIFF];
    for i in 0..3 {
        now[i] = at(obs::RATES, i);
        now[3 + i] = at(obs::VEL, i);
    }
    for i in 0..4 {
        now[6 + i] = at(obs::THRUST, i);
    }
    // rates, then the third row of R (the inertial vertical in body axes)
    let mut fine = [0.0f64; 6];
    for i in 0..3 {
        fine[i] = at(obs::RATES, i);
        fine[3 + i] = at(obs::ROT, 6 + i);
    }
    if m.fresh {
        for p in m.past.iter_mut() {
            *p = now;
        }
        if s.fine_tau > 0.0 {
            m.mean = fine;
        }
        m.fresh = false;
    }
    let mut k = 0;
    for v in o {
        out[k] = *v;
        k += 1;
    }
    // changes over each of the last `history` steps: past[j] is the observation j + 1 steps ago
    let mut newer = now;
    for p in m.past.iter_mut() {
        for i in 0..N_DIFF {
            out[k] = ((newer[i] - p[i]) / dt) as f32;
            k += 1;
        }
        std::mem::swap(&mut newer, p);
    }
    let mut e = [0.0f64; 3];
    for i in 0..3 {
        e[i] = at(obs::POS, i);
        let add = if e[i].abs() < s.integral_band { e[i] } else { 0.0 };
        m.integral[i] = (m.integral[i] + add * dt).clamp(-s.integral_limit, s.integral_limit);
        out[k] = m.integral[i] as f32;
        k += 1;
    }
    if s.clock_max > 0.0 {
        // numpy compares the float32 thrust with the threshold as float32 (a Python float is weak)
        let threshold = s.clock_thrust as f32;
        for i in 0..4 {
            let on = o[obs::THRUST.start + i] > threshold;
            m.clock[i] = if on { 0.0 } else { (m.clock[i] + dt).min(s.clock_max) };
            out[k] = m.clock[i] as f32;
            k += 1;
        }
    }
    if s.arrest_point {
        let v_z = at(obs::VEL, 2);
        let now_arrested = m.fell && !m.arrested && v_z > ARREST_VZ;
        if now_arrested {
            m.point = e;
        }
        m.arrested |= now_arrested;
        m.fell |= v_z < FALL_VZ;
        out[k] = if m.arrested { 1.0 } else { 0.0 };
        k += 1;
        for i in 0..3 {
            out[k] = if m.arrested { (e[i] - m.point[i]) as f32 } else { 0.0 };
            k += 1;
        }
    }
    if s.fine_tau > 0.0 {
        let mut dev = [0.0f64; 6];
        for i in 0..6 {
            dev[i] = fine[i] - m.mean[i];
            m.mean[i] += dev[i] * fine_step;
        }
        for (i, d) in dev.iter().enumerate() {
            let scale = if i < 3 { 3.0 } else { 0.05 };
            out[k] = (d / scale).tanh() as f32;
            k += 1;
        }
        for i in 0..3 {
            out[k] = (at(obs::VEL, i) / 1.0).tanh() as f32;
            k += 1;
        }
    }
    debug_assert_eq!(k, out.len());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_follow_the_settings() {
        let mut s = FeatureSettings::default();
        assert_eq!(s.size(), 26 + 20 + 3);
        s.clock_max = 3.0;
        s.arrest_point = true;
        s.fine_tau = 0.5;
        assert_eq!(s.size(), 66);
    }

    #[test]
    fn bad_settings_name_the_field() {
        let s = FeatureSettings { history: 0, ..Default::default() };
        assert_eq!(s.check().unwrap_err().field, "history");
        let s = FeatureSettings { fine_tau: f64::NAN, ..Default::default() };
        assert_eq!(s.check().unwrap_err().field, "fine_tau");
    }

    #[test]
    fn first_step_has_no_change_and_the_integral_runs_inside_the_band() {
        let s = FeatureSettings::default();
        let mut f = HistoryFeatures::new(s.clone(), 0.01, 1).unwrap();
        let mut o = [0.0f32; OBS_DIM];
        o[obs::POS.start] = 1.0;
        o[obs::POS.start + 1] = 5.0; // outside the band
        let mut out = vec![0.0f32; s.size()];
        f.step(&o, &mut out);
        assert!(out[OBS_DIM..OBS_DIM + 20].iter().all(|&v| v == 0.0));
        assert_eq!(out[OBS_DIM + 20], 0.01);
        assert_eq!(out[OBS_DIM + 21], 0.0);
        o[obs::RATES.start] = 1.0;
        f.step(&o, &mut out);
        assert_eq!(out[OBS_DIM], 100.0); // 1 rad/s in 0.01 s
        assert_eq!(out[OBS_DIM + 10], 0.0); // two steps ago: the first observation
    }
}
