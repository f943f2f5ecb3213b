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

/// Draws a start state and this episode's vehicle.
pub fn sample_start(cfg: &TaskConfig, rng: &mut Pcg64Mcg) -> (State, Vehicle) {
    let s = &cfg.start;
    let mass_scale = uniform(rng, s.mass_scale[0], s.mass_scale[1]);
    let ixy_scale = uniform(rng, s.inertia_scale[0], s.inertia_scale[1]);
    let iz_scale = uniform(rng, s.inertia_scale[0], s.inertia_scale[1]);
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
