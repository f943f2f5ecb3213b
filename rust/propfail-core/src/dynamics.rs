//! Equations of motion of Section II: translation (1), rigid body with propeller angular
//! momentum (4)-(8), yaw drag (11), thrust and reaction torque (9)-(10), first-order motors.

use crate::failure::LostSet;
use crate::kernel;
use crate::vehicle::Vehicle;
use nalgebra::{SVector, Vector3};

/// Full simulation state, 17 numbers:
/// `[0:3]` position d (m, inertial, z up), `[3:6]` velocity (m/s, inertial),
/// `[6:10]` unit quaternion body-to-inertial (w, x, y, z), `[10:13]` body rates omega_body =
/// (p, q, r) (rad/s), `[13:17]` signed propeller speeds omega_1..4 (rad/s, relative to the body).
pub type State = SVector<f64, 17>;

pub const POS: usize = 0;
pub const VEL: usize = 3;
pub const QUAT: usize = 6;
pub const OMEGA: usize = 10;
pub const PROP: usize = 13;

/// How the rigid-body equation (4) is reduced.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RigidBody {
    /// The paper's (12)-(14): I^B on the left, propeller accelerations neglected.
    #[default]
    Paper,
    /// Exact (4): the propellers rotating with the body add their inertia (I^T on the left) and
    /// the motors' angular accelerations react on the body (erratum 8 of docs/errata.md).
    Exact,
}

/// Optional aerodynamic terms beyond the paper; all zero by default (the paper's model).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Aero {
    /// Linear translational drag coefficient: force -c v (N s / m).
    pub linear_drag: f64,
    /// Rotational damping of p and q: torque -c (p, q, 0) (N m s / rad).
    pub rotational_damping: f64,
}

/// Constants of the right-hand side, precomputed from a [`Vehicle`].
#[derive(Clone, Debug)]
pub struct Model {
    pub vehicle: Vehicle,
    pub aero: Aero,
    pub rigid_body: RigidBody,
    inertia_total: Vector3<f64>,
    inv_inertia_lhs: Vector3<f64>,
    izz_p: f64,
    inv_mass: f64,
    inv_sigma: f64,
    /// Per-episode and in-flight changes beyond the paper's model ([`Perturbation`]); the
    /// paper's equations run unchanged (bit for bit) while it is the default.
    perturbation: Perturbation,
    perturbed: bool,
}

/// Departures from the nominal model that vary per episode or during it. All default to none.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Perturbation {
    /// Thrust and reaction-torque factor per propeller: effectiveness after a partial failure
    /// times the episode's thrust-coefficient scale (1 = nominal).
    pub gain: [f64; 4],
    /// Centre-of-mass offset (x, y) in the body frame (m): shifts every thrust's moment arm.
    pub com_offset: [f64; 2],
    /// Thrust lost at high body rates: thrust times 1 / (1 + c |omega|^2), c in s^2/rad^2.
    pub thrust_loss: f64,
    /// Air velocity (m/s, inertial) that the linear drag acts against.
    pub wind: [f64; 3],
}

impl Default for Perturbation {
    fn default() -> Self {
        Perturbation { gain: [1.0; 4], com_offset: [0.0; 2], thrust_loss: 0.0, wind: [0.0; 3] }
    }
}

impl Model {
    pub fn new(vehicle: Vehicle, aero: Aero, rigid_body: RigidBody) -> Self {
        let it = Vector3::from(vehicle.inertia_total);
        let lhs = match rigid_body {
            RigidBody::Paper => Vector3::from(vehicle.inertia_body()),
            RigidBody::Exact => it,
        };
        Model {
            inertia_total: it,
            inv_inertia_lhs: lhs.map(|v| 1.0 / v),
            izz_p: vehicle.prop_inertia[1],
            inv_mass: 1.0 / vehicle.mass,
            // sigma_mot = 0 means ideal motors; the integrator then sets speeds directly.
            inv_sigma: if vehicle.sigma_mot > 0.0 { 1.0 / vehicle.sigma_mot } else { 0.0 },
            perturbation: Perturbation::default(),
            perturbed: false,
            vehicle,
            aero,
            rigid_body,
        }
    }

    pub fn paper() -> Self {
        Model::new(Vehicle::paper(), Aero::default(), RigidBody::Paper)
    }

    /// Whether motors are ideal (speeds jump to the command).
    pub fn ideal_motors(&self) -> bool {
        self.inv_sigma == 0.0
    }

