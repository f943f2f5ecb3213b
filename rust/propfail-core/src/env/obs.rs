//! The observation layout, named once. Every reader (the LQR controller here, the Python
//! package through `propfail.OBS`) uses these names instead of indices.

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_tile_the_observation() {
        let mut next = 0;
        for (_, r, _, _) in LAYOUT {
            assert_eq!(r.start, next);
            next = r.end;
        }
        assert_eq!(next, OBS_DIM);
    }
}
