//! Section III: the relaxed-hover periodic solutions (constant body rates about a body-fixed
//! primary axis that points up) for one, two opposing and three lost propellers.
//!
//! # Method
//! The eleven unknowns (n, omega_body, epsilon, omega_1..4) satisfy eleven equations: (12)-(14)
//! with zero derivative (written as in [`crate::dynamics::Model::omega_dot`], i.e. with a general
//! diagonal I^T and the gyroscopic term omega x (I^T omega + I_zz^P omega_sum z)), (16) (three),
//! (17), (18) and three constraints that fix the case (lost omega_i = 0, f1 = f3, f2 = rho f1).
//!
//! 1. With the forces in a fixed ratio, f = F c, the equations reduce exactly to one scalar
//!    equation in F: (14) gives r, the moment equation about the arm axis gives the one non-zero
//!    horizontal rate (p for a propeller pair on the x arm, q otherwise; the other is zero, as the
//!    paper notes below (13) and in III-C), and (18) with n = sign(r) omega / |omega| gives
//!    `G(F) = f_sum n_z / (m g) - 1 = 0`. Its roots are bracketed on a logarithmic grid and
//!    bisected. The denominator `D = (I_zz^T - I_axis^T) r + I_zz^P omega_sum` of the horizontal
//!    rate cannot change sign along a branch (the rate would be infinite), which is how the
//!    branch is chosen: for one lost with rho < 2, the sign D has at rho = 0 (the branch that
//!    continues from the two-propeller solution); for rho > 2, the sign it has at rho -> infinity
//!    (the single-propeller solution of the opposite propeller). Near rho = 2 the other roots
//!    ("spurious", with the opposite sign of D and forces of hundreds of newtons) are excluded.
//! 2. The full eleven-equation system is then solved by damped Newton (analytic Jacobian,
//!    backtracking line search) from that point, and the residual of every equation, relative to
//!    the size of its terms, must be below [`RESIDUAL_TOL`]; otherwise an error is returned.
//!
//! The periodic solution is the same for [`crate::dynamics::RigidBody::Paper`] and `Exact`
//! (they differ only in the inertia multiplying omega_dot, which is zero here).

// Negated comparisons are deliberate: they treat NaN as failure.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use crate::error::{AnalysisError, ParamError};
use crate::failure::LostSet;
use crate::vehicle::Vehicle;
use nalgebra::{SMatrix, SVector, Vector3};

/// The paper's choice of rho = f2 / f1 for one lost propeller (Section V-D).
pub const PAPER_RHO: f64 = 0.5;

/// Largest accepted relative residual of the eleven equations at a returned solution.
pub const RESIDUAL_TOL: f64 = 1e-10;

/// Which loss case, with the roles of the propellers (0-based indices).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LossCase {
    /// One lost (`lost`); `opposite` runs at rho times the force of the equal `sides` pair.
    /// `sides` are ascending; for the paper's propeller 4 lost: sides = (1, 3), opposite = 2
    /// (1-based).
    One { lost: usize, opposite: usize, sides: [usize; 2] },
    /// Two opposing lost; the `remaining` pair (ascending) run at equal force.
    TwoOpposing { lost: [usize; 2], remaining: [usize; 2] },
    /// Three lost; one propeller remains.
    Three { remaining: usize },
}

impl LossCase {
    /// Classifies a lost set; two adjacent, none or four lost are rejected (field `lost`).
    pub fn from_lost(lost: LostSet) -> Result<Self, ParamError> {
        let l: Vec<usize> = (0..4).filter(|&i| lost.is_lost(i)).collect();
        let r: Vec<usize> = (0..4).filter(|&i| !lost.is_lost(i)).collect();
        match l.len() {
            1 => Ok(LossCase::One { lost: l[0], opposite: (l[0] + 2) % 4, sides: sides_of(l[0]) }),
            2 if l[1] - l[0] == 2 => Ok(LossCase::TwoOpposing { lost: [l[0], l[1]], remaining: [r[0], r[1]] }),
            2 => Err(ParamError::new(
                "lost",
                format!(
                    "two adjacent propellers ({} and {}) are not covered by the paper's analysis (Section III-B); \
                     supported: one lost, two opposing lost ((1, 3) or (2, 4)), or three lost",
                    l[0] + 1,
                    l[1] + 1
                ),
            )),
            3 => Ok(LossCase::Three { remaining: r[0] }),
            n => Err(ParamError::new(
                "lost",
                format!("periodic solutions exist for 1, 2 (opposing) or 3 lost propellers, got {n} lost"),
            )),
        }
    }

    /// Number of remaining propellers.
    pub fn remaining(&self) -> usize {
        match self {
            LossCase::One { .. } => 3,
            LossCase::TwoOpposing { .. } => 2,
            LossCase::Three { .. } => 1,
        }
    }

    /// Number of inputs of the reduced-attitude model (Section IV): 2, 1, 1.
    pub fn num_inputs(&self) -> usize {
        match self {
            LossCase::One { .. } => 2,
            _ => 1,
        }
    }
}

fn sides_of(k: usize) -> [usize; 2] {
    let a = (k + 1) % 4;
    let b = (k + 3) % 4;
    [a.min(b), a.max(b)]
}

/// A periodic solution of Section III. Vectors are in the body frame; units SI.
#[derive(Clone, Debug, PartialEq)]
pub struct PeriodicSolution {
    /// The lost set it was computed for.
    pub lost: LostSet,
    /// rho = f_opposite / f_side (one lost only; rho = f2/f1 for the paper's propeller 4 lost).
    pub rho: Option<f64>,
    /// Thrust of each propeller (N); 0 for lost ones.
    pub forces: [f64; 4],
    /// Signed propeller speeds (rad/s): propellers 1 and 3 negative, 2 and 4 positive, 0 lost.
    pub propeller_speeds: [f64; 4],
    /// Body rates (p, q, r) (rad/s).
    pub omega_body: [f64; 3],
    /// Primary axis n = epsilon omega_body (unit, n_z > 0), (16)-(17).
    pub primary_axis: [f64; 3],
    /// epsilon of (16) (s/rad), sign chosen so that n_z > 0.
    pub epsilon: f64,
    /// Total thrust f_sum (N), (18).
    pub total_thrust: f64,
    /// Yaw rate r (rad/s), (21).
    pub yaw_rate: f64,
    /// Period of the horizontal orbit T_ps = 2 pi / |omega| (s), (19).
    pub period: f64,
    /// Radius of the horizontal orbit R_ps (m), (20).
    pub radius: f64,
    /// Whether every running propeller's force lies in [f_min, f_max] (43).
    pub within_limits: bool,
    /// Largest relative residual of the eleven equations (see [`RESIDUAL_TOL`]).
    pub residual: f64,
}

