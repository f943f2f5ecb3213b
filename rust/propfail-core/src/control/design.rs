//! Controller synthesis: periodic solution, extended reduced-attitude model, LQR gains, and the
//! map between inputs u and propeller forces. Everything is computed, nothing pasted.

use crate::analysis::{self, LossCase, PeriodicSolution};
use crate::error::{AnalysisError, ParamError};
use crate::failure::LostSet;
use crate::vehicle::Vehicle;
use nalgebra::DMatrix;

/// Design choices. `paper(lost, control_dt)` gives Section V's values for each case.
#[derive(Clone, Debug, PartialEq)]
pub struct LqrOptions {
    /// Inner-loop period (s): the policy's control period.
    pub control_dt: f64,
    /// Outer-loop rate (Hz); paper: 50 Hz. Rounded to a whole number of inner steps.
    pub outer_hz: f64,
    /// Translational damping ratio zeta of (44); paper: 0.7.
    pub zeta: f64,
    /// Translational natural frequency omega_n (rad/s) of (44); paper: 1 (one, two lost), 0.5 (three).
    pub omega_n: f64,
    /// State cost on each body rate p, q (s^2/rad^2).
    pub q_rates: f64,
    /// State cost on the primary-axis deviations n_x, n_y.
    pub q_axis: [f64; 2],
    /// Input cost (1/N^2) on each input.
    pub r_input: f64,
    /// Discrete-time design (ZOH at `control_dt`, DARE) instead of continuous (CARE).
    pub discrete: bool,
    /// Design on the exact Jacobian instead of the paper's simplified A, B.
    pub exact_model: bool,
    /// rho = f_opposite / f_side for one lost; paper: 0.5.
    pub rho: f64,
    /// Spin-up until |omega_body| exceeds this (rad/s); 0 disables. Paper (one lost): 10.
    pub spin_up_rate: f64,
    /// Bandwidth (rad/s) of the level-keeping loop during spin-up.
    pub spin_up_bandwidth: f64,
    /// Largest total thrust of the spin-up pair (N).
    pub spin_up_thrust_max: f64,
    /// Largest commanded tilt of the primary axis from vertical (rad).
    pub max_tilt: f64,
    /// Average the outer loop's feedback over one orbit period (docs/conventions.md, "Orbit filter").
    pub orbit_filter: bool,
    /// Integral action on the position error in the outer loop (1/s^3): acc -= k_i int(e) dt.
    /// 0 (the paper's PD loop) by default; it removes the steady offset of a mass error.
    pub integral_gain: f64,
    /// Anti-windup: each axis of int(e) dt is clamped to this (m s).
    pub integral_limit: f64,
}

impl LqrOptions {
    /// Section V's settings for a lost set (V-D one lost, V-E two, V-F three); the cost weights
    /// come from `analysis::paper_costs`.
    pub fn paper(lost: LostSet, control_dt: f64) -> Result<Self, AnalysisError> {
        let case = LossCase::from_lost(lost)?;
        let (q, r) = analysis::paper_costs(lost)?;
        Ok(LqrOptions {
            control_dt,
            outer_hz: 50.0,
            zeta: 0.7,
            omega_n: if matches!(case, LossCase::Three { .. }) { 0.5 } else { 1.0 },
            q_rates: q[(0, 0)],
            q_axis: [q[(2, 2)], q[(3, 3)]],
            r_input: r[(0, 0)],
            discrete: true,
            exact_model: false,
            rho: analysis::PAPER_RHO,
            // One lost: V-D's 10 rad/s. Two lost: the paper describes no spin-up in the air; the
            // same logic up to 20 rad/s (r-bar is 30) was best of 0/5/10/20 rad/s on the
            // randomised LoseTwo-v0 scenarios (altitude loss median 5.8 -> 0.1 m, RESULTS.md).
            // Three lost: no opposing pair, no spin-up.
            spin_up_rate: match case {
                LossCase::One { .. } => 10.0,
                LossCase::TwoOpposing { .. } => 20.0,
                LossCase::Three { .. } => 0.0,
            },
            spin_up_bandwidth: 20.0,
            spin_up_thrust_max: f64::INFINITY,
            max_tilt: 0.5,
            orbit_filter: true,
            integral_gain: 0.0,
            integral_limit: 5.0,
        })
    }

