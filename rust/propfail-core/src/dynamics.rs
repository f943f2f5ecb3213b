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

/// Length of the state vector.
pub const STATE_DIM: usize = 17;
/// Start of the position (m, inertial, z up).
pub const POS: usize = 0;
/// Start of the velocity (m/s, inertial).
pub const VEL: usize = 3;
/// Start of the unit quaternion body-to-inertial (w, x, y, z).
pub const QUAT: usize = 6;
/// Start of the body rates (p, q, r) (rad/s).
pub const OMEGA: usize = 10;
/// Start of the signed propeller speeds (rad/s).
pub const PROP: usize = 13;

/// Name, index range, unit and meaning of each block of [`State`], in order; the blocks tile
/// `0..STATE_DIM`. Exported to Python (`propfail._core.STATE_LAYOUT`) so that no reader of
/// `BatchEnv.states()` spells an index.
pub const STATE_LAYOUT: [(&str, std::ops::Range<usize>, &str, &str); 5] = [
    ("pos", POS..VEL, "m", "position, inertial frame, z up"),
    ("vel", VEL..QUAT, "m/s", "velocity, inertial frame"),
    ("quat", QUAT..OMEGA, "-", "unit quaternion body-to-inertial (w, x, y, z)"),
    ("rates", OMEGA..PROP, "rad/s", "body rates p, q, r"),
    ("prop_speeds", PROP..STATE_DIM, "rad/s", "signed propeller speeds 1-4 (1 and 3 negative), relative to the body"),
];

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

    /// d(omega_body)/dt from (4) at body rate `omega` and signed propeller speeds: the kernel's
    /// [`kernel::rotational_accel`] with its thrusts, thrust factor and torque, so that the
    /// analysis linearises exactly the equations the simulator integrates. `prop_accel` are the
    /// motors' angular accelerations (only used by [`RigidBody::Exact`]).
    #[inline]
    pub fn omega_dot(&self, omega: &Vector3<f64>, prop_speeds: &[f64; 4], prop_accel: &[f64; 4]) -> Vector3<f64> {
        let (c, v) = (self.kernel_consts(), self.variant());
        let omega = [omega.x, omega.y, omega.z];
        let f = kernel::thrusts(&c, v, prop_speeds);
        let eta = kernel::thrust_factor(&c, v, &omega);
        let torque = kernel::body_torque(&c, v, &f, eta, &omega);
        Vector3::from(kernel::rotational_accel(&c, v, &omega, prop_speeds, prop_accel, &torque))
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

/// Rotation matrix body-to-inertial of the state's unit quaternion (w, x, y, z), row-major
/// ([`kernel::rotation_matrix`]).
#[inline(always)]
pub fn rotation_matrix(x: &State) -> [f64; 9] {
    kernel::rotation_matrix(&[x[QUAT], x[QUAT + 1], x[QUAT + 2], x[QUAT + 3]])
}

/// Angular momentum in the inertial frame (kg m^2/s): R (I^T omega + I_zz^P omega_sum z).
pub fn angular_momentum_inertial(model: &Model, x: &State) -> Vector3<f64> {
    let omega = [x[OMEGA], x[OMEGA + 1], x[OMEGA + 2]];
    let w = [x[PROP], x[PROP + 1], x[PROP + 2], x[PROP + 3]];
    let [hx, hy, hz] = kernel::angular_momentum(&model.kernel_consts(), &omega, &w);
    let r = rotation_matrix(x);
    Vector3::new(
        r[0] * hx + r[1] * hy + r[2] * hz,
        r[3] * hx + r[4] * hy + r[5] * hz,
        r[6] * hx + r[7] * hy + r[8] * hz,
    )
}

/// Rotational kinetic energy (J) of the body with the inertia on the left of the model's
/// equation, plus the propellers' spin: the quantity conserved torque-free with fixed speeds.
pub fn rotational_energy(model: &Model, x: &State) -> f64 {
    let omega = Vector3::new(x[OMEGA], x[OMEGA + 1], x[OMEGA + 2]);
    let lhs = model.inv_inertia_lhs.map(|v| 1.0 / v);
    0.5 * omega.dot(&lhs.component_mul(&omega))
}