impl PeriodicSolution {
    /// Sum of the signed propeller speeds omega_sum (rad/s), as in (7).
    pub fn omega_sum(&self) -> f64 {
        self.propeller_speeds.iter().sum()
    }

    /// |omega_body| (rad/s).
    pub fn omega_norm(&self) -> f64 {
        Vector3::from(self.omega_body).norm()
    }

    /// Relative residual of the eleven equations for `vehicle` (checks that a solution, e.g.
    /// one passed back from Python, belongs to this vehicle).
    pub fn check(&self, vehicle: &Vehicle) -> Result<f64, AnalysisError> {
        vehicle.validate()?;
        let case = LossCase::from_lost(self.lost)?;
        let rho = match case {
            LossCase::One { .. } => {
                self.rho.ok_or_else(|| AnalysisError::Param(ParamError::new("rho", "a one-lost solution needs rho")))?
            }
            _ => 0.0,
        };
        let x = Unknowns::from_solution(self);
        let sys = System::new(vehicle, case, rho);
        Ok(sys.relative_residual(&x))
    }
}

/// The eleven unknowns: n (3), omega_body (3), epsilon, |omega_i| (4).
type X = SVector<f64, 11>;

struct Unknowns;

impl Unknowns {
    fn from_solution(s: &PeriodicSolution) -> X {
        let mut x = X::zeros();
        for i in 0..3 {
            x[i] = s.primary_axis[i];
            x[3 + i] = s.omega_body[i];
        }
        x[6] = s.epsilon;
        for i in 0..4 {
            x[7 + i] = s.propeller_speeds[i].abs();
        }
        x
    }
}

/// The horizontal axis of the non-zero body rate, if any.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Axis {
    X,
    Y,
}

/// Force pattern f = F c and the parameters of the eleven equations.
struct System<'a> {
    v: &'a Vehicle,
    case: LossCase,
    rho: f64,
    c: [f64; 4],
    axis: Option<Axis>,
    w_ref: f64,
}

impl<'a> System<'a> {
    fn new(v: &'a Vehicle, case: LossCase, rho: f64) -> Self {
        let mut c = [0.0; 4];
        let axis = match case {
            LossCase::One { opposite, sides, .. } => {
                c[sides[0]] = 1.0;
                c[sides[1]] = 1.0;
                c[opposite] = rho;
                // The opposite propeller's arm moment is about the axis perpendicular to its arm,
                // and the rate it sustains (gyroscopically) is along its arm.
                Some(if opposite % 2 == 0 { Axis::X } else { Axis::Y })
            }
            LossCase::TwoOpposing { remaining, .. } => {
                c[remaining[0]] = 1.0;
                c[remaining[1]] = 1.0;
                None
            }
            LossCase::Three { remaining } => {
                c[remaining] = 1.0;
                Some(if remaining % 2 == 0 { Axis::X } else { Axis::Y })
            }
        };
        let w_ref = (v.weight() / v.kappa_f).sqrt();
        System { v, case, rho, c, axis, w_ref }
    }

    fn c_sum(&self) -> f64 {
        self.c.iter().sum()
    }

    /// Yaw-torque pattern: kappa_tau sum (-spin_i) c_i, so r = F * yaw_shape / gamma.
    fn yaw_shape(&self) -> f64 {
        self.v.kappa_tau * (self.c[0] - self.c[1] + self.c[2] - self.c[3])
    }

    /// The reduced solution at scale F: (omega_body, omega_sum, D).
    fn reduced(&self, f_scale: f64) -> (Vector3<f64>, f64, f64) {
        let v = self.v;
        let f: [f64; 4] = std::array::from_fn(|i| f_scale * self.c[i]);
        let omega_sum: f64 = (0..4).map(|i| v.speed_for_force(i, f[i])).sum();
        let r = f_scale * self.yaw_shape() / v.gamma;
        let [ixx, iyy, izz] = v.inertia_total;
        let izz_p = v.prop_inertia[1];
        let l = v.arm_length;
        match self.axis {
            None => (Vector3::new(0.0, 0.0, r), omega_sum, 0.0),
            Some(Axis::X) => {
                // y-moment: tau_y + p ((I_zz - I_xx) r + I_zz^P omega_sum) = 0
                let d = (izz - ixx) * r + izz_p * omega_sum;
                let tau_y = l * (f[2] - f[0]);
                (Vector3::new(-tau_y / d, 0.0, r), omega_sum, d)
            }
            Some(Axis::Y) => {
                // x-moment: tau_x - q ((I_zz - I_yy) r + I_zz^P omega_sum) = 0
                let d = (izz - iyy) * r + izz_p * omega_sum;
                let tau_x = l * (f[1] - f[3]);
                (Vector3::new(0.0, tau_x / d, r), omega_sum, d)
            }
        }
    }

    /// G(F) = f_sum n_z / (m g) - 1 along the reduced solution.
    fn g_of(&self, f_scale: f64) -> f64 {
        let (w, _, _) = self.reduced(f_scale);
        let norm = w.norm();
        if !(norm > 0.0) || !norm.is_finite() {
            return -1.0;
        }
        f_scale * self.c_sum() * w.z.abs() / (norm * self.v.weight()) - 1.0
    }

    /// The full eleven-vector at scale F.
    fn unknowns_at(&self, f_scale: f64) -> X {
        let (w, _, _) = self.reduced(f_scale);
        let eps = w.z.signum() / w.norm();
        let mut x = X::zeros();
        for i in 0..3 {
            x[i] = eps * w[i];
            x[3 + i] = w[i];
        }
        x[6] = eps;
        for i in 0..4 {
            x[7 + i] = (f_scale * self.c[i] / self.v.kappa_f).sqrt();
        }
        x
    }