    fn validate(&self) -> Result<(), ParamError> {
        let pos = |field: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ParamError::new(field, format!("must be finite and > 0, got {v}")))
            }
        };
        let nonneg = |field: &'static str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(ParamError::new(field, format!("must be finite and >= 0, got {v}")))
            }
        };
        pos("control_dt", self.control_dt)?;
        // The orbit filter keeps one period of samples: the rate bounds its memory.
        let max_hz = crate::env::limits::MAX_CONTROL_HZ;
        if self.control_dt < 1.0 / max_hz {
            return Err(ParamError::new(
                "control_hz",
                format!("must be <= {max_hz} Hz, got {} Hz", 1.0 / self.control_dt),
            ));
        }
        pos("rho", self.rho)?;
        pos("outer_hz", self.outer_hz)?;
        if self.outer_hz > 1.0 / self.control_dt {
            return Err(ParamError::new(
                "outer_hz",
                format!("must not exceed the control rate {} Hz, got {}", 1.0 / self.control_dt, self.outer_hz),
            ));
        }
        pos("zeta", self.zeta)?;
        pos("omega_n", self.omega_n)?;
        nonneg("q_rates", self.q_rates)?;
        nonneg("q_axis", self.q_axis[0])?;
        nonneg("q_axis", self.q_axis[1])?;
        pos("r_input", self.r_input)?;
        nonneg("spin_up_rate", self.spin_up_rate)?;
        pos("spin_up_bandwidth", self.spin_up_bandwidth)?;
        if !(self.spin_up_thrust_max > 0.0) {
            return Err(ParamError::new(
                "spin_up_thrust_max",
                format!("must be > 0 N, got {}", self.spin_up_thrust_max),
            ));
        }
        nonneg("integral_gain", self.integral_gain)?;
        pos("integral_limit", self.integral_limit)?;
        if !(self.max_tilt > 0.0 && self.max_tilt < std::f64::consts::FRAC_PI_2) {
            return Err(ParamError::new("max_tilt", format!("must be in (0, pi/2) rad, got {}", self.max_tilt)));
        }
        Ok(())
    }
}

/// Inputs u <-> propeller forces for a loss case (the analysis' `input_map`, M: delta f = M u).
#[derive(Clone, Debug)]
pub struct InputMap {
    case: LossCase,
    /// delta f = M u (4 x m).
    m: DMatrix<f64>,
    /// u = L delta f (m x 4): the inputs whose torque equals that of the force deviations.
    l: DMatrix<f64>,
}

impl InputMap {
    fn new(vehicle: &Vehicle, lost: LostSet) -> Result<Self, AnalysisError> {
        let case = LossCase::from_lost(lost)?;
        let m = analysis::linear::input_map(lost)?;
        let t = analysis::linear::torque_map(vehicle);
        let tm = &t * &m;
        let l = tm.clone().pseudo_inverse(1e-12).map_err(|e| AnalysisError::NoSolution(format!("input map: {e}")))? * t;
        Ok(InputMap { case, m, l })
    }

    /// Number of inputs m.
    pub fn inputs(&self) -> usize {
        self.m.ncols()
    }

    /// Forces (N) at u = 0 for a commanded total thrust: the opposite propeller (one lost) keeps
    /// its periodic force, the pair shares the rest (the symmetric split of docs/conventions.md).
    fn base_forces(&self, f_sum: f64, f_bar: &[f64; 4]) -> [f64; 4] {
        let mut f = [0.0; 4];
        match self.case {
            LossCase::One { opposite, sides, .. } => {
                f[opposite] = f_bar[opposite];
                f[sides[0]] = 0.5 * (f_sum - f_bar[opposite]);
                f[sides[1]] = 0.5 * (f_sum - f_bar[opposite]);
            }
            LossCase::TwoOpposing { remaining, .. } => {
                f[remaining[0]] = 0.5 * f_sum;
                f[remaining[1]] = 0.5 * f_sum;
            }
            LossCase::Three { remaining } => f[remaining] = f_sum,
        }
        f
    }

    /// delta f = M u (4 x m).
    pub fn input_matrix(&self) -> &DMatrix<f64> {
        &self.m
    }

    /// u = L delta f (m x 4): the motor states of (47) from measured force deviations.
    pub fn force_inverse(&self) -> &DMatrix<f64> {
        &self.l
    }

    /// The forces at u = 0 as c + d f_sum (the affine form of `base_forces`): (c, d), so that an
    /// export can write the map as plain vectors.
    pub fn base_coefficients(&self, f_bar: &[f64; 4]) -> ([f64; 4], [f64; 4]) {
        let c = self.base_forces(0.0, f_bar);
        let one = self.base_forces(1.0, f_bar);
        (c, std::array::from_fn(|i| one[i] - c[i]))
    }

    /// Forces (N) for inputs u and total thrust f_sum.
    pub fn forces(&self, u: &[f64], f_sum: f64, f_bar: &[f64; 4]) -> [f64; 4] {
        let mut f = self.base_forces(f_sum, f_bar);
        for (i, fi) in f.iter_mut().enumerate() {
            for (j, uj) in u.iter().enumerate() {
                *fi += self.m[(i, j)] * uj;
            }
        }
        f
    }

