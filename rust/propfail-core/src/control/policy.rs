//! The batched cascaded controller. Each env has a small state: spin-up flag, the outer loop's
//! held output, and the orbit filter of the outer loop's feedback.

use super::design::LqrDesign;
use crate::env::obs::{self, OBS_DIM};
use nalgebra::{DVector, Vector3};
use rayon::prelude::*;

/// Per-env controller memory.
#[derive(Clone, Debug)]
pub struct ControllerState {
    /// Still in the spin-up phase (the LQR is not engaged yet).
    pub spin_up: bool,
    /// Control steps since the episode start.
    pub steps: u64,
    /// Desired primary axis, inertial frame (held between outer-loop updates).
    pub n_des: Vector3<f64>,
    /// Commanded total thrust (N), held between outer-loop updates.
    pub f_sum: f64,
    /// Integral of the (filtered) position error (m s), for the optional integral action.
    pub integral: [f64; 3],
    /// Ring buffer of (position error, velocity) for the orbit filter.
    window: Vec<[f64; 6]>,
    sum: [f64; 6],
    head: usize,
    filled: usize,
}

impl ControllerState {
    /// The memory as numbers, for pickling: spin_up, steps, n_des (3), f_sum, head, filled,
    /// sum (6), then the window (6 per sample).
    pub fn to_vec(&self) -> Vec<f64> {
        let mut v = vec![f64::from(u8::from(self.spin_up)), self.steps as f64];
        v.extend_from_slice(self.n_des.as_slice());
        v.extend_from_slice(&[self.f_sum, self.head as f64, self.filled as f64]);
        v.extend_from_slice(&self.sum);
        v.extend_from_slice(&self.integral);
        for w in &self.window {
            v.extend_from_slice(w);
        }
        v
    }

    /// The inverse of [`Self::to_vec`] for a controller of this design; checked.
    pub fn from_vec(design: &LqrDesign, v: &[f64]) -> Result<Self, crate::ParamError> {
        let mut s = ControllerState::new(design);
        let n = s.window.len();
        let bad = |why: &str| crate::ParamError::new("state", format!("controller memory: {why}"));
        if v.len() != 17 + 6 * n {
            return Err(bad(&format!("expected {} numbers, got {}", 17 + 6 * n, v.len())));
        }
        if !v.iter().all(|x| x.is_finite()) {
            return Err(bad("must be finite"));
        }
        let index = |x: f64, max: usize| -> Result<usize, crate::ParamError> {
            if x >= 0.0 && x.fract() == 0.0 && x <= max as f64 {
                Ok(x as usize)
            } else {
                Err(bad("counter out of range"))
            }
        };
        s.spin_up = v[0] != 0.0;
        s.steps = index(v[1], u64::MAX as usize)? as u64;
        s.n_des = Vector3::new(v[2], v[3], v[4]);
        s.f_sum = v[5];
        s.head = index(v[6], n.saturating_sub(1))?;
        s.filled = index(v[7], n)?;
        s.sum.copy_from_slice(&v[8..14]);
        s.integral.copy_from_slice(&v[14..17]);
        for (k, w) in s.window.iter_mut().enumerate() {
            w.copy_from_slice(&v[17 + 6 * k..23 + 6 * k]);
        }
        Ok(s)
    }

    /// Fresh memory at an episode start (or at a switch to this design).
    pub(crate) fn new(design: &LqrDesign) -> Self {
        ControllerState {
            spin_up: design.options.spin_up_rate > 0.0,
            steps: 0,
            n_des: Vector3::z(),
            f_sum: design.weight / design.n_bar[2],
            integral: [0.0; 3],
            window: vec![[0.0; 6]; design.filter_len],
            sum: [0.0; 6],
            head: 0,
            filled: 0,
        }
    }

    /// Mean of (e, v) over the last orbit period: removes the small periodic circle of the one-
    /// and three-lost solutions, which the outer loop would otherwise chase (docs/conventions.md, orbit filter).
    fn filter(&mut self, sample: [f64; 6]) -> [f64; 6] {
        let n = self.window.len();
        if n <= 1 {
            return sample;
        }
        if self.filled == n {
            let old = self.window[self.head];
            for (s, o) in self.sum.iter_mut().zip(old) {
                *s -= o;
            }
        } else {
            self.filled += 1;
        }
        self.window[self.head] = sample;
        for (s, x) in self.sum.iter_mut().zip(sample) {
            *s += x;
        }
        self.head = (self.head + 1) % n;
        std::array::from_fn(|i| self.sum[i] / self.filled as f64)
    }
}

