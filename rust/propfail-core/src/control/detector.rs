//! The failure detector's pieces (docs/recovery-controller.md): lost sets as bits (bit i:
//! propeller i + 1), the torque signature of each propeller, the controller's own motor model,
//! and the identification of a lost set from the residual torque an alarm summed.
//!
//! The arithmetic follows `propfail.policies.recovery`'s numpy reference operation by operation
//! (sums left to right, no fused multiply-add), so the two agree to the bit.

/// Spin sense of propellers 1..4 (1 and 3 negative).
pub const SPIN: [f64; 4] = [-1.0, 1.0, -1.0, 1.0];

/// Torque signature per N of thrust of propellers 1..4, in force units (tau_x / l, tau_y / l,
/// tau_z / kappa_tau): propeller i lost with thrust f_i leaves the residual -f_i SIGNATURES[i].
pub const SIGNATURES: [[f64; 3]; 4] = [[0.0, -1.0, 1.0], [1.0, 0.0, -1.0], [0.0, 1.0, 1.0], [-1.0, 0.0, -1.0]];

/// The lost sets a recovery controller is designed for: one lost, two opposing, three lost.
pub const FLOWN_SETS: [u8; 10] = [0b0001, 0b0010, 0b0100, 0b1000, 0b0101, 0b1010, 0b1110, 0b1101, 0b1011, 0b0111];

/// One lost, two opposing, or three lost.
pub fn is_paper_case(bits: u8) -> bool {
    matches!(bits.count_ones(), 1 | 3) || bits == 0b0101 || bits == 0b1010
}

/// The lost set the controller flies for the lost set `bits` (1..=14): itself when it is a
/// paper case; an adjacent pair is flown as three lost (the lower-numbered remaining propeller
/// off too).
pub fn flown_set(bits: u8) -> u8 {
    if is_paper_case(bits) {
        return bits;
    }
    let first_remaining = (0..4).find(|i| bits >> i & 1 == 0).unwrap_or(0);
    bits | (1 << first_remaining)
}

/// New lost sets (bits of the newly lost propellers) the identification considers, in the
/// order it tries them (the first of equal fits wins).
pub fn candidates(lost_bits: u8) -> Vec<u8> {
    if lost_bits == 0 {
        return vec![0b0001, 0b0010, 0b0100, 0b1000, 0b0101, 0b1010, 0b1110, 0b1101, 0b1011, 0b0111];
    }
    if lost_bits.count_ones() >= 3 {
        return Vec::new();
    }
    (0..4).filter(|i| lost_bits >> i & 1 == 0).map(|i| 1u8 << i).collect()
}

/// The exact response of the first-order motor over one zero-order-hold interval of `duration`
/// s: a = exp(-duration / sigma), c1 = sigma / duration (1 - a), c2 = sigma / (2 duration)
/// (1 - a^2). Given, not computed here: numpy's exp, which the reference uses, is not libm's to
/// the bit.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorInterval {
    pub a: f64,
    pub c1: f64,
    pub c2: f64,
}

/// The nominal first-order motor (time constant `sigma` s, thrust `kappa_f` w^2) from speed
/// `w0` under the constant force command `cmd` over `interval`: (end speed, mean thrust).
pub fn motor_step(kappa_f: f64, sigma: f64, w0: f64, cmd: f64, interval: &MotorInterval) -> (f64, f64) {
    let wc = (cmd.max(0.0) / kappa_f).sqrt();
    if sigma <= 0.0 {
        return (wc, crate::kernel::thrust(kappa_f, wc));
    }
    let d = w0 - wc;
    (wc + d * interval.a, kappa_f * (wc * wc + 2.0 * wc * d * interval.c1 + d * d * interval.c2))
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The newly lost set whose signature, scaled by the best alpha in [0, 1.5], best fits the
/// residual summed over an alarm (force units), given each propeller's summed predicted thrust:
/// its bits, or None where no candidate fits within the relative misfit `max_misfit`.
pub fn identify(summed_residual: &[f64; 3], summed_thrust: &[f64; 4], lost_bits: u8, max_misfit: f64) -> Option<u8> {
    let r = summed_residual;
    let nr = dot(r, r);
    let mut best: Option<u8> = None;
    let mut best_err = f64::INFINITY;
    for cand in candidates(lost_bits) {
        let mut sum: Option<[f64; 3]> = None;
        for i in (0..4).filter(|i| cand >> i & 1 == 1) {
            let term: [f64; 3] = std::array::from_fn(|j| summed_thrust[i] * SIGNATURES[i][j]);
            sum = Some(match sum {
                None => term,
                Some(s) => std::array::from_fn(|j| s[j] + term[j]),
            });
        }
        let s = sum.map(|s| s.map(|x| -x)).unwrap_or([0.0; 3]);
        let ns = dot(&s, &s);
        if ns <= 0.0 {
            continue;
        }
        let alpha = (dot(r, &s) / ns).clamp(0.0, 1.5);
        let d: [f64; 3] = std::array::from_fn(|j| r[j] - alpha * s[j]);
        let err = dot(&d, &d) / nr.max(1e-12);
        if err < best_err - 1e-9 {
            best = Some(cand);
            best_err = err;
        }
    }
    best.filter(|_| best_err.sqrt() <= max_misfit)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flown_sets_are_the_paper_cases() {
        assert_eq!(flown_set(0b1000), 0b1000);
        assert_eq!(flown_set(0b1010), 0b1010);
        assert_eq!(flown_set(0b1100), 0b1101, "an adjacent pair flies as three, propeller 1 off too");
        assert_eq!(flown_set(0b0011), 0b0111);
        for b in 1..15u8 {
            assert!(FLOWN_SETS.contains(&flown_set(b)), "{b:04b}");
        }
        assert_eq!(candidates(0b1000), vec![1, 2, 4]);
        assert!(candidates(0b1110).is_empty());
    }

    #[test]
    fn identifies_a_lost_propeller_from_its_signature() {
        let thrust = [2.0, 2.1, 1.9, 2.0];
        for i in 0..4 {
            let r: [f64; 3] = std::array::from_fn(|j| -thrust[i] * SIGNATURES[i][j]);
            assert_eq!(identify(&r, &thrust, 0, 0.5), Some(1 << i));
        }
        // A residual no signature explains: no identification.
        assert_eq!(identify(&[1.0, 1.0, 0.0], &thrust, 0b0001, 0.1), None);
    }

    #[test]
    fn motor_step_reaches_the_command_without_lag() {
        let (w, f) = motor_step(1e-5, 0.0, 0.0, 2.0, &MotorInterval::default());
        assert!((f - 2.0).abs() < 1e-12 && (w * w * 1e-5 - 2.0).abs() < 1e-12);
    }
}
