//! Section IV: the reduced-attitude model about a periodic solution, its controllability, and
//! the extended system with motor states of Section V-C.
//!
//! State s = (p, q, n_x, n_y) (rad/s, rad/s, -, -); inputs u (N) are force deviations:
//! - one lost (three remaining, 2 inputs): u1 = (f_b - f_b-bar) - (f_a - f_a-bar) for the equal
//!   side pair (a, b) ascending, u2 = f_opp - f_opp-bar, total thrust held (31). For the paper's
//!   propeller 4 lost this is (29)-(30) with f2 = f2-bar + u2, f1 = (f_sum - f2 - u1)/2,
//!   f3 = (f_sum - f2 + u1)/2.
//! - two opposing lost (1 input): u1 as above for the remaining pair, thrust held (36):
//!   f1 = (f_sum - u1)/2, f3 = (f_sum + u1)/2.
//! - three lost (1 input): (29) with the missing propeller's force zero, i.e. the remaining
//!   force is f = f-bar - u1 (so B has the form of (35) for the paper's propeller 1, and total
//!   thrust varies with u1, as the paper notes below (42)).
//!
//! [`input_map`] returns this map as a 4 x m matrix M with delta f = M u.

// Negated comparisons are deliberate: they treat NaN as failure.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use crate::analysis::check;
use crate::analysis::periodic::{LossCase, PeriodicSolution};
use crate::dynamics::{Aero, Model, RigidBody};
use crate::error::{AnalysisError, ParamError};
use crate::failure::LostSet;
use crate::vehicle::Vehicle;
use nalgebra::{DMatrix, Vector3};

/// The 4 x m map from inputs u (N) to propeller-force deviations (N): delta f = M u.
pub fn input_map(lost: LostSet) -> Result<DMatrix<f64>, AnalysisError> {
    let case = LossCase::from_lost(lost)?;
    Ok(match case {
        LossCase::One { opposite, sides, .. } => {
            let mut m = DMatrix::zeros(4, 2);
            m[(opposite, 1)] = 1.0;
            m[(sides[0], 0)] = -0.5;
            m[(sides[0], 1)] = -0.5;
            m[(sides[1], 0)] = 0.5;
            m[(sides[1], 1)] = -0.5;
            m
        }
        LossCase::TwoOpposing { remaining, .. } => {
            let mut m = DMatrix::zeros(4, 1);
            m[(remaining[0], 0)] = -0.5;
            m[(remaining[1], 0)] = 0.5;
            m
        }
        LossCase::Three { remaining } => {
            let mut m = DMatrix::zeros(4, 1);
            m[(remaining, 0)] = -1.0;
            m
        }
    })
}

/// The coupling constant a-bar of (28), with the **corrected** denominator I_xx^B (erratum 3):
/// a-bar = ((I_xx^T - I_zz^T) r-bar - I_zz^P omega_sum) / I_xx^B (rad/s).
pub fn coupling_constant(vehicle: &Vehicle, r_bar: f64, omega_sum: f64) -> f64 {
    let [ixx, _, izz] = vehicle.inertia_total;
    ((ixx - izz) * r_bar - vehicle.prop_inertia[1] * omega_sum) / vehicle.inertia_body()[0]
}

/// a-bar as printed in (28), dividing by I_zz^B (for comparison only; erratum 3).
pub fn coupling_constant_as_printed(vehicle: &Vehicle, r_bar: f64, omega_sum: f64) -> f64 {
    coupling_constant(vehicle, r_bar, omega_sum) * vehicle.inertia_body()[0] / vehicle.inertia_body()[2]
}

/// [`coupling_constant`] (or, `as_printed`, [`coupling_constant_as_printed`]) of finite
/// `r_bar` (rad/s) and `omega_sum` (rad/s).
pub fn coupling(vehicle: &Vehicle, r_bar: f64, omega_sum: f64, as_printed: bool) -> Result<f64, AnalysisError> {
    check::finite_number("r_bar", r_bar)?;
    check::finite_number("omega_sum", omega_sum)?;
    Ok(if as_printed {
        coupling_constant_as_printed(vehicle, r_bar, omega_sum)
    } else {
        coupling_constant(vehicle, r_bar, omega_sum)
    })
}