/// The paper's controller for one vehicle and lost set, over a batch of envs.
pub struct LqrController {
    pub design: LqrDesign,
    states: Vec<ControllerState>,
}

impl LqrController {
    pub fn new(design: LqrDesign, num_envs: usize) -> Result<Self, crate::ParamError> {
        let max = crate::env::limits::MAX_NUM_ENVS;
        if num_envs == 0 || num_envs > max {
            return Err(crate::ParamError::new("num_envs", format!("must be in 1..={max}, got {num_envs}")));
        }
        let states = (0..num_envs).map(|_| ControllerState::new(&design)).collect();
        Ok(LqrController { design, states })
    }

    pub fn num_envs(&self) -> usize {
        self.states.len()
    }

    pub fn states(&self) -> &[ControllerState] {
        &self.states
    }

    /// Replaces every env's memory (as from [`ControllerState::to_vec`]); checked first.
    pub fn set_states(&mut self, states: &[Vec<f64>]) -> Result<(), crate::ParamError> {
        if states.len() != self.states.len() {
            return Err(crate::ParamError::new(
                "state",
                format!("expected memory of {} envs, got {}", self.states.len(), states.len()),
            ));
        }
        let new: Vec<ControllerState> =
            states.iter().map(|v| ControllerState::from_vec(&self.design, v)).collect::<Result<_, _>>()?;
        self.states = new;
        Ok(())
    }

    /// Forgets the memory of the envs in `mask` (episode starts).
    pub fn reset(&mut self, mask: &[bool]) {
        for (s, &m) in self.states.iter_mut().zip(mask) {
            if m {
                *s = ControllerState::new(&self.design);
            }
        }
    }

    /// Normalised actions (num_envs x 4, in [-1, 1]) for observations (num_envs x 26).
    pub fn act(&mut self, obs: &[f32], actions: &mut [f64]) {
        let d = &self.design;
        let work = |(st, (o, a)): (&mut ControllerState, (&[f32], &mut [f64]))| {
            a.copy_from_slice(&act_one(d, st, o));
        };
        if self.states.len() < 64 {
            self.states.iter_mut().zip(obs.chunks_exact(OBS_DIM).zip(actions.chunks_exact_mut(4))).for_each(work);
        } else {
            self.states
                .par_iter_mut()
                .zip(obs.par_chunks_exact(OBS_DIM).zip(actions.par_chunks_exact_mut(4)))
                .for_each(work);
        }
    }
}

/// Normalised actions for one env's observation (what [`LqrController::act`] gives it).
pub(crate) fn act_one(d: &LqrDesign, st: &mut ControllerState, o: &[f32]) -> [f64; 4] {
    let f = control_one(d, st, o);
    std::array::from_fn(|i| d.action_for_force(i, f[i]))
}

