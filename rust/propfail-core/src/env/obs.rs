//! The observation layout, named once. Every reader (the LQR controller here, the Python
//! package through `propfail.OBS`) uses these names instead of indices.

use crate::dynamics::{self, STATE_DIM};
use crate::kernel;
use std::ops::Range;

/// Length of the observation vector.
pub const OBS_DIM: usize = 26;
/// One observation (float32, as the envs return it).
pub type Obs = [f32; OBS_DIM];

/// Position minus setpoint, inertial frame, z up (m).
pub const POS: Range<usize> = 0..3;
/// Velocity, inertial frame (m/s).
pub const VEL: Range<usize> = 3..6;
/// Rotation matrix body-to-inertial, row-major (-): row 2 is the inertial z axis in body axes,
/// its last entry the vertical component of the body z axis.
pub const ROT: Range<usize> = 6..15;
/// Body rates p, q, r (rad/s), the paper's `omega_body`.
pub const RATES: Range<usize> = 15..18;
/// Thrust of propellers 1-4 from the motor speeds (N).
pub const THRUST: Range<usize> = 18..22;
/// Lost mask of propellers 1-4 (1 = lost).
pub const LOST: Range<usize> = 22..26;

/// Name, index range, unit and meaning of each block, in order; the blocks tile `0..OBS_DIM`.
pub const LAYOUT: [(&str, Range<usize>, &str, &str); 6] = [
    ("pos", POS, "m", "position minus setpoint, inertial frame, z up"),
    ("vel", VEL, "m/s", "velocity, inertial frame"),
    ("rot", ROT, "-", "rotation matrix body-to-inertial, row-major"),
    ("rates", RATES, "rad/s", "body rates p, q, r"),
    ("thrust", THRUST, "N", "thrust of propellers 1-4 (from motor speed)"),
    ("lost", LOST, "-", "lost mask of propellers 1-4 (1 = lost)"),
];

/// The observation of state `x` as an ideal sensor shows it, nothing clamped: position minus
/// `setpoint`, velocity, the rotation matrix ([`kernel::rotation_matrix`]), body rates, then
/// `thrust` (N) and the `lost` mask as given; each value computed in f64 and rounded to f32.
pub fn observation(x: &[f64; STATE_DIM], setpoint: &[f64; 3], thrust: &[f64; 4], lost: &[f32; 4]) -> Obs {
    let mut o = [0f32; OBS_DIM];
    for i in 0..3 {
        o[POS.start + i] = (x[dynamics::POS + i] - setpoint[i]) as f32;
        o[VEL.start + i] = x[dynamics::VEL + i] as f32;
        o[RATES.start + i] = x[dynamics::OMEGA + i] as f32;
    }
    let q = dynamics::QUAT;
    let r = kernel::rotation_matrix(&[x[q], x[q + 1], x[q + 2], x[q + 3]]);
    for i in 0..9 {
        o[ROT.start + i] = r[i] as f32;
    }
    for i in 0..4 {
        o[THRUST.start + i] = thrust[i] as f32;
        o[LOST.start + i] = lost[i];
    }
    o
}

/// Keeps the rotation entries inside the observation space's [-1, 1] (rounding can leave an
/// entry of a unit quaternion's matrix an ulp outside). Clamping after the rounding to f32 is
/// the same as before it: the rounding is monotonic and +-1 are f32 values.
pub fn clamp_rotation(o: &mut Obs) {
    for v in &mut o[ROT] {
        *v = v.clamp(-1.0, 1.0);
    }
}

/// The true observation (`propfail._core.true_obs`): [`observation`] with the thrust
/// kappa_f omega^2 times the propeller's true `effectiveness`, the mask zero, nothing clamped:
/// what an ideal sensor shows whatever the env's sensors and failure display hide. The thrust
/// is rounded as `kappa_f (omega^2) effectiveness`, the order the evaluation's records were
/// written with (the env's own observation rounds `(kappa_f omega) omega`).
pub fn true_obs(x: &[f64; STATE_DIM], setpoint: &[f64; 3], kappa_f: f64, effectiveness: &[f64; 4]) -> Obs {
    let thrust: [f64; 4] = std::array::from_fn(|i| {
        let w = x[dynamics::PROP + i];
        kappa_f * (w * w) * effectiveness[i]
    });
    observation(x, setpoint, &thrust, &[0.0; 4])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_tile_the_observation_and_the_state() {
        let mut next = 0;
        for (_, r, _, _) in LAYOUT {
            assert_eq!(r.start, next);
            next = r.end;
        }
        assert_eq!(next, OBS_DIM);
        let mut next = 0;
        for (_, r, _, _) in dynamics::STATE_LAYOUT {
            assert_eq!(r.start, next);
            next = r.end;
        }
        assert_eq!(next, STATE_DIM);
    }

    #[test]
    fn true_obs_is_the_unclamped_observation() {
        let mut x = [0.0; STATE_DIM];
        x[dynamics::POS + 2] = 3.0;
        x[dynamics::QUAT] = 1.0;
        x[dynamics::PROP] = -500.0;
        let o = true_obs(&x, &[0.0, 0.0, 1.0], 2.0e-6, &[0.5, 1.0, 1.0, 1.0]);
        assert_eq!(o[POS.start + 2], 2.0);
        assert_eq!(&o[ROT], &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
        assert_eq!(o[THRUST.start], (2.0e-6 * 250_000.0 * 0.5) as f32);
        assert_eq!(&o[LOST], &[0.0; 4]);
    }
}
