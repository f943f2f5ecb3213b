//! Fixed-step classical RK4 with the motor command held over the step (zero-order hold).

use crate::dynamics::{Model, State, PROP, QUAT};

/// One RK4 step of length `dt` (s). The quaternion is renormalised afterwards: RK4 does not
/// preserve the unit norm, and the drift would otherwise scale thrust direction and rates.
#[inline]
pub fn rk4_step(model: &Model, x: &State, speed_cmd: &[f64; 4], dt: f64) -> State {
    let mut x0 = *x;
    if model.ideal_motors() {
        // sigma_mot = 0: speeds follow the command instantly.
        for i in 0..4 {
            x0[PROP + i] = speed_cmd[i];
        }
    }
    let k1 = model.derivative(&x0, speed_cmd);
    let k2 = model.derivative(&(x0 + k1 * (0.5 * dt)), speed_cmd);
    let k3 = model.derivative(&(x0 + k2 * (0.5 * dt)), speed_cmd);
    let k4 = model.derivative(&(x0 + k3 * dt), speed_cmd);
    let mut out = x0 + (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0);
    normalize_quaternion(&mut out);
    out
}

#[inline(always)]
pub fn normalize_quaternion(x: &mut State) {
    let n =
        (x[QUAT] * x[QUAT] + x[QUAT + 1] * x[QUAT + 1] + x[QUAT + 2] * x[QUAT + 2] + x[QUAT + 3] * x[QUAT + 3]).sqrt();
    if n > 0.0 && n.is_finite() {
        for i in 0..4 {
            x[QUAT + i] /= n;
        }
    }
}