    /// Residuals (scaled to be dimensionless) and, per equation, the size of its terms.
    fn residual(&self, x: &X) -> (X, X) {
        let v = self.v;
        let (l, kt, gam) = (v.arm_length, v.kappa_tau, v.gamma);
        let [ix, iy, iz] = v.inertia_total;
        let ip = v.prop_inertia[1];
        let n = Vector3::new(x[0], x[1], x[2]);
        let (p, q, r) = (x[3], x[4], x[5]);
        let eps = x[6];
        let w = [x[7], x[8], x[9], x[10]];
        let f: [f64; 4] = std::array::from_fn(|i| v.thrust(w[i]));
        let sum: f64 = (0..4).map(|i| Vehicle::spin(i) * w[i]).sum();
        let hz = iz * r + ip * sum;
        let m_scale = l * v.weight();
        let mut e = X::zeros();
        let mut s = X::zeros();
        // (12)-(14) as in Model::omega_dot: tau - omega x h = 0, scaled by l m g.
        let tx = l * (f[1] - f[3]);
        let ty = l * (f[2] - f[0]);
        let tz = kt * (f[0] - f[1] + f[2] - f[3]) - gam * r;
        e[0] = (tx - (q * hz - r * iy * q)) / m_scale;
        e[1] = (ty - (r * ix * p - p * hz)) / m_scale;
        e[2] = (tz - (p * iy * q - q * ix * p)) / m_scale;
        s[0] = (l * (f[1] + f[3]) + (q * hz).abs() + (r * iy * q).abs()) / m_scale;
        s[1] = (l * (f[2] + f[0]) + (r * ix * p).abs() + (p * hz).abs()) / m_scale;
        s[2] = (kt * f.iter().sum::<f64>() + (gam * r).abs() + (p * iy * q).abs() + (q * ix * p).abs()) / m_scale;
        // (16)
        for i in 0..3 {
            e[3 + i] = n[i] - eps * x[3 + i];
            s[3 + i] = n[i].abs() + (eps * x[3 + i]).abs();
        }
        // (17)
        e[6] = n.norm_squared() - 1.0;
        s[6] = 1.0;
        // (18)
        let fsum: f64 = f.iter().sum();
        e[7] = fsum * n.z / v.weight() - 1.0;
        s[7] = (fsum * n.z / v.weight()).abs() + 1.0;
        // Constraints.
        let wr = self.w_ref;
        let mut put = |k: usize, val: f64, scale: f64| {
            e[8 + k] = val / wr;
            s[8 + k] = scale / wr + f64::MIN_POSITIVE;
        };
        match self.case {
            LossCase::One { lost, opposite, sides } => {
                put(0, w[lost], w[lost].abs());
                put(1, w[sides[0]] - w[sides[1]], w[sides[0]].abs() + w[sides[1]].abs());
                let sr = self.rho.sqrt();
                put(2, w[opposite] - sr * w[sides[0]], w[opposite].abs() + sr * w[sides[0]].abs());
            }
            LossCase::TwoOpposing { lost, remaining } => {
                put(0, w[lost[0]], w[lost[0]].abs());
                put(1, w[lost[1]], w[lost[1]].abs());
                put(2, w[remaining[0]] - w[remaining[1]], w[remaining[0]].abs() + w[remaining[1]].abs());
            }
            LossCase::Three { remaining } => {
                let l: Vec<usize> = (0..4).filter(|&i| i != remaining).collect();
                for (k, &i) in l.iter().enumerate() {
                    put(k, w[i], w[i].abs());
                }
            }
        }
        (e, s)
    }

    /// max_j |e_j| / max(s_j, 1): relative residual of the eleven equations.
    fn relative_residual(&self, x: &X) -> f64 {
        let (e, s) = self.residual(x);
        if e.iter().any(|v| !v.is_finite()) {
            return f64::INFINITY;
        }
        (0..11).map(|j| e[j].abs() / s[j].max(1.0)).fold(0.0, f64::max)
    }

    /// Analytic Jacobian of [`Self::residual`]'s first output.
    fn jacobian(&self, x: &X) -> SMatrix<f64, 11, 11> {
        let v = self.v;
        let (l, kf, kt, gam) = (v.arm_length, v.kappa_f, v.kappa_tau, v.gamma);
        let [ix, iy, iz] = v.inertia_total;
        let ip = v.prop_inertia[1];
        let (p, q, r) = (x[3], x[4], x[5]);
        let eps = x[6];
        let w = [x[7], x[8], x[9], x[10]];
        let sum: f64 = (0..4).map(|i| Vehicle::spin(i) * w[i]).sum();
        let hz = iz * r + ip * sum;
        let ms = l * v.weight();
        let mut j = SMatrix::<f64, 11, 11>::zeros();
        let df: [f64; 4] = std::array::from_fn(|i| 2.0 * kf * w[i]);
        // e0 = (l (f1 - f3) - q hz + r iy q) / ms
        j[(0, 4)] = (-hz + r * iy) / ms;
        j[(0, 5)] = (-q * iz + iy * q) / ms;
        // e1 = (l (f2 - f0) - r ix p + p hz) / ms
        j[(1, 3)] = (-r * ix + hz) / ms;
        j[(1, 5)] = (-ix * p + p * iz) / ms;
        // e2 = (kt (f0 - f1 + f2 - f3) - gam r - (iy - ix) p q) / ms
        j[(2, 3)] = -(iy - ix) * q / ms;
        j[(2, 4)] = -(iy - ix) * p / ms;
        j[(2, 5)] = -gam / ms;
        for i in 0..4 {
            let s = Vehicle::spin(i);
            let col = 7 + i;
            let dtx = l
                * df[i]
                * if i == 1 {
                    1.0
                } else if i == 3 {
                    -1.0
                } else {
                    0.0
                };
            let dty = l
                * df[i]
                * if i == 2 {
                    1.0
                } else if i == 0 {
                    -1.0
                } else {
                    0.0
                };
            j[(0, col)] = (dtx - q * ip * s) / ms;
            j[(1, col)] = (dty + p * ip * s) / ms;
            j[(2, col)] = kt * (-s) * df[i] / ms;
        }
        for i in 0..3 {
            j[(3 + i, i)] = 1.0;
            j[(3 + i, 3 + i)] = -eps;
            j[(3 + i, 6)] = -x[3 + i];
            j[(6, i)] = 2.0 * x[i];
        }
        let fsum: f64 = (0..4).map(|i| v.thrust(w[i])).sum();
        j[(7, 2)] = fsum / v.weight();
        for i in 0..4 {
            j[(7, 7 + i)] = df[i] * x[2] / v.weight();
        }
        let wr = self.w_ref;
        match self.case {
            LossCase::One { lost, opposite, sides } => {
                j[(8, 7 + lost)] = 1.0 / wr;
                j[(9, 7 + sides[0])] = 1.0 / wr;
                j[(9, 7 + sides[1])] = -1.0 / wr;
                j[(10, 7 + opposite)] = 1.0 / wr;
                j[(10, 7 + sides[0])] = -self.rho.sqrt() / wr;
            }
            LossCase::TwoOpposing { lost, remaining } => {
                j[(8, 7 + lost[0])] = 1.0 / wr;
                j[(9, 7 + lost[1])] = 1.0 / wr;
                j[(10, 7 + remaining[0])] = 1.0 / wr;
                j[(10, 7 + remaining[1])] = -1.0 / wr;
            }
            LossCase::Three { remaining } => {
                let l: Vec<usize> = (0..4).filter(|&i| i != remaining).collect();
                for (k, &i) in l.iter().enumerate() {
                    j[(8 + k, 7 + i)] = 1.0 / wr;
                }
            }
        }
        j
    }