    /// The motor states of (47): inputs equivalent (in torque) to the measured force deviations.
    pub fn inputs_from_forces(&self, f: &[f64; 4], f_bar: &[f64; 4]) -> Vec<f64> {
        (0..self.inputs()).map(|j| (0..4).map(|i| self.l[(j, i)] * (f[i] - f_bar[i])).sum()).collect()
    }

    /// The opposing running pair (a, b) used for spin-up, with (f_b - f_a) l the torque about
    /// body axis `torque_axis()`.
    pub fn opposing_pair(&self) -> Option<(usize, usize)> {
        match self.case {
            LossCase::One { sides, .. } => Some((sides[0], sides[1])),
            LossCase::TwoOpposing { remaining, .. } => Some((remaining[0], remaining[1])),
            LossCase::Three { .. } => None,
        }
    }

    /// 1 (y) for the pair (1, 3) on the x arm: tau_y = (f3 - f1) l; 0 (x) for (2, 4): tau_x =
    /// (f2 - f4) l, i.e. (f_b - f_a) l with (a, b) = (2, 4) needs the sign flipped.
    pub fn torque_axis(&self) -> (usize, f64) {
        match self.opposing_pair() {
            Some((0, 2)) | None => (1, 1.0),
            _ => (0, -1.0),
        }
    }
}

/// Everything the controller needs, for one vehicle and lost set.
#[derive(Clone, Debug)]
pub struct LqrDesign {
    pub lost: LostSet,
    pub options: LqrOptions,
    pub solution: PeriodicSolution,
    /// Extended system (47)-(49) the gains were designed on.
    pub a_e: DMatrix<f64>,
    pub b_e: DMatrix<f64>,
    /// LQR gain K (m x (4 + m)): u = -K s_e.
    pub gain: DMatrix<f64>,
    pub map: InputMap,
    pub f_bar: [f64; 4],
    pub omega_bar: [f64; 3],
    pub n_bar: [f64; 3],
    pub mass: f64,
    pub gravity: f64,
    pub weight: f64,
    pub arm_length: f64,
    pub inertia_body_xy: f64,
    pub f_min: f64,
    pub f_max: f64,
    /// Inner steps per outer-loop update.
    pub outer_every: u64,
    /// Orbit-filter window (inner steps).
    pub filter_len: usize,
}

impl LqrDesign {
    pub fn new(vehicle: &Vehicle, lost: LostSet, options: LqrOptions) -> Result<Self, AnalysisError> {
        vehicle.validate()?;
        options.validate()?;
        let case = LossCase::from_lost(lost)?;
        let rho = matches!(case, LossCase::One { .. }).then_some(options.rho);
        let solution = analysis::periodic_solution(vehicle, lost, rho)?;
        let (a, b) = if options.exact_model {
            analysis::linear::exact_attitude_jacobian(vehicle, &solution, crate::dynamics::RigidBody::Paper)?
        } else {
            analysis::linear::reduced_attitude_model(vehicle, &solution)?
        };
        let (a_e, b_e) = analysis::linear::extended_model(&a, &b, vehicle.sigma_mot)?;
        let m = b.ncols();
        let mut q = DMatrix::zeros(4 + m, 4 + m);
        q[(0, 0)] = options.q_rates;
        q[(1, 1)] = options.q_rates;
        q[(2, 2)] = options.q_axis[0];
        q[(3, 3)] = options.q_axis[1];
        let r = DMatrix::identity(m, m) * options.r_input;
        let dt = options.discrete.then_some(options.control_dt);
        let gain = analysis::riccati::lqr(&a_e, &b_e, &q, &r, dt)?.k;
        let outer_every = ((1.0 / options.outer_hz) / options.control_dt).round().max(1.0) as u64;
        let filter_len =
            if options.orbit_filter { (solution.period / options.control_dt).round().max(1.0) as usize } else { 1 };
        Ok(LqrDesign {
            lost,
            map: InputMap::new(vehicle, lost)?,
            f_bar: solution.forces,
            omega_bar: solution.omega_body,
            n_bar: solution.primary_axis,
            mass: vehicle.mass,
            gravity: vehicle.gravity,
            weight: vehicle.weight(),
            arm_length: vehicle.arm_length,
            inertia_body_xy: vehicle.inertia_body()[0],
            f_min: vehicle.f_min,
            f_max: vehicle.f_max,
            outer_every,
            filter_len,
            options,
            solution,
            a_e,
            b_e,
            gain,
        })
    }

    pub fn inputs(&self) -> usize {
        self.map.inputs()
    }

    /// Normalised action in [-1, 1] for a force (N), saturated; lost propellers get -1.
    pub fn action_for_force(&self, i: usize, f: f64) -> f64 {
        if self.lost.is_lost(i) {
            return -1.0;
        }
        let a = 2.0 * (f - self.f_min) / (self.f_max - self.f_min) - 1.0;
        if a.is_finite() {
            a.clamp(-1.0, 1.0)
        } else {
            -1.0
        }
    }
}
