//! Start-state sampling. The draws happen in a fixed order so a seed fixes the episode.

use super::config::{StartMode, TaskConfig};
use crate::dynamics::{State, OMEGA, POS, PROP, QUAT, VEL};
use crate::vehicle::Vehicle;
use nalgebra::{UnitQuaternion, Vector3};
use rand::RngExt;
use rand_pcg::Pcg64Mcg;
use std::f64::consts::PI;

fn uniform(rng: &mut Pcg64Mcg, lo: f64, hi: f64) -> f64 {
    // Always draw, even for an empty range, so one setting does not shift every later draw.
    let u: f64 = rng.random();
    lo + (hi - lo) * u
}

/// The scale of I_zz that keeps the drawn body rigid: I_zz <= I_xx + I_yy (equality: a planar
/// body). Independent draws of the two scales break it on a flat vehicle (the Hummingbird
/// preset's I_zz is 1.93 I_xx, so +-10 % draws exceed 2 I_xx in a third of the episodes, where
/// two lost the sign of the paper's a-bar + r-bar flips). Such a draw is mirrored at the bound,
/// never below `lo`, so every draw that already respected it is unchanged; a nominal vehicle
/// that cannot meet it at `lo` keeps its draw.
pub fn physical_iz_scale(v: &Vehicle, ixy_scale: f64, iz_scale: f64, lo: f64) -> f64 {
    let it = &v.inertia_total;
    let bound = (it[0] + it[1]) * ixy_scale / it[2];
    if iz_scale > bound && bound >= lo {
        (2.0 * bound - iz_scale).max(lo)
    } else {
        iz_scale
    }
}