fn check_solution(vehicle: &Vehicle, sol: &PeriodicSolution) -> Result<LossCase, AnalysisError> {
    let res = sol.check(vehicle)?;
    if !(res <= 1e-6) {
        return Err(ParamError::new(
            "solution",
            format!("does not satisfy the periodic-solution equations for this vehicle (relative residual {res:.3e})"),
        )
        .into());
    }
    Ok(LossCase::from_lost(sol.lost)?)
}

/// Torque rows (tau_x, tau_y) per unit force of each propeller: 2 x 4.
pub fn torque_map(vehicle: &Vehicle) -> DMatrix<f64> {
    let l = vehicle.arm_length;
    DMatrix::from_row_slice(2, 4, &[0.0, l, 0.0, -l, -l, 0.0, l, 0.0])
}

/// The paper's reduced-attitude model (26)-(28) with B of (33) / (35) (and its three-lost
/// form): A is the Jacobian of (12), (13), (15) in (p, q, n_x, n_y) holding n_z, r and the motor
/// speeds fixed, with the corrected a-bar. For I_xx^T != I_yy^T the two a-bar entries use the
/// respective inertias (identical to the paper's for the symmetric vehicle).
pub fn reduced_attitude_model(
    vehicle: &Vehicle,
    sol: &PeriodicSolution,
) -> Result<(DMatrix<f64>, DMatrix<f64>), AnalysisError> {
    check_solution(vehicle, sol)?;
    let [ixx, iyy, izz] = vehicle.inertia_total;
    let [ixb, iyb, _] = vehicle.inertia_body();
    let ip = vehicle.prop_inertia[1];
    let r = sol.yaw_rate;
    let sum = sol.omega_sum();
    let nz = sol.primary_axis[2];
    let mut a = DMatrix::zeros(4, 4);
    a[(0, 1)] = ((iyy - izz) * r - ip * sum) / ixb;
    a[(1, 0)] = ((izz - ixx) * r + ip * sum) / iyb;
    a[(2, 1)] = -nz;
    a[(2, 3)] = r;
    a[(3, 0)] = nz;
    a[(3, 2)] = -r;
    let m = input_map(sol.lost)?;
    let t = torque_map(vehicle) * m;
    let mut b = DMatrix::zeros(4, t.ncols());
    for j in 0..t.ncols() {
        b[(0, j)] = t[(0, j)] / ixb;
        b[(1, j)] = t[(1, j)] / iyb;
    }
    Ok((a, b))
}

/// Right-hand side of the attitude dynamics in the reduced state, for the exact Jacobian:
/// omega-dot from [`Model::omega_dot`] (r held at r-bar), n-dot = -omega x n, with
/// n_z = sqrt(1 - n_x^2 - n_y^2).
fn attitude_rhs(model: &Model, sol: &PeriodicSolution, m: &DMatrix<f64>, s: &[f64; 4], u: &[f64]) -> [f64; 4] {
    let v = &model.vehicle;
    let omega = Vector3::new(s[0], s[1], sol.yaw_rate);
    let nz = (1.0 - s[2] * s[2] - s[3] * s[3]).sqrt();
    let n = Vector3::new(s[2], s[3], nz);
    let speeds: [f64; 4] = std::array::from_fn(|i| {
        if sol.lost.is_lost(i) {
            0.0
        } else {
            let f = sol.forces[i] + (0..m.ncols()).map(|j| m[(i, j)] * u[j]).sum::<f64>();
            v.speed_for_force(i, f)
        }
    });
    let wd = model.omega_dot(&omega, &speeds, &[0.0; 4]);
    let nd = -omega.cross(&n);
    [wd.x, wd.y, nd.x, nd.y]
}