    /// Damped Newton on the eleven equations from `x0`.
    fn newton(&self, x0: X) -> Result<(X, f64), AnalysisError> {
        let mut x = x0;
        let merit = |x: &X| 0.5 * self.residual(x).0.norm_squared();
        let mut phi = merit(&x);
        for _ in 0..60 {
            if self.relative_residual(&x) < 1e-15 {
                break;
            }
            let (e, _) = self.residual(&x);
            let jac = self.jacobian(&x);
            let dx = match jac.lu().solve(&(-e)) {
                Some(d) if d.iter().all(|v| v.is_finite()) => d,
                _ => {
                    return Err(AnalysisError::NotConverged(
                        "singular Jacobian in the periodic-solution Newton iteration".into(),
                    ))
                }
            };
            let mut alpha = 1.0;
            let mut accepted = false;
            for _ in 0..40 {
                let xn = x + dx * alpha;
                let pn = merit(&xn);
                if pn.is_finite() && pn <= (1.0 - 1e-4 * alpha) * phi {
                    x = xn;
                    phi = pn;
                    accepted = true;
                    break;
                }
                alpha *= 0.5;
            }
            let step = (dx * alpha).abs().component_div(&x.abs().add_scalar(1e-300)).max();
            if !accepted || step < 1e-15 {
                break;
            }
        }
        let res = self.relative_residual(&x);
        if !(res <= RESIDUAL_TOL) {
            return Err(AnalysisError::NotConverged(format!(
                "periodic-solution Newton iteration ended with relative residual {res:e} (> {RESIDUAL_TOL:e})"
            )));
        }
        Ok((x, res))
    }
}

/// Options of the root search (exposed for tests and the sweep).
#[derive(Clone, Copy, Debug)]
struct Search {
    /// A previous solution's force scale F (N) to prefer when several roots qualify.
    hint: Option<f64>,
}

/// Force scale F* > 0 at which D = a F + b sqrt(F) vanishes (the horizontal rate is infinite
/// there), if any.
fn pole(sys: &System) -> Option<f64> {
    sys.axis?;
    // D(F) = sqrt(F) (a sqrt(F) + b): evaluate a and b from two points.
    let d1 = sys.reduced(1.0).2; // a + b
    let d4 = sys.reduced(4.0).2; // 4 a + 2 b
    let a = 0.5 * d4 - d1;
    let b = d1 - a;
    if a == 0.0 {
        return None;
    }
    let s = -b / a;
    (s > 0.0).then_some(s * s)
}

/// All sign changes of G on [lo, hi] (a logarithmic grid, then bisection), ascending.
fn roots_in(sys: &System, lo: f64, hi: f64) -> Vec<f64> {
    let mut out = Vec::new();
    // A non-finite interval (an overflowed force scale) has no grid: nothing to search.
    if !(hi > lo && lo > 0.0 && (hi / lo).is_finite()) {
        return out;
    }
    // 600 points a decade, at most ~600 decades of f64: the loop is bounded.
    let n = ((hi / lo).log10() * 600.0).ceil().clamp(50.0, 400_000.0) as usize;
    let ratio = (hi / lo).ln() / n as f64;
    let mut fa = lo;
    let mut ga = sys.g_of(lo);
    for k in 1..=n {
        let fb = if k == n { hi } else { lo * (ratio * k as f64).exp() };
        let gb = sys.g_of(fb);
        if ga.is_finite() && gb.is_finite() && (ga <= 0.0) != (gb <= 0.0) {
            let (mut a, mut b, mut g_a) = (fa, fb, ga);
            for _ in 0..200 {
                let m = 0.5 * (a + b);
                let gm = sys.g_of(m);
                if (gm <= 0.0) == (g_a <= 0.0) {
                    a = m;
                    g_a = gm;
                } else {
                    b = m;
                }
                if b - a <= 4.0 * f64::EPSILON * b {
                    break;
                }
            }
            out.push(0.5 * (a + b));
        }
        fa = fb;
        ga = gb;
    }
    out
}

/// Roots of G on [f_lo, f_hi] where D has the sign `d_sign` (any sign if `None`), ascending;
/// the interval is split at the pole of the horizontal rate.
fn roots(sys: &System, f_lo: f64, f_hi: f64, d_sign: Option<f64>) -> Vec<f64> {
    let mut pieces = Vec::new();
    match pole(sys) {
        Some(fp) if fp > f_lo && fp < f_hi => {
            pieces.push((f_lo, fp * (1.0 - 1e-12)));
            pieces.push((fp * (1.0 + 1e-12), f_hi));
        }
        _ => pieces.push((f_lo, f_hi)),
    }
    let mut out = Vec::new();
    for (lo, hi) in pieces {
        let mid = (lo * hi).sqrt();
        if let Some(sg) = d_sign {
            if sys.reduced(mid).2 * sg <= 0.0 {
                continue;
            }
        }
        out.extend(roots_in(sys, lo, hi));
    }
    out
}