    pub fn perturbation(&self) -> &Perturbation {
        &self.perturbation
    }

    pub fn set_perturbation(&mut self, p: Perturbation) {
        self.perturbed = p != Perturbation::default();
        self.perturbation = p;
    }

    /// Thrust of each propeller (N) from signed speeds, eq. (10), times its gain.
    #[inline(always)]
    pub fn forces(&self, prop_speeds: &[f64; 4]) -> [f64; 4] {
        let k = self.vehicle.kappa_f;
        if self.perturbed {
            let g = self.perturbation.gain;
            return std::array::from_fn(|i| k * g[i] * prop_speeds[i] * prop_speeds[i]);
        }
        std::array::from_fn(|i| k * prop_speeds[i] * prop_speeds[i])
    }

    /// The fraction of thrust left at body rate `omega` (1 without a thrust-loss model).
    #[inline(always)]
    fn thrust_factor(&self, omega: &Vector3<f64>) -> f64 {
        if self.perturbed && self.perturbation.thrust_loss > 0.0 {
            1.0 / (1.0 + self.perturbation.thrust_loss * omega.norm_squared())
        } else {
            1.0
        }
    }

    /// Body torque from propeller forces: arm moments (8) and reaction torques (9), plus drag.
    /// `eta` scales the thrust (not the rotors' drag torque) at high body rates.
    #[inline(always)]
    pub fn torque(&self, f: &[f64; 4], omega: &Vector3<f64>) -> Vector3<f64> {
        self.torque_at(f, omega, self.thrust_factor(omega))
    }

    #[inline(always)]
    fn torque_at(&self, f: &[f64; 4], omega: &Vector3<f64>, eta: f64) -> Vector3<f64> {
        let v = &self.vehicle;
        let l = v.arm_length;
        // tau_i = (-1)^(i+1) kappa_tau f_i: propellers 1, 3 push yaw positive.
        let yaw = v.kappa_tau * (f[0] - f[1] + f[2] - f[3]);
        let c = self.aero.rotational_damping;
        if self.perturbed {
            let [cx, cy] = self.perturbation.com_offset;
            let f_sum = (f[0] + f[1] + f[2] + f[3]) * eta;
            return Vector3::new(
                (f[1] - f[3]) * l * eta - cy * f_sum - c * omega.x,
                (f[2] - f[0]) * l * eta + cx * f_sum - c * omega.y,
                yaw - v.gamma * omega.z,
            );
        }
        Vector3::new((f[1] - f[3]) * l - c * omega.x, (f[2] - f[0]) * l - c * omega.y, yaw - v.gamma * omega.z)
    }

    /// d(omega_body)/dt from (4): general diagonal inertia, gyroscopic term (7).
    /// `prop_accel` are the motors' angular accelerations (only used by [`RigidBody::Exact`]).
    #[inline(always)]
    pub fn omega_dot(&self, omega: &Vector3<f64>, prop_speeds: &[f64; 4], prop_accel: &[f64; 4]) -> Vector3<f64> {
        self.omega_dot_with(omega, prop_speeds, prop_accel, &self.forces(prop_speeds), self.thrust_factor(omega))
    }

    /// [`Self::omega_dot`] with the forces and thrust factor already computed.
    #[inline(always)]
    fn omega_dot_with(
        &self,
        omega: &Vector3<f64>,
        prop_speeds: &[f64; 4],
        prop_accel: &[f64; 4],
        f: &[f64; 4],
        eta: f64,
    ) -> Vector3<f64> {
        let omega_sum: f64 = prop_speeds.iter().sum();
        // H = I^T omega + (0, 0, I_zz^P omega_sum): body plus propellers' angular momentum.
        let mut h = self.inertia_total.component_mul(omega);
        h.z += self.izz_p * omega_sum;
        let mut rhs = self.torque_at(f, omega, eta) - omega.cross(&h);
        if self.rigid_body == RigidBody::Exact {
            rhs.z -= self.izz_p * prop_accel.iter().sum::<f64>();
        }
        rhs.component_mul(&self.inv_inertia_lhs)
    }

    /// Which terms of the right-hand side this model has ([`kernel::Variant`]).
    #[inline]
    pub fn variant(&self) -> kernel::Variant {
        kernel::Variant {
            perturbed: self.perturbed,
            thrust_loss: self.perturbed && self.perturbation.thrust_loss > 0.0,
            exact: self.rigid_body == RigidBody::Exact,
            ideal: self.ideal_motors(),
        }
    }