/// The exact linearisation of the full nonlinear attitude dynamics ([`Model::omega_dot`] with
/// `rigid_body`, and (15)) at the periodic solution, by central differences: state
/// (p, q, n_x, n_y) with n_z eliminated by |n| = 1 and r held at r-bar; inputs mapped to forces by
/// [`input_map`], so they change the propeller speeds and hence omega_sum (the gyroscopic term).
/// Errors if a propeller the input moves runs at zero force (the speed is not differentiable).
pub fn exact_attitude_jacobian(
    vehicle: &Vehicle,
    sol: &PeriodicSolution,
    rigid_body: RigidBody,
) -> Result<(DMatrix<f64>, DMatrix<f64>), AnalysisError> {
    check_solution(vehicle, sol)?;
    let m = input_map(sol.lost)?;
    for i in 0..4 {
        let moved = (0..m.ncols()).any(|j| m[(i, j)] != 0.0);
        if moved && !(sol.forces[i] > 0.0) {
            return Err(AnalysisError::NoSolution(format!(
                "propeller {} runs at zero force (e.g. rho = 0): the exact input Jacobian is undefined (d omega / d f is infinite)",
                i + 1
            )));
        }
    }
    let model = Model::new(vehicle.clone(), Aero::default(), rigid_body);
    let s0 = [sol.omega_body[0], sol.omega_body[1], sol.primary_axis[0], sol.primary_axis[1]];
    let nu = m.ncols();
    let u0 = vec![0.0; nu];
    let mut a = DMatrix::zeros(4, 4);
    for j in 0..4 {
        let h = if j < 2 { 1e-5 * (1.0 + s0[j].abs()) } else { 1e-6 };
        let (mut sp, mut sm) = (s0, s0);
        sp[j] += h;
        sm[j] -= h;
        let fp = attitude_rhs(&model, sol, &m, &sp, &u0);
        let fm = attitude_rhs(&model, sol, &m, &sm, &u0);
        for i in 0..4 {
            a[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    let mut b = DMatrix::zeros(4, nu);
    let fmin = sol.forces.iter().cloned().filter(|f| *f > 0.0).fold(f64::INFINITY, f64::min);
    for j in 0..nu {
        let h = 1e-6 * fmin.max(1e-3);
        let mut up = u0.clone();
        let mut um = u0.clone();
        up[j] += h;
        um[j] -= h;
        let fp = attitude_rhs(&model, sol, &m, &s0, &up);
        let fm = attitude_rhs(&model, sol, &m, &s0, &um);
        for i in 0..4 {
            b[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    Ok((a, b))
}

/// How far the paper's model is from the exact linearisation (both with the paper's rigid body).
#[derive(Clone, Debug, PartialEq)]
pub struct ModelDifference {
    /// |A_exact - A_paper|_F / |A_exact|_F.
    pub a_relative: f64,
    /// |B_exact - B_paper|_F / |B_exact|_F.
    pub b_relative: f64,
    /// Largest |A_exact - A_paper| entry over the largest |A_exact| entry.
    pub a_max_entry: f64,
    /// Largest |B_exact - B_paper| entry over the largest |B_exact| entry.
    pub b_max_entry: f64,
    /// Largest relative change of an individual non-zero entry of the exact A.
    pub a_max_entry_relative: f64,
    /// Largest relative change of an individual non-zero entry of the exact B.
    pub b_max_entry_relative: f64,
}

/// Compares [`reduced_attitude_model`] with [`exact_attitude_jacobian`] (paper rigid body).
pub fn model_difference(vehicle: &Vehicle, sol: &PeriodicSolution) -> Result<ModelDifference, AnalysisError> {
    let (ap, bp) = reduced_attitude_model(vehicle, sol)?;
    let (ae, be) = exact_attitude_jacobian(vehicle, sol, RigidBody::Paper)?;
    let rel = |e: &DMatrix<f64>, p: &DMatrix<f64>| (e - p).norm() / e.norm();
    let maxe = |e: &DMatrix<f64>, p: &DMatrix<f64>| (e - p).amax() / e.amax();
    let entry = |e: &DMatrix<f64>, p: &DMatrix<f64>| {
        let big = e.amax();
        e.iter()
            .zip(p.iter())
            .filter(|(x, _)| x.abs() > 1e-9 * big)
            .map(|(x, y)| (x - y).abs() / x.abs())
            .fold(0.0, f64::max)
    };
    Ok(ModelDifference {
        a_relative: rel(&ae, &ap),
        b_relative: rel(&be, &bp),
        a_max_entry: maxe(&ae, &ap),
        b_max_entry: maxe(&be, &bp),
        a_max_entry_relative: entry(&ae, &ap),
        b_max_entry_relative: entry(&be, &bp),
    })
}

/// The controllability matrix [B, AB, ..., A^(n-1) B] (n x n m).
pub fn controllability_matrix(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
    check::pair(a, b)?;
    let n = a.nrows();
    let m = b.ncols();
    let mut c = DMatrix::zeros(n, n * m);
    let mut blk = b.clone();
    for k in 0..n {
        c.view_mut((0, k * m), (n, m)).copy_from(&blk);
        blk = a * &blk;
    }
    if c.iter().any(|v| !v.is_finite()) {
        return Err(ParamError::new(
            "A",
            "the controllability matrix [B, AB, ..., A^(n-1) B] overflows f64 (scale A and B down)",
        )
        .into());
    }
    Ok(c)
}

/// Numerical rank of a matrix by SVD: singular values above `tol`, default
/// `max(rows, cols) * sigma_max * machine epsilon` (as numpy's `matrix_rank`).
pub fn numerical_rank(m: &DMatrix<f64>, tol: Option<f64>) -> Result<usize, AnalysisError> {
    if let Some(t) = tol {
        if !(t.is_finite() && t >= 0.0) {
            return Err(ParamError::new("tol", format!("must be finite and >= 0, got {t}")).into());
        }
    }
    let sv = super::svd::singular_values("controllability matrix", m)?;
    let smax = sv.iter().cloned().fold(0.0, f64::max);
    let tol = tol.unwrap_or(m.nrows().max(m.ncols()) as f64 * smax * f64::EPSILON);
    Ok(sv.iter().filter(|&&s| s > tol).count())
}

/// Rank of the controllability matrix (see [`numerical_rank`] for `tol`). The matrix is built
/// from the balanced pair (T A T^-1, T B) with T diagonal, to make the default tolerance
/// independent of the units of the states (rank is invariant under this change of coordinates).
pub fn controllability_rank(a: &DMatrix<f64>, b: &DMatrix<f64>, tol: Option<f64>) -> Result<usize, AnalysisError> {
    check::pair(a, b)?;
    if tol.is_some() {
        return numerical_rank(&controllability_matrix(a, b)?, tol);
    }
    // Scale each block A^k B by 1 / |A|^k so that the columns of C have comparable size.
    let n = a.nrows();
    let m = b.ncols();
    // Frobenius norms without underflow (entries ~1e-200 would square to 0).
    let norm = |m: &DMatrix<f64>| {
        let s = m.amax();
        if s > 0.0 {
            s * (m / s).norm()
        } else {
            f64::MIN_POSITIVE
        }
    };
    let na = norm(a);
    let mut c = DMatrix::zeros(n, n * m);
    let mut blk = b.clone() / norm(b);
    for k in 0..n {
        c.view_mut((0, k * m), (n, m)).copy_from(&blk);
        blk = (a * &blk) / na;
    }
    numerical_rank(&c, None)
}

/// Whether (A, B) is controllable: full [`controllability_rank`] (default tolerance).
pub fn controllable(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<bool, AnalysisError> {
    let (n, _) = check::pair(a, b)?;
    Ok(controllability_rank(a, b, None)? == n)
}

/// The paper's analytic controllability conditions at a periodic solution (Section IV).
#[derive(Clone, Debug, PartialEq)]
pub struct ControllabilityConditions {
    /// Number of inputs (2 for one lost, 1 otherwise).
    pub inputs: usize,
    /// Corrected a-bar (28) (rad/s).
    pub a_bar: f64,
    /// a-bar as printed in (28) (I_zz^B denominator; erratum 3), for comparison.
    pub a_bar_as_printed: f64,
    /// r-bar (rad/s).
    pub r_bar: f64,
    /// n_z-bar.
    pub n_z: f64,
    /// omega_sum-bar (rad/s).
    pub omega_sum: f64,
    /// l / I_xx^B (1 / (kg m)).
    pub l_over_ixx: f64,
    /// (37): a r n_z^2 (a + r)^2 (l / I_xx^B)^4 (single-input cases; = |det C| of the paper model).
    pub determinant_37: Option<f64>,
    /// I_xx^B a-bar = (I_xx^T - I_zz^T) r - I_zz^P omega_sum (kg m^2 / s): zero is (39) for two
    /// lost (omega_sum = 2 omega_1) and the sign-corrected (41) for three lost (erratum 4).
    pub condition_a_zero: f64,
    /// I_xx^B (a-bar + r-bar) = (I_xx^T + I_xx^B - I_zz^T) r - I_zz^P omega_sum: zero is (40),
    /// resp. the sign-corrected (42).
    pub condition_a_plus_r_zero: f64,
    /// Whether the paper's conditions say the pair is controllable: l != 0 and n_z != 0 for
    /// three remaining propellers; (38) for one or two remaining (relative tolerance 1e-9).
    pub controllable: bool,
}

/// Evaluates the conditions (37)-(42) at a periodic solution of `vehicle`.
pub fn controllability_conditions(
    vehicle: &Vehicle,
    sol: &PeriodicSolution,
) -> Result<ControllabilityConditions, AnalysisError> {
    let case = check_solution(vehicle, sol)?;
    let [ixx, _, izz] = vehicle.inertia_total;
    let ixb = vehicle.inertia_body()[0];
    let ip = vehicle.prop_inertia[1];
    let r = sol.yaw_rate;
    let sum = sol.omega_sum();
    let a = coupling_constant(vehicle, r, sum);
    let nz = sol.primary_axis[2];
    let lo = vehicle.arm_length / ixb;
    let inputs = case.num_inputs();
    let det = (inputs == 1).then(|| a * r * nz * nz * (a + r).powi(2) * lo.powi(4));
    let scale = ((ixx - izz) * r).abs() + (ip * sum).abs() + (ixb * r).abs();
    let c_a = (ixx - izz) * r - ip * sum;
    let c_ar = (ixx + ixb - izz) * r - ip * sum;
    let controllable = if inputs == 2 {
        vehicle.arm_length != 0.0 && nz != 0.0
    } else {
        c_a.abs() > 1e-9 * scale && c_ar.abs() > 1e-9 * scale && nz != 0.0 && r != 0.0
    };
    Ok(ControllabilityConditions {
        inputs,
        a_bar: a,
        a_bar_as_printed: coupling_constant_as_printed(vehicle, r, sum),
        r_bar: r,
        n_z: nz,
        omega_sum: sum,
        l_over_ixx: lo,
        determinant_37: det,
        condition_a_zero: c_a,
        condition_a_plus_r_zero: c_ar,
        controllable,
    })
}

/// The extended system (47)-(49) with first-order motor states of time constant `sigma_mot` (s):
/// A_e = [[A, B], [0, -I / sigma_mot]], B_e = [0; I / sigma_mot].
pub fn extended_model(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    sigma_mot: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>), AnalysisError> {
    check::motor_time_constant(sigma_mot)?;
    check::pair(a, b)?;
    let n = a.nrows();
    let m = b.ncols();
    let mut ae = DMatrix::zeros(n + m, n + m);
    ae.view_mut((0, 0), (n, n)).copy_from(a);
    ae.view_mut((0, n), (n, m)).copy_from(b);
    let mut be = DMatrix::zeros(n + m, m);
    for i in 0..m {
        ae[(n + i, n + i)] = -1.0 / sigma_mot;
        be[(n + i, i)] = 1.0 / sigma_mot;
    }
    Ok((ae, be))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::periodic::periodic_solution;

    fn lost(p: &[i64]) -> LostSet {
        LostSet::from_propellers(p).unwrap()
    }

    #[test]
    fn b_matrices_match_33_35() {
        let v = Vehicle::paper();
        let k = v.arm_length / v.inertia_body()[0];
        let s1 = periodic_solution(&v, LostSet::PAPER_ONE, Some(0.5)).unwrap();
        let (_, b) = reduced_attitude_model(&v, &s1).unwrap();
        let b33 = DMatrix::from_row_slice(4, 2, &[0.0, k, k, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!((&b - &b33).amax() < 1e-12);
        let s2 = periodic_solution(&v, LostSet::PAPER_TWO, None).unwrap();
        let (_, b) = reduced_attitude_model(&v, &s2).unwrap();
        assert!((&b - DMatrix::from_column_slice(4, 1, &[0.0, k, 0.0, 0.0])).amax() < 1e-12);
        let s3 = periodic_solution(&v, LostSet::PAPER_THREE, None).unwrap();
        let (_, b) = reduced_attitude_model(&v, &s3).unwrap();
        assert!((&b - DMatrix::from_column_slice(4, 1, &[0.0, k, 0.0, 0.0])).amax() < 1e-12);
    }

    #[test]
    fn a_matrix_is_27_with_corrected_a_bar() {
        let v = Vehicle::paper();
        let s = periodic_solution(&v, LostSet::PAPER_TWO, None).unwrap();
        let (a, _) = reduced_attitude_model(&v, &s).unwrap();
        let ab = coupling_constant(&v, s.yaw_rate, s.omega_sum());
        let r = s.yaw_rate;
        let a27 = DMatrix::from_row_slice(
            4,
            4,
            &[0.0, ab, 0.0, 0.0, -ab, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, r, 1.0, 0.0, -r, 0.0],
        );
        assert!((&a - &a27).amax() < 1e-12);
        // a-bar = ((Ixx - Izz) r - Izz^P sum) / Ixx^B: here (-0.0023 * 30.14 + 1.5e-5 * 1238) / 3.2e-3.
        assert!((ab - (-0.0023 * r + 1.5e-5 * 2.0 * 618.5) / 3.2e-3).abs() < 0.05, "{ab}");
    }

    #[test]
    fn two_lost_exact_equals_paper_model() {
        // n-bar = (0, 0, 1) and p = q = 0: the paper's A is exact, and u1 leaves omega_sum unchanged to
        // first order, so B is exact too (docs/conventions.md, "The paper's linear model").
        let v = Vehicle::paper();
        let s = periodic_solution(&v, LostSet::PAPER_TWO, None).unwrap();
        let d = model_difference(&v, &s).unwrap();
        assert!(d.a_relative < 1e-8 && d.b_relative < 1e-8, "{d:?}");
    }

    #[test]
    fn exact_jacobian_differs_for_one_and_three_lost() {
        let v = Vehicle::paper();
        let s1 = periodic_solution(&v, LostSet::PAPER_ONE, Some(0.5)).unwrap();
        let d1 = model_difference(&v, &s1).unwrap();
        let s3 = periodic_solution(&v, LostSet::PAPER_THREE, None).unwrap();
        let d3 = model_difference(&v, &s3).unwrap();
        // docs/conventions.md: some entries change by ~8 % (one lost) and ~20 % (three lost).
        assert!(d1.a_max_entry_relative > 0.03 && d1.a_max_entry_relative < 0.2, "{d1:?}");
        assert!(d3.a_max_entry_relative > 0.1 && d3.a_max_entry_relative < 0.4, "{d3:?}");
        assert!(d1.b_relative > 1e-4, "{d1:?}");
        // At rho = 0 the exact input Jacobian is undefined.
        let s0 = periodic_solution(&v, LostSet::PAPER_ONE, Some(0.0)).unwrap();
        assert!(exact_attitude_jacobian(&v, &s0, RigidBody::Paper).is_err());
    }

    #[test]
    fn exact_jacobian_matches_analytic_for_three_lost() {
        // With q = n_y = 0, the exact A adds d(n_dot)/d(n) terms through n_z = sqrt(1 - nx^2 - ny^2):
        // d(nx_dot)/d(nx) = q nx / nz = 0, d(ny_dot)/d(nx) = -r - p nx / nz, ...
        let v = Vehicle::paper();
        let s = periodic_solution(&v, LostSet::PAPER_THREE, None).unwrap();
        let (ae, _) = exact_attitude_jacobian(&v, &s, RigidBody::Paper).unwrap();
        let (ap, _) = reduced_attitude_model(&v, &s).unwrap();
        let [p, _, r] = s.omega_body;
        let [nx, _, nz] = s.primary_axis;
        assert!((ae[(3, 2)] - (-r - p * nx / nz)).abs() < 1e-6 * r.abs());
        assert!((ae[(3, 2)] - ap[(3, 2)]).abs() / ap[(3, 2)].abs() > 0.1);
        assert!((ae[(0, 1)] - ap[(0, 1)]).abs() < 1e-6 * ap[(0, 1)].abs());
    }

    #[test]
    fn controllability_per_case() {
        let v = Vehicle::paper();
        for (l, rho) in [
            (LostSet::PAPER_ONE, Some(0.5)),
            (LostSet::PAPER_TWO, None),
            (LostSet::PAPER_THREE, None),
            (lost(&[2]), Some(0.5)),
            (lost(&[1, 3]), None),
        ] {
            let s = periodic_solution(&v, l, rho).unwrap();
            let (a, b) = reduced_attitude_model(&v, &s).unwrap();
            assert_eq!(controllability_rank(&a, &b, None).unwrap(), 4, "{l:?}");
            let c = controllability_conditions(&v, &s).unwrap();
            assert!(c.controllable);
            if let Some(det) = c.determinant_37 {
                let cm = controllability_matrix(&a, &b).unwrap();
                let d = cm.determinant();
                assert!((d.abs() - det.abs()).abs() < 1e-9 * det.abs(), "det {d} vs (37) {det}");
            }
            let sigma = v.sigma_mot;
            let (ae, be) = extended_model(&a, &b, sigma).unwrap();
            assert_eq!(controllability_rank(&ae, &be, None).unwrap(), ae.nrows());
        }
    }

    #[test]
    fn uncontrollable_configurations_39_40() {
        // (39): a-bar = 0 when I_zz^P = (I_xx^T - I_zz^T) r / omega_sum for two lost (r and omega_1
        // do not depend on I_zz^P).
        let v = Vehicle::paper();
        let s = periodic_solution(&v, LostSet::PAPER_TWO, None).unwrap();
        let ip = (v.inertia_total[0] - v.inertia_total[2]) * s.yaw_rate / s.omega_sum();
        let v39 = Vehicle { prop_inertia: [0.0, ip], ..Vehicle::paper() };
        let s39 = periodic_solution(&v39, LostSet::PAPER_TWO, None).unwrap();
        let c = controllability_conditions(&v39, &s39).unwrap();
        assert!(c.a_bar.abs() < 1e-9 && !c.controllable);
        let (a, b) = reduced_attitude_model(&v39, &s39).unwrap();
        assert_eq!(controllability_rank(&a, &b, None).unwrap(), 3, "a-bar = 0: p uncontrollable");
        // (40): a-bar + r-bar = 0 when I_zz^T = I_xx^T + I_xx^B - I_zz^P omega_sum / r (here I_zz^T is
        // changed; I_zz^B follows).
        let izz = v.inertia_total[0] + v.inertia_body()[0] - v.prop_inertia[1] * s.omega_sum() / s.yaw_rate;
        let v40 = Vehicle { inertia_total: [3.2e-3, 3.2e-3, izz], ..Vehicle::paper() };
        let s40 = periodic_solution(&v40, LostSet::PAPER_TWO, None).unwrap();
        let c = controllability_conditions(&v40, &s40).unwrap();
        assert!((c.a_bar + c.r_bar).abs() < 1e-9 && !c.controllable);
        let (a, b) = reduced_attitude_model(&v40, &s40).unwrap();
        assert_eq!(controllability_rank(&a, &b, None).unwrap(), 2, "a + r = 0: two uncontrollable modes");
    }

    #[test]
    fn erratum_4_sign_of_41_42() {
        // Printed (41): (I_zz - I_xx) r = I_zz^P omega_1; at the r that satisfies it, a-bar != 0.
        // Corrected: (I_zz - I_xx) r = -I_zz^P omega_1 gives a-bar = 0.
        let v = Vehicle::paper();
        let s = periodic_solution(&v, LostSet::PAPER_THREE, None).unwrap();
        let w1 = s.propeller_speeds[0];
        let dz = v.inertia_total[2] - v.inertia_total[0];
        let ip = v.prop_inertia[1];
        let r_printed = ip * w1 / dz;
        let r_fixed = -ip * w1 / dz;
        assert!(coupling_constant(&v, r_printed, w1).abs() > 1.0);
        assert!(coupling_constant(&v, r_fixed, w1).abs() < 1e-12);
        // (42): (I_zz - I_xx - I_xx^B) r = -I_zz^P omega_1 gives a + r = 0.
        let r42 = -ip * w1 / (dz - v.inertia_body()[0]);
        assert!((coupling_constant(&v, r42, w1) + r42).abs() < 1e-12);
        let r42p = ip * w1 / (dz - v.inertia_body()[0]);
        assert!((coupling_constant(&v, r42p, w1) + r42p).abs() > 1.0);
    }

    #[test]
    fn input_maps_hold_total_thrust() {
        for l in [LostSet::PAPER_ONE, lost(&[1]), LostSet::PAPER_TWO, lost(&[1, 3])] {
            let m = input_map(l).unwrap();
            for j in 0..m.ncols() {
                assert!(m.column(j).sum().abs() < 1e-15);
            }
        }
        let m = input_map(LostSet::PAPER_ONE).unwrap();
        // f2 = f2-bar + u2, f1 = (f_sum - f2 - u1) / 2, f3 = (f_sum - f2 + u1) / 2.
        assert_eq!(m.row(1).iter().cloned().collect::<Vec<_>>(), vec![0.0, 1.0]);
        assert_eq!(m.row(0).iter().cloned().collect::<Vec<_>>(), vec![-0.5, -0.5]);
        assert_eq!(m.row(2).iter().cloned().collect::<Vec<_>>(), vec![0.5, -0.5]);
    }

    #[test]
    fn extended_model_shape_and_errors() {
        let a = DMatrix::identity(4, 4);
        let b = DMatrix::from_element(4, 2, 1.0);
        let (ae, be) = extended_model(&a, &b, 0.015).unwrap();
        assert_eq!((ae.nrows(), ae.ncols(), be.nrows(), be.ncols()), (6, 6, 6, 2));
        assert!((ae[(4, 4)] + 1.0 / 0.015).abs() < 1e-12 && (be[(5, 1)] - 1.0 / 0.015).abs() < 1e-12);
        assert_eq!(ae[(0, 4)], 1.0);
        assert!(matches!(extended_model(&a, &b, 0.0), Err(AnalysisError::Param(ref p)) if p.field == "sigma_mot"));
        assert!(
            matches!(extended_model(&a, &DMatrix::zeros(3, 1), 0.01), Err(AnalysisError::Param(ref p)) if p.field == "B")
        );
    }
}