fn no_solution(msg: impl Into<String>) -> AnalysisError {
    AnalysisError::NoSolution(msg.into())
}

fn solve_case(v: &Vehicle, lost: LostSet, rho: Option<f64>, search: Search) -> Result<PeriodicSolution, AnalysisError> {
    v.validate()?;
    let case = LossCase::from_lost(lost)?;
    let rho_v = match (case, rho) {
        (LossCase::One { .. }, None) => PAPER_RHO,
        (LossCase::One { .. }, Some(r)) => {
            if !r.is_finite() || r < 0.0 {
                return Err(ParamError::new("rho", format!("must be finite and >= 0, got {r}")).into());
            }
            r
        }
        (_, Some(r)) => {
            return Err(ParamError::new(
                "rho",
                format!("rho = f2/f1 applies to one lost propeller only (got rho = {r} for {} lost)", lost.count()),
            )
            .into())
        }
        (_, None) => 0.0,
    };
    if v.gamma == 0.0 {
        return Err(no_solution("yaw drag gamma = 0: (14) has no steady yaw rate, so no periodic solution"));
    }
    let sys = System::new(v, case, rho_v);
    let yaw = sys.yaw_shape();
    if yaw.abs() <= 1e-12 * v.kappa_tau.max(f64::MIN_POSITIVE) * sys.c_sum() || yaw == 0.0 {
        let why = if matches!(case, LossCase::One { .. }) {
            format!("rho = {rho_v}: the reaction torques cancel, so r = 0 by (21) and n_z = 0; (18) cannot hold (the discontinuity at rho = 2)")
        } else {
            "kappa_tau = 0: no reaction torque, so r = 0 by (21) and n_z = 0; (18) cannot hold".to_string()
        };
        return Err(no_solution(why));
    }

    // Branch selection by the sign of D (see the module docs).
    let d_sign = match case {
        LossCase::One { opposite, .. } => {
            let reference = if rho_v < 2.0 {
                // rho = 0: the two-propeller solution of the side pair.
                let s0 = System::new(v, case, 0.0);
                s0.reduced(0.5 * v.weight()).2
            } else {
                // rho -> infinity: the single-propeller solution of the opposite propeller.
                let mut three = LostSet::NONE;
                for i in 0..4 {
                    if i != opposite {
                        three = LostSet::from_bits(three.bits() | (1 << i)).expect("bits < 16");
                    }
                }
                let s3 = solve_case(v, three, None, Search { hint: None })?;
                let s3sys = System::new(v, LossCase::from_lost(three)?, 0.0);
                s3sys.reduced(s3.forces[opposite]).2
            };
            if reference == 0.0 {
                return Err(no_solution(
                    "the reference solution has a vanishing gyroscopic coefficient (I_zz - I_xx) r + I_zz^P omega_sum; branch undefined",
                ));
            }
            Some(reference.signum())
        }
        _ => None,
    };
    let f_lo = v.weight() / sys.c_sum() * (1.0 - 1e-12);
    let f_hi = v.weight() / sys.c_sum() * 1e10;
    let cands =
        if let LossCase::TwoOpposing { .. } = case { vec![0.5 * v.weight()] } else { roots(&sys, f_lo, f_hi, d_sign) };
    let f_scale = match (cands.len(), search.hint) {
        (0, _) => {
            return Err(no_solution(format!(
                "no force level F in [{:.3e}, {:.3e}] N satisfies (12)-(18) on the {} branch",
                f_lo,
                f_hi,
                match case {
                    LossCase::One { .. } if rho_v < 2.0 => "rho < 2 (continuing from rho = 0)",
                    LossCase::One { .. } => "rho > 2 (continuing from rho = infinity)",
                    _ => "single-propeller",
                }
            )))
        }
        (_, Some(h)) => {
            *cands.iter().min_by(|a, b| (a.ln() - h.ln()).abs().total_cmp(&(b.ln() - h.ln()).abs())).unwrap()
        }
        (_, None) => cands[0],
    };
    let x0 = sys.unknowns_at(f_scale);
    let (x, res) = sys.newton(x0)?;
    build(v, &sys, lost, rho, rho_v, &x, res)
}

fn build(
    v: &Vehicle,
    sys: &System,
    lost: LostSet,
    rho: Option<f64>,
    rho_v: f64,
    x: &X,
    res: f64,
) -> Result<PeriodicSolution, AnalysisError> {
    let n = [x[0], x[1], x[2]];
    let omega = [x[3], x[4], x[5]];
    let eps = x[6];
    if !(n[2] > 0.0) {
        return Err(no_solution(format!("the solution has n_z = {} <= 0", n[2])));
    }
    let mut speeds = [0.0; 4];
    let mut forces = [0.0; 4];
    let mut within = true;
    for i in 0..4 {
        let w = x[7 + i];
        if lost.is_lost(i) {
            continue;
        }
        if w < -1e-9 * sys.w_ref {
            return Err(no_solution(format!("propeller {} would need a negative speed magnitude", i + 1)));
        }
        let w = w.max(0.0);
        speeds[i] = Vehicle::spin(i) * w;
        forces[i] = v.thrust(w);
        within &= forces[i] >= v.f_min && forces[i] <= v.f_max;
    }
    let _ = rho_v;
    let wn = Vector3::from(omega).norm();
    let nz = n[2];
    let g = v.gravity;
    // (20), with sqrt(1 - n_z^2) written as |(n_x, n_y)| (no cancellation near n_z = 1).
    let radius = n[0].hypot(n[1]) / nz * g / (wn * wn);
    Ok(PeriodicSolution {
        lost,
        rho: match LossCase::from_lost(lost)? {
            LossCase::One { .. } => Some(rho.unwrap_or(PAPER_RHO)),
            _ => None,
        },
        forces,
        propeller_speeds: speeds,
        omega_body: omega,
        primary_axis: n,
        epsilon: eps,
        total_thrust: forces.iter().sum(),
        yaw_rate: omega[2],
        period: 2.0 * std::f64::consts::PI / wn,
        radius,
        within_limits: within,
        residual: res,
    })
}