    /// The constants of the right-hand side, as the kernel reads them (read afresh from the
    /// public fields, so a changed `vehicle` or `aero` takes effect).
    #[inline]
    pub fn kernel_consts(&self) -> kernel::Consts<f64> {
        let v = &self.vehicle;
        let p = &self.perturbation;
        kernel::Consts {
            kappa_f: v.kappa_f,
            kappa_tau: v.kappa_tau,
            arm_length: v.arm_length,
            gamma: v.gamma,
            gravity: v.gravity,
            inv_mass: self.inv_mass,
            inv_sigma: self.inv_sigma,
            izz_p: self.izz_p,
            inertia_total: [self.inertia_total.x, self.inertia_total.y, self.inertia_total.z],
            inv_inertia_lhs: [self.inv_inertia_lhs.x, self.inv_inertia_lhs.y, self.inv_inertia_lhs.z],
            linear_drag: self.aero.linear_drag,
            rotational_damping: self.aero.rotational_damping,
            gain: p.gain,
            com_offset: p.com_offset,
            thrust_loss: p.thrust_loss,
            wind: p.wind,
        }
    }

    /// The full right-hand side. `speed_cmd` are the signed commanded propeller speeds
    /// (0 for lost propellers, whose speed stays 0). The arithmetic is [`kernel::derivative`],
    /// the one kernel that single envs and batches share.
    #[inline]
    pub fn derivative(&self, x: &State, speed_cmd: &[f64; 4]) -> State {
        let d = kernel::derivative(&self.kernel_consts(), self.variant(), &to_array(x), speed_cmd);
        State::from(d)
    }
}

/// The 17 values of a state as an array.
#[inline(always)]
pub fn to_array(x: &State) -> [f64; 17] {
    let mut a = [0.0; 17];
    a.copy_from_slice(x.as_slice());
    a
}

/// Signed speed commands for thrust commands `f_cmd` (N), saturated to [f_min, f_max]; lost
/// propellers get 0.
#[inline(always)]
pub fn speed_commands(vehicle: &Vehicle, lost: LostSet, f_cmd: &[f64; 4]) -> [f64; 4] {
    std::array::from_fn(|i| {
        if lost.is_lost(i) {
            0.0
        } else {
            vehicle.speed_for_force(i, f_cmd[i].clamp(vehicle.f_min, vehicle.f_max))
        }
    })
}

/// Rotation matrix body-to-inertial of a unit quaternion (w, x, y, z), row-major.
#[inline(always)]
pub fn rotation_matrix(x: &State) -> [f64; 9] {
    let (w, a, b, c) = (x[QUAT], x[QUAT + 1], x[QUAT + 2], x[QUAT + 3]);
    [
        1.0 - 2.0 * (b * b + c * c),
        2.0 * (a * b - w * c),
        2.0 * (a * c + w * b),
        2.0 * (a * b + w * c),
        1.0 - 2.0 * (a * a + c * c),
        2.0 * (b * c - w * a),
        2.0 * (a * c - w * b),
        2.0 * (b * c + w * a),
        1.0 - 2.0 * (a * a + b * b),
    ]
}

/// Angular momentum in the inertial frame (kg m^2/s): R (I^T omega + I_zz^P omega_sum z).
pub fn angular_momentum_inertial(model: &Model, x: &State) -> Vector3<f64> {
    let omega = Vector3::new(x[OMEGA], x[OMEGA + 1], x[OMEGA + 2]);
    let mut h = model.inertia_total.component_mul(&omega);
    h.z += model.izz_p * (x[PROP] + x[PROP + 1] + x[PROP + 2] + x[PROP + 3]);
    let r = rotation_matrix(x);
    Vector3::new(
        r[0] * h.x + r[1] * h.y + r[2] * h.z,
        r[3] * h.x + r[4] * h.y + r[5] * h.z,
        r[6] * h.x + r[7] * h.y + r[8] * h.z,
    )
}

/// Rotational kinetic energy (J) of the body with the inertia on the left of the model's
/// equation, plus the propellers' spin: the quantity conserved torque-free with fixed speeds.
pub fn rotational_energy(model: &Model, x: &State) -> f64 {
    let omega = Vector3::new(x[OMEGA], x[OMEGA + 1], x[OMEGA + 2]);
    let lhs = model.inv_inertia_lhs.map(|v| 1.0 / v);
    0.5 * omega.dot(&lhs.component_mul(&omega))
}
