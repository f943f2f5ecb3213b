//! Vehicle parameters (paper Section II and V-A) and the geometry derived from them.

use crate::error::ParamError;
use nalgebra::Vector3;

/// Physical parameters of a '+' quadrocopter, SI units throughout.
///
/// Field names follow the paper's symbols; the same names are used by `propfail.Vehicle` in Python.
#[derive(Clone, Debug, PartialEq)]
pub struct Vehicle {
    /// Total mass m (kg).
    pub mass: f64,
    /// Distance l from the centre of mass to each propeller centre (m).
    pub arm_length: f64,
    /// Total inertias (I_xx^T, I_yy^T, I_zz^T) of body plus four propellers (kg m^2), Section V-A.
    /// The paper keeps these after a loss (the lost propeller's motor stays on the airframe).
    pub inertia_total: [f64; 3],
    /// Propeller inertias (I_xx^P, I_zz^P) (kg m^2). V-A prints I_zz^P in "kg mm^2"; it is kg m^2
    /// (erratum 1 of docs/errata.md: only kg m^2 reproduces (62)-(64)).
    pub prop_inertia: [f64; 2],
    /// Thrust coefficient kappa_f in f = kappa_f omega^2 (N s^2 / rad^2), eq. (10).
    pub kappa_f: f64,
    /// Reaction-torque-to-thrust ratio kappa_tau (m, i.e. N m / N), eq. (9).
    pub kappa_tau: f64,
    /// Yaw drag coefficient gamma in tau_d = -gamma r (N m s / rad), eq. (11).
    pub gamma: f64,
    /// Smallest thrust a running propeller produces (N), eq. (43).
    pub f_min: f64,
    /// Largest thrust a propeller produces (N), eq. (43).
    pub f_max: f64,
    /// Motor time constant sigma_mot (s), Section V-C. Zero means ideal (instant) motors.
    pub sigma_mot: f64,
    /// Magnitude of gravitational acceleration ||g|| (m/s^2).
    pub gravity: f64,
}

impl Default for Vehicle {
    fn default() -> Self {
        Self::paper()
    }
}

/// Names of the parameters, in the constructor's order (the same in Python).
pub const VEHICLE_FIELDS: [&str; 11] = [
    "mass",
    "arm_length",
    "inertia_total",
    "prop_inertia",
    "kappa_f",
    "kappa_tau",
    "gamma",
    "f_min",
    "f_max",
    "sigma_mot",
    "gravity",
];

/// Named vehicles: "paper" is the Hummingbird of Section V-A.
pub const VEHICLE_PRESETS: [&str; 1] = ["paper"];

impl Vehicle {
    /// A named vehicle of [`VEHICLE_PRESETS`].
    pub fn preset(name: &str) -> Result<Self, ParamError> {
        match name {
            "paper" => Ok(Self::paper()),
            other => Err(ParamError::new(
                "vehicle",
                format!("unknown preset {other:?}; known: {}", VEHICLE_PRESETS.join(", ")),
            )),
        }
    }

    /// The Hummingbird of Section V-A (with the corrected I_zz^P unit).
    pub fn paper() -> Self {
        Vehicle {
            mass: 0.50,
            arm_length: 0.17,
            inertia_total: [3.2e-3, 3.2e-3, 5.5e-3],
            prop_inertia: [0.0, 1.5e-5],
            kappa_f: 6.41e-6,
            kappa_tau: 1.69e-2,
            gamma: 2.75e-3,
            f_min: 0.2,
            f_max: 3.8,
            sigma_mot: 0.015,
            gravity: 9.81,
        }
    }

    /// Checks that every parameter is physical and within the range the model (and float32
    /// observations) can represent; the error names the field and the allowed range. The upper
    /// bounds are generous (a 1000 kg multirotor passes) but keep every product in the
    /// dynamics far from overflow.
    pub fn validate(&self) -> Result<(), ParamError> {
        // (lo, lo_inclusive, hi): every value must be finite and in that interval.
        fn within(field: &'static str, v: f64, lo: f64, lo_inclusive: bool, hi: f64) -> Result<(), ParamError> {
            let above = if lo_inclusive { v >= lo } else { v > lo };
            if v.is_finite() && above && v <= hi {
                Ok(())
            } else {
                let open = if lo_inclusive { "[" } else { "(" };
                Err(ParamError::new(field, format!("must be finite and in {open}{lo}, {hi:e}], got {v:?}")))
            }
        }
        within("mass", self.mass, 0.0, false, 1e3)?;
        within("arm_length", self.arm_length, 0.0, false, 10.0)?;
        for v in self.inertia_total {
            within("inertia_total", v, 0.0, false, 1e3)?;
        }
        for v in self.prop_inertia {
            within("prop_inertia", v, 0.0, true, 1e2)?;
        }
        within("kappa_f", self.kappa_f, 0.0, false, 1.0)?;
        within("kappa_tau", self.kappa_tau, 0.0, true, 10.0)?;
        within("gamma", self.gamma, 0.0, true, 1e3)?;
        within("f_min", self.f_min, 0.0, true, 1e5)?;
        within("f_max", self.f_max, 0.0, false, 1e5)?;
        within("sigma_mot", self.sigma_mot, 0.0, true, 10.0)?;
        within("gravity", self.gravity, 0.0, false, 1e3)?;
        if self.f_min > self.f_max {
            return Err(ParamError::new("f_min", format!("must be <= f_max ({}), got {}", self.f_max, self.f_min)));
        }
        let body = self.inertia_body();
        for (axis, v) in ["xx", "yy", "zz"].iter().zip(body.iter()) {
            if *v <= 0.0 {
                return Err(ParamError::new(
                    "prop_inertia",
                    format!("leaves a non-positive body inertia I_{axis}^B = {v} (I^B = I^T - 4 I^P)"),
                ));
            }
        }
        Ok(())
    }