/// Motor forces (N) for one observation.
fn control_one(d: &LqrDesign, st: &mut ControllerState, o: &[f32]) -> [f64; 4] {
    let at = |i: usize| o[i] as f64;
    let e = Vector3::new(at(obs::POS.start), at(obs::POS.start + 1), at(obs::POS.start + 2));
    let v = Vector3::new(at(obs::VEL.start), at(obs::VEL.start + 1), at(obs::VEL.start + 2));
    let r: [f64; 9] = std::array::from_fn(|i| at(obs::ROT.start + i));
    let omega = Vector3::new(at(obs::RATES.start), at(obs::RATES.start + 1), at(obs::RATES.start + 2));
    let f_meas: [f64; 4] = std::array::from_fn(|i| at(obs::THRUST.start + i));

    // Outer loop (44)-(45), on the orbit-filtered feedback, sampled at outer_hz.
    let filt = st.filter([e.x, e.y, e.z, v.x, v.y, v.z]);
    let ki = d.options.integral_gain;
    if ki > 0.0 {
        let lim = d.options.integral_limit;
        for (acc, e) in st.integral.iter_mut().zip(filt) {
            *acc = (*acc + e * d.options.control_dt).clamp(-lim, lim);
        }
    }
    if st.steps.is_multiple_of(d.outer_every) {
        let (zeta, wn) = (d.options.zeta, d.options.omega_n);
        let ef = Vector3::new(filt[0], filt[1], filt[2]);
        let vf = Vector3::new(filt[3], filt[4], filt[5]);
        let mut acc = -vf * (2.0 * zeta * wn) - ef * (wn * wn);
        if ki > 0.0 {
            acc -= Vector3::from(st.integral) * ki;
        }
        // Keep the commanded tilt of the primary axis within max_tilt (not in the paper; only
        // matters for large offsets).
        let h = (acc.x * acc.x + acc.y * acc.y).sqrt();
        let h_max = (acc.z + d.gravity).max(0.1 * d.gravity) * d.options.max_tilt.tan();
        if h > h_max {
            acc.x *= h_max / h;
            acc.y *= h_max / h;
        }
        let thrust_dir = acc + Vector3::new(0.0, 0.0, d.gravity);
        let norm = thrust_dir.norm().max(1e-6);
        st.n_des = thrust_dir / norm;
        st.f_sum = d.mass * norm / d.n_bar[2];
    }
    st.steps += 1;

    // The desired axis in the body frame: R^T n_des (R row-major body-to-inertial).
    let nb = Vector3::new(
        r[0] * st.n_des.x + r[3] * st.n_des.y + r[6] * st.n_des.z,
        r[1] * st.n_des.x + r[4] * st.n_des.y + r[7] * st.n_des.z,
        r[2] * st.n_des.x + r[5] * st.n_des.y + r[8] * st.n_des.z,
    );

    if st.spin_up {
        // "Once this angular velocity exceeds 10 rad/s, the LQR controller is used" (V-D).
        if omega.norm() > d.options.spin_up_rate {
            st.spin_up = false;
        } else {
            return spin_up_forces(d, st, &nb, &omega);
        }
    }

    // Inner loop: u = -K s_e with s_e = (p - p, q - q, n_x - n_x, n_y - n_y, motor states).
    let m = d.inputs();
    let mut s = DVector::zeros(4 + m);
    s[0] = omega.x - d.omega_bar[0];
    s[1] = omega.y - d.omega_bar[1];
    s[2] = nb.x - d.n_bar[0];
    s[3] = nb.y - d.n_bar[1];
    let u_meas = d.map.inputs_from_forces(&f_meas, &d.f_bar);
    for k in 0..m {
        s[4 + k] = u_meas[k];
    }
    let u = -(&d.gain * s);
    d.map.forces(&u.as_slice()[..m], st.f_sum, &d.f_bar)
}

/// Spin-up: the opposing pair carries the weight (its reaction torques build yaw rate), its
/// difference keeps the desired axis n_des along body z about the axis it can torque; the other
/// running propeller idles at f_min.
fn spin_up_forces(d: &LqrDesign, st: &ControllerState, nb: &Vector3<f64>, omega: &Vector3<f64>) -> [f64; 4] {
    let mut f = [d.f_min; 4];
    for (i, fi) in f.iter_mut().enumerate() {
        if d.lost.is_lost(i) {
            *fi = 0.0;
        }
    }
    let Some((a, b)) = d.map.opposing_pair() else { return f };
    let (axis, sign) = d.map.torque_axis();
    let wc = d.options.spin_up_bandwidth;
    // Small-angle tilt of n_des from body z about `axis`, and the rate about it.
    let (err, rate) = if axis == 1 { (nb.x, omega.y) } else { (-nb.y, omega.x) };
    let torque = d.inertia_body_xy * (wc * wc * err - 2.0 * 0.7 * wc * rate);
    let diff = torque / (d.arm_length * sign);
    // Thrust acts along body z during spin-up, not along the primary axis: scale the vertical
    // demand m |a - g| (= f_sum n_z-bar) by the tilt of n_des from body z.
    let total = (st.f_sum * d.n_bar[2] / nb.z.max(0.7)).min(d.options.spin_up_thrust_max);
    f[a] = 0.5 * (total - diff);
    f[b] = 0.5 * (total + diff);
    f
}