/// The periodic solution for `lost` (Section III). `rho = f_opposite / f_side` is used for one
/// lost propeller only (default [`PAPER_RHO`]; it is f2/f1 for the paper's propeller 4 lost) and
/// must be `None` otherwise.
///
/// Errors: [`AnalysisError::Param`] for unsupported sets (two adjacent, none, four) or a bad rho;
/// [`AnalysisError::NoSolution`] at rho = 2 (r = 0 by (21), so n_z = 0), for gamma = 0 or
/// kappa_tau = 0, or when no force level satisfies the equations; [`AnalysisError::NotConverged`]
/// if Newton does not reach [`RESIDUAL_TOL`].
pub fn periodic_solution(
    vehicle: &Vehicle,
    lost: LostSet,
    rho: Option<f64>,
) -> Result<PeriodicSolution, AnalysisError> {
    solve_case(vehicle, lost, rho, Search { hint: None })
}

/// Periodic solutions for one lost propeller over `rhos` (Fig. 3), in the given order, each on
/// the branch of [`periodic_solution`]; consecutive points on the same side of rho = 2 use the
/// previous force level as a warm start to pick among several admissible roots (continuation).
/// Points without a solution (rho = 2) are errors in the returned vector.
pub fn rho_sweep(
    vehicle: &Vehicle,
    lost: LostSet,
    rhos: &[f64],
) -> Result<Vec<Result<PeriodicSolution, AnalysisError>>, AnalysisError> {
    vehicle.validate()?;
    let case = LossCase::from_lost(lost)?;
    let LossCase::One { sides, .. } = case else {
        return Err(ParamError::new("lost", "a rho sweep needs exactly one lost propeller").into());
    };
    let mut out = Vec::with_capacity(rhos.len());
    let mut prev: Option<(f64, f64)> = None; // (rho, F)
    for &rho in rhos {
        let hint = match prev {
            Some((r0, f0)) if (r0 < 2.0) == (rho < 2.0) => Some(f0),
            _ => None,
        };
        let s = solve_case(vehicle, lost, Some(rho), Search { hint });
        if let Ok(sol) = &s {
            prev = Some((rho, sol.forces[sides[0]]));
        }
        out.push(s);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{Aero, Model, RigidBody};

    fn lost(p: &[i64]) -> LostSet {
        LostSet::from_propellers(p).unwrap()
    }

    fn omega_dot_norm(v: &Vehicle, s: &PeriodicSolution, rb: RigidBody) -> f64 {
        let m = Model::new(v.clone(), Aero::default(), rb);
        let w = Vector3::from(s.omega_body);
        m.omega_dot(&w, &s.propeller_speeds, &[0.0; 4]).norm()
    }

    fn round(x: f64, digits: i32) -> f64 {
        let k = 10f64.powi(digits);
        (x * k).round() / k
    }

    #[test]
    fn two_lost_reproduces_57_59_to_printed_digits() {
        let v = Vehicle::paper();
        let s = periodic_solution(&v, LostSet::PAPER_TWO, None).unwrap();
        assert_eq!(round(s.forces[0], 2), 2.45);
        assert_eq!(round(s.forces[2], 2), 2.45);
        assert_eq!(s.forces[1], 0.0);
        assert_eq!(round(s.propeller_speeds[0], 0), -619.0);
        assert_eq!(round(s.propeller_speeds[2], 0), -619.0);
        assert_eq!(round(s.omega_body[2], 1), 30.1);
        assert!(s.omega_body[0].abs() < 1e-12 && s.omega_body[1].abs() < 1e-12);
        assert!((s.primary_axis[2] - 1.0).abs() < 1e-14);
        assert!(s.radius.abs() < 1e-12);
        assert!(s.within_limits);
        // Closed forms (22)-(24).
        assert!((s.forces[0] - 0.5 * v.weight()).abs() < 1e-12);
        assert!((s.omega_body[2] - v.kappa_tau * v.weight() / v.gamma).abs() < 1e-9);
        assert!(omega_dot_norm(&v, &s, RigidBody::Paper) < 1e-9);
    }

    #[test]
    fn three_lost_reproduces_62_64_to_printed_digits() {
        let v = Vehicle::paper();
        let s = periodic_solution(&v, LostSet::PAPER_THREE, None).unwrap();
        assert_eq!(round(s.forces[0], 2), 5.37);
        assert_eq!(round(s.propeller_speeds[0], 0), -915.0);
        assert_eq!(round(s.omega_body[0], 1), 14.7);
        assert_eq!(round(s.omega_body[1], 1), 0.0);
        assert_eq!(round(s.omega_body[2], 1), 33.0);
        assert_eq!(round(s.primary_axis[0], 2), 0.41);
        assert_eq!(round(s.primary_axis[1], 2), 0.0);
        assert_eq!(round(s.primary_axis[2], 2), 0.91);
        assert!(!s.within_limits, "5.37 N exceeds f_max = 3.8 N (V-F)");
        assert!(omega_dot_norm(&v, &s, RigidBody::Paper) < 1e-9);
        assert!(omega_dot_norm(&v, &s, RigidBody::Exact) < 1e-9);
        let v2 = Vehicle { f_max: 7.6, ..Vehicle::paper() };
        assert!(periodic_solution(&v2, LostSet::PAPER_THREE, None).unwrap().within_limits);
    }

    /// One lost at rho = 0.5, (50)-(53). The stated parameters do not reproduce the printed
    /// values exactly (see docs/errata.md, "What the stated parameters reproduce"): measured f1 = 2.0403 N (printed
    /// 2.05, -0.5 %), q = 5.366 rad/s (5.69, -5.7 %), r = 18.808 (18.89, -0.4 %), n = (0, 0.2744,
    /// 0.9616) (0.289, 0.958: -5 %, +0.4 %), R = 7.3 mm (8 mm, printed to one digit). The
    /// tolerances are the measured deviations plus a margin; the printed values satisfy (16)-(18)
    /// and (21) but not (12), so no parameter choice of ours is involved.
    #[test]
    fn one_lost_rho_half_within_documented_tolerance_of_50_53() {
        let v = Vehicle::paper();
        let s = periodic_solution(&v, LostSet::PAPER_ONE, Some(0.5)).unwrap();
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
        assert!((s.forces[0] - s.forces[2]).abs() < 1e-12);
        assert!((s.forces[1] - 0.5 * s.forces[0]).abs() < 1e-12);
        assert_eq!(s.forces[3], 0.0);
        assert!(rel(s.forces[0], 2.05) < 0.01, "f1 = {}", s.forces[0]);
        assert!(rel(s.forces[1], 1.02) < 0.01, "f2 = {}", s.forces[1]);
        assert!(s.omega_body[0].abs() < 1e-12);
        assert!(rel(s.omega_body[1], 5.69) < 0.07, "q = {}", s.omega_body[1]);
        assert!(rel(s.omega_body[2], 18.89) < 0.01, "r = {}", s.omega_body[2]);
        assert!(rel(s.primary_axis[1], 0.289) < 0.06, "n_y = {}", s.primary_axis[1]);
        assert!(rel(s.primary_axis[2], 0.958) < 0.01, "n_z = {}", s.primary_axis[2]);
        assert!((s.radius - 0.008).abs() < 0.001, "R = {}", s.radius);
        assert!(s.within_limits);
        assert!(omega_dot_norm(&v, &s, RigidBody::Paper) < 1e-9);
        // Consistency of (16)-(20).
        let w = s.omega_norm();
        for i in 0..3 {
            assert!((s.primary_axis[i] - s.epsilon * s.omega_body[i]).abs() < 1e-12);
        }
        assert!((s.total_thrust * s.primary_axis[2] - v.weight()).abs() < 1e-10);
        assert!((s.period - 2.0 * std::f64::consts::PI / w).abs() < 1e-12);
    }

    #[test]
    fn any_failed_index_by_symmetry() {
        let v = Vehicle::paper();
        let base = periodic_solution(&v, LostSet::PAPER_ONE, Some(0.5)).unwrap();
        for k in 1..=4 {
            let s = periodic_solution(&v, lost(&[k]), Some(0.5)).unwrap();
            assert!(omega_dot_norm(&v, &s, RigidBody::Paper) < 1e-9);
            assert!((s.omega_norm() - base.omega_norm()).abs() < 1e-9);
            assert!((s.total_thrust - base.total_thrust).abs() < 1e-9);
            assert!((s.primary_axis[2] - base.primary_axis[2]).abs() < 1e-12);
            assert_eq!(s.forces[(k - 1) as usize], 0.0);
        }
        let base3 = periodic_solution(&v, LostSet::PAPER_THREE, None).unwrap();
        for rem in 1..=4 {
            let l: Vec<i64> = (1..=4).filter(|&i| i != rem).collect();
            let s = periodic_solution(&v, lost(&l), None).unwrap();
            assert!(omega_dot_norm(&v, &s, RigidBody::Paper) < 1e-9);
            assert!((s.forces[(rem - 1) as usize] - base3.forces[0]).abs() < 1e-9);
            assert!((s.omega_norm() - base3.omega_norm()).abs() < 1e-9);
        }
        let s13 = periodic_solution(&v, lost(&[1, 3]), None).unwrap();
        assert!((s13.yaw_rate + 30.14).abs() < 0.01, "props 2, 4 spin positive: yaw reverses");
        assert!(s13.primary_axis[2] > 0.99999);
    }

    #[test]
    fn errors_are_clear() {
        let v = Vehicle::paper();
        let e = periodic_solution(&v, LostSet::PAPER_ONE, Some(2.0)).unwrap_err();
        assert!(matches!(e, AnalysisError::NoSolution(ref m) if m.contains("rho = 2")), "{e}");
        assert!(
            matches!(periodic_solution(&v, lost(&[1, 2]), None), Err(AnalysisError::Param(ref p)) if p.field == "lost")
        );
        assert!(matches!(periodic_solution(&v, LostSet::NONE, None), Err(AnalysisError::Param(_))));
        assert!(matches!(periodic_solution(&v, lost(&[1, 2, 3, 4]), None), Err(AnalysisError::Param(_))));
        assert!(
            matches!(periodic_solution(&v, LostSet::PAPER_ONE, Some(-1.0)), Err(AnalysisError::Param(ref p)) if p.field == "rho")
        );
        assert!(matches!(periodic_solution(&v, LostSet::PAPER_ONE, Some(f64::NAN)), Err(AnalysisError::Param(_))));
        assert!(
            matches!(periodic_solution(&v, LostSet::PAPER_TWO, Some(0.5)), Err(AnalysisError::Param(ref p)) if p.field == "rho")
        );
        let v0 = Vehicle { gamma: 0.0, ..Vehicle::paper() };
        assert!(matches!(periodic_solution(&v0, LostSet::PAPER_TWO, None), Err(AnalysisError::NoSolution(_))));
        let vk = Vehicle { kappa_tau: 0.0, ..Vehicle::paper() };
        assert!(matches!(periodic_solution(&vk, LostSet::PAPER_THREE, None), Err(AnalysisError::NoSolution(_))));
        let bad = Vehicle { mass: -1.0, ..Vehicle::paper() };
        assert!(matches!(periodic_solution(&bad, LostSet::PAPER_TWO, None), Err(AnalysisError::Param(_))));
    }

    #[test]
    fn sweep_is_continuous_and_limits_hold() {
        let v = Vehicle::paper();
        let rhos: Vec<f64> = (0..=400).map(|k| k as f64 * 0.01).collect();
        let sweep = rho_sweep(&v, LostSet::PAPER_ONE, &rhos).unwrap();
        // rho = 0 recovers the two-lost solution.
        let s0 = sweep[0].as_ref().unwrap();
        let two = periodic_solution(&v, LostSet::PAPER_TWO, None).unwrap();
        assert!((s0.omega_body[2] - two.omega_body[2]).abs() < 1e-9);
        assert!((s0.forces[0] - two.forces[0]).abs() < 1e-12);
        // rho = 2 has no solution; rotation reverses after it.
        assert!(matches!(sweep[200], Err(AnalysisError::NoSolution(_))));
        let mut prev: Option<&PeriodicSolution> = None;
        for (k, s) in sweep.iter().enumerate() {
            let Ok(s) = s else { continue };
            assert!(omega_dot_norm(&v, s, RigidBody::Paper) < 1e-6 * (1.0 + s.omega_norm().powi(2)));
            assert!(s.primary_axis[2] > 0.0);
            assert!(s.primary_axis[0].abs() < 1e-12);
            if rhos[k] < 2.0 {
                assert!(s.yaw_rate > 0.0 && s.omega_body[1] >= 0.0);
            } else {
                assert!(s.yaw_rate < 0.0 && s.omega_body[1] < 0.0);
            }
            if let Some(p) = prev {
                let (r0, r1) = (p.rho.unwrap(), rhos[k]);
                if (r1 < 2.0) == (r0 < 2.0) {
                    // f1 grows like |2 - rho|^-1.2 near 2: allow the change that rate implies.
                    let jump = (s.forces[0] / p.forces[0]).ln().abs();
                    let allowed = 0.05 + 2.0 * (r1 - r0).abs() / (2.0 - r0).abs().min((2.0 - r1).abs());
                    assert!(jump < allowed, "jump {jump} at rho = {r1}");
                }
            }
            prev = Some(s);
            // Single-point solve agrees with the sweep (same branch).
            if k % 37 == 0 {
                let single = periodic_solution(&v, LostSet::PAPER_ONE, Some(rhos[k])).unwrap();
                assert!((single.forces[0] - s.forces[0]).abs() < 1e-9 * s.forces[0]);
            }
        }
        // Near rho = 2 the branch from rho = 0 has f1 growing without bound.
        let near = periodic_solution(&v, LostSet::PAPER_ONE, Some(1.999)).unwrap();
        assert!(near.forces[0] > 1e4 && near.omega_body[1] > 0.0, "{near:?}");
        // Large rho tends to the single-propeller solution of propeller 2.
        let big = periodic_solution(&v, LostSet::PAPER_ONE, Some(1e6)).unwrap();
        let single2 = periodic_solution(&v, lost(&[1, 3, 4]), None).unwrap();
        assert!((big.forces[1] - single2.forces[1]).abs() / single2.forces[1] < 1e-2);
        assert!((big.omega_norm() - single2.omega_norm()).abs() / single2.omega_norm() < 1e-2);
    }

    #[test]
    fn fig3_minima_close_to_printed() {
        // Fig. 3: |omega| min 19.0 rad/s at rho = 0.655; f1 min 2.04 N at rho = 0.563 (both
        // shallow). Measured (stated parameters, golden-section refined in propfail.paper):
        // |omega| 18.62 at rho = 0.675 and f1 2.029 N at rho = 0.579 (-2.0 % and -0.5 %; the
        // docs/errata.md: the one-lost numbers are off by a few per cent). Tolerances: 3 % (|omega|), 1 % (f1),
        // 0.05 on the (shallow) locations; the grid here has step 0.001.
        let v = Vehicle::paper();
        let rhos: Vec<f64> = (0..=2000).map(|k| k as f64 * 0.001).collect();
        let sweep = rho_sweep(&v, LostSet::PAPER_ONE, &rhos).unwrap();
        let ok: Vec<&PeriodicSolution> = sweep.iter().filter_map(|s| s.as_ref().ok()).collect();
        let wmin = ok.iter().min_by(|a, b| a.omega_norm().total_cmp(&b.omega_norm())).unwrap();
        let fmin = ok.iter().min_by(|a, b| a.forces[0].total_cmp(&b.forces[0])).unwrap();
        assert!((wmin.omega_norm() - 19.0).abs() / 19.0 < 0.03, "{}", wmin.omega_norm());
        assert!((wmin.rho.unwrap() - 0.655).abs() < 0.05, "{}", wmin.rho.unwrap());
        assert!((fmin.forces[0] - 2.04).abs() / 2.04 < 0.01, "{}", fmin.forces[0]);
        assert!((fmin.rho.unwrap() - 0.563).abs() < 0.05, "{}", fmin.rho.unwrap());
    }

    #[test]
    fn analytic_jacobian_matches_finite_differences() {
        let v = Vehicle::paper();
        for (l, rho) in [(LostSet::PAPER_ONE, 0.7), (LostSet::PAPER_THREE, 0.0), (lost(&[1]), 1.3)] {
            let case = LossCase::from_lost(l).unwrap();
            let sys = System::new(&v, case, rho);
            let mut x = sys.unknowns_at(2.0);
            x[1] += 0.01;
            x[7] += 3.0;
            let j = sys.jacobian(&x);
            for c in 0..11 {
                let h = 1e-6 * x[c].abs().max(1e-3);
                let mut xp = x;
                let mut xm = x;
                xp[c] += h;
                xm[c] -= h;
                let fd = (sys.residual(&xp).0 - sys.residual(&xm).0) / (2.0 * h);
                for r in 0..11 {
                    assert!(
                        (fd[r] - j[(r, c)]).abs() < 1e-5 * (1.0 + j[(r, c)].abs()),
                        "J[{r},{c}] = {} vs {}",
                        j[(r, c)],
                        fd[r]
                    );
                }
            }
        }
    }

    #[test]
    fn asymmetric_inertia_still_solves() {
        let v = Vehicle { inertia_total: [3.0e-3, 3.4e-3, 5.5e-3], ..Vehicle::paper() };
        for l in [LostSet::PAPER_ONE, lost(&[1]), LostSet::PAPER_THREE, lost(&[1, 2, 3]), lost(&[1, 3])] {
            let s = periodic_solution(&v, l, None).unwrap();
            assert!(omega_dot_norm(&v, &s, RigidBody::Paper) < 1e-9, "{l:?}");
            assert!(s.check(&v).unwrap() < RESIDUAL_TOL);
        }
        // A solution does not satisfy another vehicle's equations.
        let s = periodic_solution(&Vehicle::paper(), LostSet::PAPER_ONE, None).unwrap();
        assert!(s.check(&v).unwrap() > 1e-4);
    }
}