    /// Body inertia I^B = I^T - 4 I^P (Section II, below (7)).
    pub fn inertia_body(&self) -> [f64; 3] {
        let [ixx_p, izz_p] = self.prop_inertia;
        [self.inertia_total[0] - 4.0 * ixx_p, self.inertia_total[1] - 4.0 * ixx_p, self.inertia_total[2] - 4.0 * izz_p]
    }

    /// Weight m ||g|| (N).
    pub fn weight(&self) -> f64 {
        self.mass * self.gravity
    }

    /// Propeller centre of propeller `i` (0-based) in the body frame: 1 at +x, 2 at +y, 3 at -x,
    /// 4 at -y (Fig. 2), which gives tau_x = (f2 - f4) l and tau_y = (f3 - f1) l as in (8).
    pub fn rotor_position(&self, i: usize) -> Vector3<f64> {
        let l = self.arm_length;
        match i {
            0 => Vector3::new(l, 0.0, 0.0),
            1 => Vector3::new(0.0, l, 0.0),
            2 => Vector3::new(-l, 0.0, 0.0),
            _ => Vector3::new(0.0, -l, 0.0),
        }
    }

    /// Sense of rotation of propeller `i` (0-based) about body z: propellers 1 and 3 spin with
    /// negative omega_i, 2 and 4 positive (Fig. 2B, eq. (23)).
    pub fn spin(i: usize) -> f64 {
        if i.is_multiple_of(2) {
            -1.0
        } else {
            1.0
        }
    }

    /// Thrust (N) of a propeller at signed speed `omega` (rad/s), (10) ([`crate::kernel::thrust`]).
    #[inline(always)]
    pub fn thrust(&self, omega: f64) -> f64 {
        crate::kernel::thrust(self.kappa_f, omega)
    }

    /// Signed propeller speed (rad/s) that produces thrust `force` (N), by (10) and the spin sense.
    pub fn speed_for_force(&self, i: usize, force: f64) -> f64 {
        Self::spin(i) * (force.max(0.0) / self.kappa_f).sqrt()
    }

    /// Copy with mass and inertias scaled (used for domain randomisation).
    pub fn scaled(&self, mass_scale: f64, inertia_xy_scale: f64, inertia_z_scale: f64) -> Self {
        let mut v = self.clone();
        v.mass *= mass_scale;
        v.inertia_total[0] *= inertia_xy_scale;
        v.inertia_total[1] *= inertia_xy_scale;
        v.inertia_total[2] *= inertia_z_scale;
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_vehicle_is_valid_and_geometry_matches_eq8() {
        let v = Vehicle::paper();
        v.validate().unwrap();
        let f = [1.0, 2.0, 3.0, 4.0];
        let mut tau = Vector3::zeros();
        for (i, fi) in f.iter().enumerate() {
            tau += v.rotor_position(i).cross(&Vector3::new(0.0, 0.0, *fi));
        }
        assert!((tau.x - (f[1] - f[3]) * v.arm_length).abs() < 1e-15);
        assert!((tau.y - (f[2] - f[0]) * v.arm_length).abs() < 1e-15);
    }

    #[test]
    fn nonphysical_values_name_the_field() {
        let mut v = Vehicle::paper();
        v.mass = -1.0;
        assert_eq!(v.validate().unwrap_err().field, "mass");
        let mut v = Vehicle::paper();
        v.f_min = 5.0;
        assert_eq!(v.validate().unwrap_err().field, "f_min");
        let mut v = Vehicle::paper();
        v.sigma_mot = -0.1;
        assert_eq!(v.validate().unwrap_err().field, "sigma_mot");
        let mut v = Vehicle::paper();
        v.prop_inertia[1] = 2e-3;
        assert_eq!(v.validate().unwrap_err().field, "prop_inertia");
    }
}
