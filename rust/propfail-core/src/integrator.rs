//! Fixed-step classical RK4 with the motor command held over the step (zero-order hold).

use crate::dynamics::{to_array, Model, State, QUAT};
use crate::kernel;

/// One RK4 step of length `dt` (s). The quaternion is renormalised afterwards: RK4 does not
/// preserve the unit norm, and the drift would otherwise scale thrust direction and rates.
/// The arithmetic is [`kernel::rk4`] on one lane.
#[inline]
pub fn rk4_step(model: &Model, x: &State, speed_cmd: &[f64; 4], dt: f64) -> State {
    State::from(kernel::rk4(&model.kernel_consts(), model.variant(), &to_array(x), speed_cmd, dt))
}

/// Renormalises the state's quaternion in place ([`kernel::normalized`], the step's own).
#[inline(always)]
pub fn normalize_quaternion(x: &mut State) {
    let q = kernel::normalized(&[x[QUAT], x[QUAT + 1], x[QUAT + 2], x[QUAT + 3]]);
    x.fixed_rows_mut::<4>(QUAT).copy_from_slice(&q);
}
