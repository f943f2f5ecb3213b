//! What the spin-up reads from an observation: the features phi of its law, and the vehicle's
//! thrust-to-weight and inertia ratios in the burst. Each in numpy's order of operations (the
//! Python package's reference), f64 throughout.

use super::law::N_FEATURES;
use crate::env::obs;
use crate::vehicle::Vehicle;

/// The nominal vehicle's numbers the features use.
#[derive(Clone, Copy, Debug)]
pub struct FeatureVehicle {
    /// I_xx, I_yy, I_zz of the whole vehicle (kg m^2).
    pub inertia: [f64; 3],
    /// Propeller I_zz (kg m^2).
    pub prop_izz: f64,
    pub kappa_f: f64,
    pub f_max: f64,
}

impl FeatureVehicle {
    pub fn of(v: &Vehicle) -> Self {
        FeatureVehicle { inertia: v.inertia_total, prop_izz: v.prop_inertia[1], kappa_f: v.kappa_f, f_max: v.f_max }
    }
}

#[inline]
pub(crate) fn at(o: &[f32], i: usize) -> f64 {
    o[i] as f64
}

/// numpy's maximum(a, 0.0): `a` where a >= 0 (-0.0 included), else 0.
#[inline]
fn max0(a: f64) -> f64 {
    if a >= 0.0 {
        a
    } else {
        0.0
    }
}

/// |a| of three, summed left to right as numpy's reduction over a row of three does.
#[inline]
pub(crate) fn norm3(a: [f64; 3]) -> f64 {
    ((a[0] * a[0] + a[1] * a[1]) + a[2] * a[2]).sqrt()
}

/// The 13 features of one observation: body rates p/50, q/50, r/30 (rad/s); the world's up in
/// body axes (3); v_z/10 (m/s); the direction of the angular momentum (body axes, nominal
/// inertia and propeller 1's momentum, omega_1 < 0) (3) and its vertical component L_up;
/// propeller 1's thrust / f_max; 1.
pub fn features(v: &FeatureVehicle, o: &[f32]) -> [f64; N_FEATURES] {
    let r0 = obs::RATES.start;
    let (p, q, r) = (at(o, r0), at(o, r0 + 1), at(o, r0 + 2));
    let up = [at(o, obs::ROT.start + 6), at(o, obs::ROT.start + 7), at(o, obs::ROT.start + 8)];
    let f1 = at(o, obs::THRUST.start);
    let w1 = -(max0(f1) / v.kappa_f).sqrt();
    let l = [v.inertia[0] * p, v.inertia[1] * q, v.inertia[2] * r + v.prop_izz * w1];
    let n = norm3(l) + 1e-9;
    let d = [l[0] / n, l[1] / n, l[2] / n];
    let l_up = (d[0] * up[0] + d[1] * up[1]) + d[2] * up[2];
    let vz = at(o, obs::VEL.start + 2);
    [p / 50.0, q / 50.0, r / 30.0, up[0], up[1], up[2], vz / 10.0, d[0], d[1], d[2], l_up, f1 / v.f_max, 1.0]
}

/// (x - 1) / 0.1 clipped to [-3, 3], 0 where not finite (numpy's nan_to_num then clip).
#[inline]
fn delta(ratio: f64) -> f64 {
    let d = (ratio - 1.0) / 0.1;
    if d.is_finite() {
        d.clamp(-3.0, 3.0)
    } else {
        0.0
    }
}

/// The thrust-to-weight ratio against the nominal vehicle's, from propeller 1's thrust (N) at
/// the first step (a hover) and `ADAPT_S` into the burst; `nominal` is the nominal vehicle's
/// burst-over-hover reading (Python `vehicle_delta`).
pub fn vehicle_delta(hover_thrust: f64, burst_thrust: f64, nominal: f64) -> f64 {
    delta(burst_thrust / hover_thrust / nominal)
}

/// |change of (p, q)| / change of r over the burst so far (rad/s): l I_zz / (kappa_tau I_xx),
/// nearly, with propeller 1 alone at full thrust.
pub fn inertia_reading(rates_start: &[f64; 3], rates_now: &[f64; 3]) -> f64 {
    let d: [f64; 3] = std::array::from_fn(|i| rates_now[i] - rates_start[i]);
    (d[0] * d[0] + d[1] * d[1]).sqrt() / d[2]
}

/// The inertia ratio I_zz / I_xx against the nominal vehicle's reading `nominal`.
pub fn inertia_delta(reading: f64, nominal: f64) -> f64 {
    delta(reading / nominal)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readings_are_zero_where_unreadable_and_clipped() {
        assert_eq!(vehicle_delta(0.0, 1.0, 1.0), 0.0);
        assert_eq!(vehicle_delta(1.0, 2.0, 1.0), 3.0);
        assert_eq!(inertia_delta(f64::NAN, 1.0), 0.0);
        assert!((inertia_delta(1.05, 1.0) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn a_level_hover_reads_up_and_its_thrust() {
        let v = FeatureVehicle::of(&Vehicle::paper());
        let mut o = [0f32; obs::OBS_DIM];
        o[obs::ROT.start + 8] = 1.0;
        o[obs::THRUST.start] = 1.0;
        let phi = features(&v, &o);
        assert_eq!(phi[5], 1.0);
        assert_eq!(phi[12], 1.0);
        assert!(phi[9] < -0.99); // the propeller's momentum points down (omega_1 < 0)
    }
}