/// Draws a start state and this episode's vehicle.
pub fn sample_start(cfg: &TaskConfig, rng: &mut Pcg64Mcg) -> (State, Vehicle) {
    let s = &cfg.start;
    let mass_scale = uniform(rng, s.mass_scale[0], s.mass_scale[1]);
    let ixy_scale = uniform(rng, s.inertia_scale[0], s.inertia_scale[1]);
    let iz_scale = physical_iz_scale(
        &cfg.vehicle,
        ixy_scale,
        uniform(rng, s.inertia_scale[0], s.inertia_scale[1]),
        s.inertia_scale[0],
    );
    let vehicle = cfg.vehicle.scaled(mass_scale, ixy_scale, iz_scale);

    let sp = cfg.setpoint();
    let mut pos = Vector3::new(sp[0], sp[1], s.height) + Vector3::from(s.offset);
    for i in 0..3 {
        pos[i] += uniform(rng, -s.pos_max, s.pos_max);
    }
    let mut vel = Vector3::zeros();
    for i in 0..3 {
        vel[i] = uniform(rng, -s.vel_max, s.vel_max);
    }
    let yaw = if s.random_yaw { uniform(rng, -PI, PI) } else { uniform(rng, 0.0, 0.0) };
    let tilt_dir = uniform(rng, -PI, PI);
    let tilt = uniform(rng, 0.0, s.tilt_max);
    let mut rates = Vector3::zeros();
    for i in 0..3 {
        rates[i] = uniform(rng, -s.rate_max, s.rate_max);
    }
    let yaw_rate = uniform(rng, s.yaw_rate[0], s.yaw_rate[1]);
    let heading = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
    let tilt_q = UnitQuaternion::from_scaled_axis(Vector3::new(tilt_dir.cos(), tilt_dir.sin(), 0.0) * tilt);

    let mut x = State::zeros();
    let (attitude, omega, speeds) = match s.mode {
        StartMode::Hover => {
            // Steady yaw on four propellers needs gamma r = kappa_tau (f1 - f2 + f3 - f4).
            let f_hover = vehicle.weight() / 4.0;
            let df = if vehicle.kappa_tau > 0.0 { vehicle.gamma * yaw_rate / (4.0 * vehicle.kappa_tau) } else { 0.0 };
            let speeds: [f64; 4] = std::array::from_fn(|i| {
                let f = if i % 2 == 0 { f_hover + df } else { f_hover - df };
                vehicle.speed_for_force(i, f.clamp(vehicle.f_min, vehicle.f_max))
            });
            (tilt_q * heading, rates + Vector3::new(0.0, 0.0, yaw_rate), speeds)
        }
        StartMode::Periodic(p) => {
            // Place the primary axis n (body) pointing up, then heading and perturbations.
            let n = Vector3::from(p.primary_axis).normalize();
            let align = UnitQuaternion::rotation_between(&n, &Vector3::z()).unwrap_or_else(UnitQuaternion::identity);
            let q = tilt_q * heading * align;
            let omega = Vector3::from(p.omega_body) + rates + Vector3::new(0.0, 0.0, yaw_rate);
            // On the orbit (20): the horizontal thrust component a_h turns at Omega = omega . n
            // about the vertical; the centre is pos, the vehicle at pos - a_h / Omega^2 with
            // velocity -(z x a_h) / Omega.
            let omega_bar = Vector3::from(p.omega_body);
            let big_omega = omega_bar.dot(&n);
            let f_sum: f64 = p.propeller_speeds.iter().map(|&w| vehicle.thrust(w)).sum();
            let a = (heading * align) * Vector3::z() * (f_sum / vehicle.mass);
            let a_h = Vector3::new(a.x, a.y, 0.0);
            if big_omega.abs() > 1e-9 {
                pos -= a_h / (big_omega * big_omega);
                vel -= Vector3::z().cross(&a_h) / big_omega;
            }
            (q, omega, p.propeller_speeds)
        }
    };
    for i in 0..3 {
        x[POS + i] = pos[i];
        x[VEL + i] = vel[i];
        x[OMEGA + i] = omega[i];
    }
    let qc = attitude.quaternion();
    x[QUAT] = qc.w;
    x[QUAT + 1] = qc.i;
    x[QUAT + 2] = qc.j;
    x[QUAT + 3] = qc.k;
    for i in 0..4 {
        x[PROP + i] = speeds[i];
    }
    (x, vehicle)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// A flat vehicle (I_zz = 1.93 I_xx, the Hummingbird preset's ratio) under a +-10 % spread.
    fn flat() -> TaskConfig {
        let mut cfg = TaskConfig::default();
        cfg.vehicle.inertia_total = [3.65e-3, 3.65e-3, 7.03e-3];
        cfg.start.inertia_scale = [0.9, 1.1];
        cfg
    }

    #[test]
    fn drawn_bodies_keep_the_triangle_inequality() {
        let cfg = flat();
        let mut rng = Pcg64Mcg::seed_from_u64(3);
        for _ in 0..2000 {
            let (_, v) = sample_start(&cfg, &mut rng);
            let i = v.inertia_total;
            assert!(i[2] <= (i[0] + i[1]) * (1.0 + 1e-12), "{i:?}");
            assert!(i[2] >= 0.9 * 7.03e-3 * (1.0 - 1e-12), "{i:?}");
        }
    }

    #[test]
    fn a_draw_within_the_bound_is_unchanged() {
        let v = flat().vehicle;
        // 1.02 * 7.03 < 2 * 3.65 * 1.0: physical, kept bit for bit.
        assert_eq!(physical_iz_scale(&v, 1.0, 1.02, 0.9), 1.02);
        // 1.08 * 7.03 > 7.30: mirrored at the bound 7.30 / 7.03 = 1.0384.
        let bound = 7.3 / 7.03;
        assert!((physical_iz_scale(&v, 1.0, 1.08, 0.9) - (2.0 * bound - 1.08)).abs() < 1e-15);
        // Never below the range's low end; a bound below it leaves the draw as it was.
        assert_eq!(physical_iz_scale(&v, 0.9, 1.1, 0.9), 0.9);
        assert_eq!(physical_iz_scale(&v, 0.85, 1.1, 0.9), 1.1);
        // The paper's vehicle (I_zz = 1.72 I_xx) at +-5 %: no draw is touched.
        let p = Vehicle::paper();
        for k in 0..=10 {
            let (ixy, iz) = (0.95 + 0.01 * k as f64, 1.05 - 0.01 * k as f64);
            assert_eq!(physical_iz_scale(&p, ixy, iz, 0.95), iz);
        }
    }
}
