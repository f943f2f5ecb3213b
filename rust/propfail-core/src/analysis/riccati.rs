//! Riccati equations and LQR gains on nalgebra, for the inner loop of Section V.
//!
//! - CARE  A^T P + P A - P B R^-1 B^T P + Q = 0: the matrix sign function of the Hamiltonian
//!   H = [[A, -G], [-Q, -A^T]] (G = B R^-1 B^T; Newton iteration with determinant scaling) gives
//!   the stable invariant subspace, P solves [W12; W22 + I] P = -[W11 + I; W21] in least squares
//!   (W = sign(H)), then Newton steps in defect-correction form (Lyapunov equations for the
//!   correction, with the Riccati residual on the right) refine it.
//! - DARE  A^T P A - P - A^T P B (R + B^T P B)^-1 B^T P A + Q = 0: the structure-preserving
//!   doubling algorithm (SDA), refined by Newton-Hewer steps in the same form (Stein equations).
//!
//! Both check stabilisability first (PBH test on the non-stable eigenvalues of A) and return
//! [`AnalysisError::NotStabilisable`] when it fails; both verify at the end that the relative
//! residual is below [`RICCATI_TOL`] and that the closed loop is stable. The Lyapunov/Stein
//! refinement uses the Kronecker form, so it is skipped for n > 30 (the unrefined solution is
//! still verified).

// Negated comparisons are deliberate: they treat NaN as failure.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use crate::analysis::check;
use crate::error::{AnalysisError, ParamError};
use nalgebra::{Complex, DMatrix, Schur};

/// Largest accepted relative residual of a returned Riccati solution.
pub const RICCATI_TOL: f64 = 1e-8;

type M = DMatrix<f64>;

fn param(field: &'static str, msg: impl Into<String>) -> AnalysisError {
    AnalysisError::Param(ParamError::new(field, msg))
}

fn symmetric(field: &'static str, m: &M) -> Result<M, AnalysisError> {
    let asym = (m - m.transpose()).amax();
    if asym > 1e-10 * m.amax().max(f64::MIN_POSITIVE) {
        return Err(param(field, format!("must be symmetric (max |{field} - {field}^T| = {asym:e})")));
    }
    Ok((m + m.transpose()) * 0.5)
}

/// Validates (A, B, Q, R) ([`check::weighted`], Q and R symmetric, R positive definite) and
/// returns symmetrised Q, R.
fn validate(a: &M, b: &M, q: &M, r: &M) -> Result<(M, M), AnalysisError> {
    check::weighted(a, b, q, r)?;
    let q = symmetric("Q", q)?;
    let r = symmetric("R", r)?;
    if r.clone().cholesky().is_none() {
        return Err(param("R", "must be positive definite"));
    }
    Ok((q, r))
}

/// Eigenvalues of a real square matrix (real Schur form, bounded iterations).
pub fn eigenvalues(m: &M) -> Result<Vec<Complex<f64>>, AnalysisError> {
    let s = Schur::try_new(m.clone(), f64::EPSILON, 10_000).ok_or_else(|| {
        AnalysisError::NotConverged("Schur decomposition for the eigenvalues did not converge".into())
    })?;
    Ok(s.complex_eigenvalues().iter().cloned().collect())
}

/// PBH test: every eigenvalue of A that is not stable (Re >= -delta, or |z| >= 1 - delta for
/// `discrete`) must satisfy rank [A - lambda I, B] = n (smallest singular value above
/// `rel_tol` times the largest). Returns the first offending eigenvalue, if any.
fn pbh_failure(a: &M, b: &M, discrete: bool, rel_tol: f64) -> Result<Option<Complex<f64>>, AnalysisError> {
    let n = a.nrows();
    let m = b.ncols();
    let scale = a.norm().max(1.0);
    for lam in eigenvalues(a)? {
        let unstable = if discrete { lam.norm() >= 1.0 - 1e-10 } else { lam.re >= -1e-10 * scale };
        if !unstable {
            continue;
        }
        let mut c = DMatrix::<Complex<f64>>::zeros(n, n + m);
        for i in 0..n {
            for j in 0..n {
                c[(i, j)] = Complex::new(a[(i, j)], 0.0);
            }
            c[(i, i)] -= lam;
            for j in 0..m {
                c[(i, n + j)] = Complex::new(b[(i, j)], 0.0);
            }
        }
        let sv = super::svd::singular_values("[A - lambda I, B]", &c)?;
        let smax = sv.iter().cloned().fold(0.0, f64::max);
        let smin = sv.iter().cloned().fold(f64::INFINITY, f64::min);
        if smin <= rel_tol * smax.max(f64::MIN_POSITIVE) {
            return Ok(Some(lam));
        }
    }
    Ok(None)
}

/// Whether (A, B) is stabilisable (PBH test with relative tolerance 1e-9); `discrete` selects
/// the unit disc instead of the left half plane.
pub fn is_stabilisable(a: &M, b: &M, discrete: bool) -> Result<bool, AnalysisError> {
    check::pair(a, b)?;
    Ok(pbh_failure(a, b, discrete, 1e-9)?.is_none())
}

fn not_stabilisable(lam: Complex<f64>, discrete: bool) -> AnalysisError {
    AnalysisError::NotStabilisable(format!(
        "the mode at eigenvalue {:.6}{:+.6}i of A is {} and not controllable from B (PBH rank test)",
        lam.re,
        lam.im,
        if discrete { "outside the open unit disc" } else { "not in the open left half plane" }
    ))
}

/// Solves A^T X + X A + C = 0 (Kronecker form; n <= 30).
fn lyapunov(a: &M, c: &M) -> Option<M> {
    let n = a.nrows();
    let at = a.transpose();
    let mut k = DMatrix::zeros(n * n, n * n);
    // vec(A^T X) = (I kron A^T) vec X, vec(X A) = (A^T kron I) vec X (column-major vec).
    for j in 0..n {
        for i in 0..n {
            let row = j * n + i;
            for l in 0..n {
                k[(row, j * n + l)] += at[(i, l)];
                k[(row, l * n + i)] += a[(l, j)];
            }
        }
    }
    let rhs = DMatrix::from_iterator(n * n, 1, c.iter().map(|v| -v));
    let x = k.lu().solve(&rhs)?;
    let x = DMatrix::from_iterator(n, n, x.iter().cloned());
    Some((&x + x.transpose()) * 0.5)
}

/// Solves A^T X A - X + C = 0 (Kronecker form; n <= 30).
fn stein(a: &M, c: &M) -> Option<M> {
    let n = a.nrows();
    let at = a.transpose();
    let mut k = DMatrix::zeros(n * n, n * n);
    // vec(A^T X A) = (A^T kron A^T) vec X.
    for j in 0..n {
        for i in 0..n {
            let row = j * n + i;
            for l in 0..n {
                for s in 0..n {
                    k[(row, l * n + s)] += a[(l, j)] * at[(i, s)];
                }
            }
            k[(row, row)] -= 1.0;
        }
    }
    let rhs = DMatrix::from_iterator(n * n, 1, c.iter().map(|v| -v));
    let x = k.lu().solve(&rhs)?;
    let x = DMatrix::from_iterator(n, n, x.iter().cloned());
    Some((&x + x.transpose()) * 0.5)
}

fn r_inv_bt(b: &M, r: &M) -> M {
    r.clone().cholesky().expect("R validated positive definite").solve(&b.transpose())
}

/// Relative residual of the CARE: |A^T P + P A - P G P + Q|_F over the sum of the terms' norms.
pub fn care_residual(a: &M, b: &M, q: &M, r: &M, p: &M) -> f64 {
    let g = b * r_inv_bt(b, r);
    let t1 = a.transpose() * p;
    let t2 = p * a;
    let t3 = p * &g * p;
    let res = &t1 + &t2 - &t3 + q;
    res.norm() / (t1.norm() + t2.norm() + t3.norm() + q.norm()).max(f64::MIN_POSITIVE)
}

/// The relative residual of the CARE ([`care_residual`]) or, `discrete`, the DARE
/// ([`dare_residual`]) at `p`: the inputs checked as the solvers check them, R positive definite
/// (Q as given), and a residual that overflows is an error.
pub fn riccati_residual(a: &M, b: &M, q: &M, r: &M, p: &M, discrete: bool) -> Result<f64, AnalysisError> {
    let (n, _) = check::weighted(a, b, q, r)?;
    check::sized("P", p, n, n)?;
    if r.clone().cholesky().is_none() {
        return Err(param("R", "must be positive definite"));
    }
    let res = if discrete { dare_residual(a, b, q, r, p) } else { care_residual(a, b, q, r, p) };
    if !res.is_finite() {
        return Err(param("P", "the residual overflows for matrices of this scale (scale A, B, Q, R, P down)"));
    }
    Ok(res)
}

/// Relative residual of the DARE: |A^T P A - P - A^T P B (R + B^T P B)^-1 B^T P A + Q|_F over the
/// sum of the terms' norms.
pub fn dare_residual(a: &M, b: &M, q: &M, r: &M, p: &M) -> f64 {
    let s = r + b.transpose() * p * b;
    let bpa = b.transpose() * p * a;
    let Some(x) = s.lu().solve(&bpa) else { return f64::INFINITY };
    let t1 = a.transpose() * p * a;
    let t3 = bpa.transpose() * x;
    let res = &t1 - p - &t3 + q;
    res.norm() / (t1.norm() + p.norm() + t3.norm() + q.norm()).max(f64::MIN_POSITIVE)
}

fn max_real(m: &M) -> Result<f64, AnalysisError> {
    Ok(eigenvalues(m)?.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max))
}

fn spectral_radius(m: &M) -> Result<f64, AnalysisError> {
    Ok(eigenvalues(m)?.iter().map(|z| z.norm()).fold(0.0, f64::max))
}

/// Matrix sign function by the scaled Newton iteration.
fn matrix_sign(h: &M) -> Option<M> {
    let n2 = h.nrows();
    let mut z = h.clone();
    let mut scale = true;
    for _ in 0..100 {
        let lu = z.clone().lu();
        let zinv = lu.try_inverse()?;
        let c = if scale {
            let lu = z.clone().lu();
            let u = lu.u();
            let logdet: f64 = (0..n2).map(|i| u[(i, i)].abs().ln()).sum();
            let c = (logdet / n2 as f64).exp();
            if c.is_finite() && c > 0.0 {
                c
            } else {
                1.0
            }
        } else {
            1.0
        };
        let zn = (&z / c + zinv * c) * 0.5;
        if zn.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let change = (&zn - &z).norm() / zn.norm();
        z = zn;
        if change < 1e-2 {
            scale = false;
        }
        if change < 1e-14 {
            break;
        }
    }
    // sign(H)^2 = I.
    let err = (&z * &z - DMatrix::identity(n2, n2)).norm() / (n2 as f64);
    (err < 1e-6).then_some(z)
}

/// Newton refinement in defect-correction form, shared by the CARE and DARE: `step(P)` gives the
/// correction dP (None: stop), which is kept only while the relative residual keeps falling.
fn newton_refine(
    mut p: M,
    mut res: f64,
    step: impl Fn(&M) -> Result<Option<M>, AnalysisError>,
    residual: impl Fn(&M) -> f64,
) -> Result<(M, f64), AnalysisError> {
    for _ in 0..10 {
        let Some(dp) = step(&p)? else { break };
        let pn = &p + &dp;
        let rn = residual(&pn);
        if !(rn < res) {
            break;
        }
        let change = dp.norm() / pn.norm().max(f64::MIN_POSITIVE);
        p = pn;
        res = rn;
        if change < 1e-16 {
            break;
        }
    }
    Ok((p, res))
}

/// Stabilising solution P of the continuous-time algebraic Riccati equation
/// A^T P + P A - P B R^-1 B^T P + Q = 0 (as `scipy.linalg.solve_continuous_are`).
pub fn solve_care(a: &M, b: &M, q: &M, r: &M) -> Result<M, AnalysisError> {
    let (q, r) = validate(a, b, q, r)?;
    if let Some(lam) = pbh_failure(a, b, false, 1e-9)? {
        return Err(not_stabilisable(lam, false));
    }
    let fail = |why: String| -> AnalysisError {
        match pbh_failure(a, b, false, 1e-6) {
            Ok(Some(lam)) => not_stabilisable(lam, false),
            _ => AnalysisError::NoSolution(format!(
                "no stabilising CARE solution: {why} (the Hamiltonian has eigenvalues on the imaginary axis, e.g. a mode on the axis unobserved by Q)"
            )),
        }
    };
    let n = a.nrows();
    let g = b * r_inv_bt(b, &r);
    let mut h = DMatrix::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((0, n), (n, n)).copy_from(&(-&g));
    h.view_mut((n, 0), (n, n)).copy_from(&(-&q));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let w = matrix_sign(&h)
        .ok_or_else(|| fail("the sign-function iteration met a singular matrix or did not converge".into()))?;
    let id = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&w.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n)).copy_from(&(w.view((n, n), (n, n)) + &id));
    let mut rhs = DMatrix::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n)).copy_from(&(-(w.view((0, 0), (n, n)) + &id)));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-w.view((n, 0), (n, n))));
    let qr = lhs.qr();
    let rr = qr.r();
    let diag: Vec<f64> = (0..n).map(|i| rr[(i, i)].abs()).collect();
    let dmax = diag.iter().cloned().fold(0.0, f64::max);
    let dmin = diag.iter().cloned().fold(f64::INFINITY, f64::min);
    if !(dmin > 1e-13 * dmax) {
        return Err(fail("the stable invariant subspace is not a graph [I; P]".into()));
    }
    let p0 = rr
        .solve_upper_triangular(&(qr.q().transpose() * rhs))
        .ok_or_else(|| fail("singular triangular factor".into()))?;
    let mut p = (&p0 + p0.transpose()) * 0.5;
    let mut res = care_residual(a, b, &q, &r, &p);
    // Newton refinement in defect-correction form: (A - G P)^T dP + dP (A - G P) = -Ric(P).
    if n <= 30 {
        let step = |p: &M| -> Result<Option<M>, AnalysisError> {
            let ak = a - b * (r_inv_bt(b, &r) * p);
            if max_real(&ak)? >= 0.0 {
                return Ok(None);
            }
            let ric = a.transpose() * p + p * a - p * &g * p + &q;
            Ok(lyapunov(&ak, &ric))
        };
        (p, res) = newton_refine(p, res, step, |p| care_residual(a, b, &q, &r, p))?;
    }
    if !(res <= RICCATI_TOL) {
        return Err(AnalysisError::NotConverged(format!("CARE relative residual {res:e} > {RICCATI_TOL:e}")));
    }
    let k = r_inv_bt(b, &r) * &p;
    if max_real(&(a - b * k))? >= 0.0 {
        return Err(fail("the solution found is not stabilising".into()));
    }
    Ok(p)
}

/// Stabilising solution P of the discrete-time algebraic Riccati equation
/// A^T P A - P - A^T P B (R + B^T P B)^-1 B^T P A + Q = 0 (as `scipy.linalg.solve_discrete_are`).
pub fn solve_dare(a: &M, b: &M, q: &M, r: &M) -> Result<M, AnalysisError> {
    let (q, r) = validate(a, b, q, r)?;
    if let Some(lam) = pbh_failure(a, b, true, 1e-9)? {
        return Err(not_stabilisable(lam, true));
    }
    let fail = |why: String| -> AnalysisError {
        match pbh_failure(a, b, true, 1e-6) {
            Ok(Some(lam)) => not_stabilisable(lam, true),
            _ => AnalysisError::NoSolution(format!(
                "no stabilising DARE solution: {why} (the symplectic pencil has eigenvalues on the unit circle, e.g. a mode on it unobserved by Q)"
            )),
        }
    };
    let n = a.nrows();
    let id = DMatrix::<f64>::identity(n, n);
    // SDA: A_k, G_k, H_k with H_k -> P.
    let mut ak = a.clone();
    let mut gk = b * r_inv_bt(b, &r);
    let mut hk = q.clone();
    let mut converged = false;
    for _ in 0..80 {
        let w = &id + &gk * &hk;
        let lu = w.lu();
        let (Some(x), Some(y)) = (lu.solve(&ak), lu.solve(&gk)) else {
            return Err(fail("I + G_k H_k became singular in the doubling iteration".into()));
        };
        let an = &ak * &x;
        let gn = &gk + &ak * &y * ak.transpose();
        let hn = &hk + ak.transpose() * &hk * &x;
        if an.iter().chain(gn.iter()).chain(hn.iter()).any(|v| !v.is_finite()) {
            return Err(fail("the doubling iteration diverged".into()));
        }
        let change = (&hn - &hk).norm() / hn.norm().max(f64::MIN_POSITIVE);
        ak = an;
        gk = (&gn + gn.transpose()) * 0.5;
        hk = (&hn + hn.transpose()) * 0.5;
        if change < 1e-15 || ak.norm() < 1e-300 {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(fail("the doubling iteration did not converge".into()));
    }
    let mut p = hk;
    let mut res = dare_residual(a, b, &q, &r, &p);
    let gain = |p: &M| -> Option<M> { (&r + b.transpose() * p * b).lu().solve(&(b.transpose() * p * a)) };
    // Newton-Hewer refinement in defect-correction form: A_cl^T dP A_cl - dP = -Ric(P).
    if n <= 30 {
        let step = |p: &M| -> Result<Option<M>, AnalysisError> {
            let Some(k) = gain(p) else { return Ok(None) };
            let acl = a - b * &k;
            if spectral_radius(&acl)? >= 1.0 {
                return Ok(None);
            }
            let bpa = b.transpose() * p * a;
            let ric = a.transpose() * p * a - p - bpa.transpose() * &k + &q;
            let ric = (&ric + ric.transpose()) * 0.5;
            Ok(stein(&acl, &ric))
        };
        (p, res) = newton_refine(p, res, step, |p| dare_residual(a, b, &q, &r, p))?;
    }
    if !(res <= RICCATI_TOL) {
        return Err(AnalysisError::NotConverged(format!("DARE relative residual {res:e} > {RICCATI_TOL:e}")));
    }
    let k = gain(&p).ok_or_else(|| fail("R + B^T P B is singular".into()))?;
    if spectral_radius(&(a - b * k))? >= 1.0 {
        return Err(fail("the solution found is not stabilising".into()));
    }
    Ok(p)
}

/// Zero-order-hold discretisation at sample time `dt` (s): [[A_d, B_d], [0, I]] =
/// expm([[A, B], [0, 0]] dt).
pub fn discretize_zoh(a: &M, b: &M, dt: f64) -> Result<(M, M), AnalysisError> {
    let (n, m) = check::pair(a, b)?;
    check::sample_time(dt)?;
    let mut big = DMatrix::zeros(n + m, n + m);
    big.view_mut((0, 0), (n, n)).copy_from(&(a * dt));
    big.view_mut((0, n), (n, m)).copy_from(&(b * dt));
    // Scaling and squaring takes log2 |M| squarings: bound |M| so the work (and the result's
    // magnitude) stays bounded instead of overflowing or running away.
    let size = big.norm();
    if !(size.is_finite() && size <= 1e6) {
        return Err(param("dt", format!("too long for this (A, B): |[A B]| dt = {size:e} > 1e6")));
    }
    let e = big.exp();
    if e.iter().any(|v| !v.is_finite()) {
        return Err(param(
            "dt",
            format!("too long for this A: the matrix exponential overflows (|[A B]| dt = {size:e})"),
        ));
    }
    Ok((e.view((0, 0), (n, n)).into_owned(), e.view((0, n), (n, m)).into_owned()))
}

/// An LQR design: gain, Riccati solution and closed-loop eigenvalues.
#[derive(Clone, Debug, PartialEq)]
pub struct Lqr {
    /// Gain K (m x n): u = -K x.
    pub k: M,
    /// Riccati solution P (n x n).
    pub p: M,
    /// Eigenvalues of A - B K (of A_d - B_d K when discrete).
    pub closed_loop_eigenvalues: Vec<Complex<f64>>,
    /// Sample time of a discrete design (s); `None` for continuous.
    pub dt: Option<f64>,
}

/// LQR gain for continuous (A, B) and weights (Q, R): with `dt = None`, the continuous design
/// K = R^-1 B^T P (CARE); with `dt = Some(h)`, (A, B) is discretised by zero-order hold at h and
/// K = (R + B_d^T P B_d)^-1 B_d^T P A_d (DARE) with the same Q and R per step (scaling Q and R
/// together by h would not change K).
pub fn lqr(a: &M, b: &M, q: &M, r: &M, dt: Option<f64>) -> Result<Lqr, AnalysisError> {
    // The problem before the sample time, whichever design follows.
    check::weighted(a, b, q, r)?;
    if let Some(h) = dt {
        check::sample_time(h)?;
    }
    match dt {
        None => {
            let p = solve_care(a, b, q, r)?;
            let (_, r) = validate(a, b, q, r)?;
            let k = r_inv_bt(b, &r) * &p;
            let cl = eigenvalues(&(a - b * &k))?;
            Ok(Lqr { k, p, closed_loop_eigenvalues: cl, dt: None })
        }
        Some(h) => {
            let (ad, bd) = discretize_zoh(a, b, h)?;
            let p = solve_dare(&ad, &bd, q, r)?;
            let (_, r) = validate(&ad, &bd, q, r)?;
            let k = (&r + bd.transpose() * &p * &bd)
                .lu()
                .solve(&(bd.transpose() * &p * &ad))
                .ok_or_else(|| AnalysisError::NoSolution("R + B^T P B is singular".into()))?;
            let cl = eigenvalues(&(&ad - &bd * &k))?;
            Ok(Lqr { k, p, closed_loop_eigenvalues: cl, dt: Some(h) })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::{extended_model, periodic_solution, presets, reduced_attitude_model};
    use crate::failure::LostSet;
    use crate::vehicle::Vehicle;
    use rand::{RngExt, SeedableRng};

    fn paper_ext(lost: LostSet) -> (M, M, M, M) {
        let v = Vehicle::paper();
        let s = periodic_solution(&v, lost, None).unwrap();
        let (a, b) = reduced_attitude_model(&v, &s).unwrap();
        let (ae, be) = extended_model(&a, &b, v.sigma_mot).unwrap();
        let (q, r) = presets::paper_costs(lost).unwrap();
        (ae, be, q, r)
    }

    #[test]
    fn care_and_dare_on_paper_systems() {
        for lost in [LostSet::PAPER_ONE, LostSet::PAPER_TWO, LostSet::PAPER_THREE] {
            let (a, b, q, r) = paper_ext(lost);
            let p = solve_care(&a, &b, &q, &r).unwrap();
            assert!(care_residual(&a, &b, &q, &r, &p) < 1e-12, "{lost:?}: {}", care_residual(&a, &b, &q, &r, &p));
            let d = lqr(&a, &b, &q, &r, None).unwrap();
            assert!(d.closed_loop_eigenvalues.iter().all(|z| z.re < 0.0));
            let (ad, bd) = discretize_zoh(&a, &b, 1e-3).unwrap();
            let pd = solve_dare(&ad, &bd, &q, &r).unwrap();
            assert!(dare_residual(&ad, &bd, &q, &r, &pd) < 1e-10, "{lost:?}: {}", dare_residual(&ad, &bd, &q, &r, &pd));
            let dd = lqr(&a, &b, &q, &r, Some(1e-3)).unwrap();
            assert!(dd.closed_loop_eigenvalues.iter().all(|z| z.norm() < 1.0));
            // At 1 kHz the discrete gain is close to the continuous one (docs/conventions.md: a few per cent).
            let rel = (&dd.k - &d.k).norm() / d.k.norm();
            assert!(rel < 0.1, "{lost:?}: {rel}");
        }
    }

    #[test]
    fn zero_motor_cost_is_still_detectable() {
        // The motor states have zero cost, but they drive the attitude states that are weighted:
        // (Q^1/2, A_e) is observable, so the CARE has a positive definite stabilising solution.
        for lost in [LostSet::PAPER_ONE, LostSet::PAPER_TWO, LostSet::PAPER_THREE] {
            let (a, _, q, _) = paper_ext(lost);
            let qh = q.map(|v| v.sqrt());
            let obs = crate::analysis::controllability_rank(&a.transpose(), &qh.transpose(), None).unwrap();
            assert_eq!(obs, a.nrows(), "{lost:?}");
            let (a, b, q, r) = paper_ext(lost);
            let p = solve_care(&a, &b, &q, &r).unwrap();
            assert!(p.clone().symmetric_eigenvalues().iter().all(|&e| e > 0.0));
        }
    }

    #[test]
    fn scalar_care_closed_form() {
        // a p + p a - p^2 b^2 / r + q = 0 -> p = r (a + sqrt(a^2 + b^2 q / r)) / b^2.
        let (a, b, q, r) = (0.7, 2.0, 3.0, 0.5);
        let p = solve_care(
            &M::from_element(1, 1, a),
            &M::from_element(1, 1, b),
            &M::from_element(1, 1, q),
            &M::from_element(1, 1, r),
        )
        .unwrap();
        let exact = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
        assert!((p[(0, 0)] - exact).abs() < 1e-13 * exact);
    }

    #[test]
    fn unstabilisable_pair_is_an_error() {
        let a = M::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        let b = M::from_column_slice(2, 1, &[0.0, 1.0]);
        let q = M::identity(2, 2);
        let r = M::identity(1, 1);
        assert!(matches!(solve_care(&a, &b, &q, &r), Err(AnalysisError::NotStabilisable(_))));
        let ad = M::from_row_slice(2, 2, &[1.5, 0.0, 0.0, 0.5]);
        assert!(matches!(solve_dare(&ad, &b, &q, &r), Err(AnalysisError::NotStabilisable(_))));
        assert!(!is_stabilisable(&a, &b, false).unwrap());
        // An uncontrollable but stable mode is fine.
        let a2 = M::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, 1.0]);
        assert!(solve_care(&a2, &b, &q, &r).is_ok());
        // Marginal uncontrollable mode (pure integrator) is not stabilisable either.
        let a3 = M::from_row_slice(2, 2, &[0.0, 0.0, 0.0, 1.0]);
        assert!(matches!(solve_care(&a3, &b, &q, &r), Err(AnalysisError::NotStabilisable(_))));
    }

    #[test]
    fn undetectable_marginal_mode_has_no_stabilising_solution() {
        // A = 0 (integrator), B = 1, Q = 0: P = 0 solves the CARE but A - B K = 0 is not stable.
        let z = M::zeros(1, 1);
        let one = M::identity(1, 1);
        assert!(matches!(solve_care(&z, &one, &z, &one), Err(AnalysisError::NoSolution(_))));
    }

    #[test]
    fn bad_inputs_name_the_argument() {
        let a = M::identity(2, 2);
        let b = M::from_element(2, 1, 1.0);
        let q = M::identity(2, 2);
        let r = M::identity(1, 1);
        let field = |e: AnalysisError| match e {
            AnalysisError::Param(p) => p.field,
            other => panic!("{other:?}"),
        };
        assert_eq!(field(solve_care(&M::zeros(2, 3), &b, &q, &r).unwrap_err()), "A");
        assert_eq!(field(solve_care(&a, &M::zeros(3, 1), &q, &r).unwrap_err()), "B");
        assert_eq!(field(solve_care(&a, &b, &M::identity(3, 3), &r).unwrap_err()), "Q");
        assert_eq!(field(solve_care(&a, &b, &q, &M::identity(2, 2)).unwrap_err()), "R");
        assert_eq!(field(solve_care(&a, &b, &q, &(-&r)).unwrap_err()), "R");
        let mut qn = q.clone();
        qn[(0, 1)] = f64::NAN;
        assert_eq!(field(solve_dare(&a, &b, &qn, &r).unwrap_err()), "Q");
        let mut qa = q.clone();
        qa[(0, 1)] = 1.0;
        assert_eq!(field(solve_care(&a, &b, &qa, &r).unwrap_err()), "Q");
        assert_eq!(field(discretize_zoh(&a, &b, 0.0).unwrap_err()), "dt");
    }

    #[test]
    fn zoh_matches_closed_form() {
        // Double integrator: A_d = [[1, h], [0, 1]], B_d = [h^2 / 2, h].
        let a = M::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = M::from_column_slice(2, 1, &[0.0, 1.0]);
        let h = 0.01;
        let (ad, bd) = discretize_zoh(&a, &b, h).unwrap();
        assert!((ad - M::from_row_slice(2, 2, &[1.0, h, 0.0, 1.0])).amax() < 1e-15);
        assert!((bd - M::from_column_slice(2, 1, &[h * h / 2.0, h])).amax() < 1e-15);
    }

    #[test]
    fn random_stabilisable_systems() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        for trial in 0..60 {
            let n = 1 + trial % 7;
            let m = 1 + trial % 3;
            let a = M::from_fn(n, n, |_, _| rng.random_range(-2.0..2.0));
            let b = M::from_fn(n, m, |_, _| rng.random_range(-1.0..1.0));
            let l = M::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
            let q = &l * l.transpose() + M::identity(n, n) * 0.1;
            let lr = M::from_fn(m, m, |_, _| rng.random_range(-1.0..1.0));
            let r = &lr * lr.transpose() + M::identity(m, m);
            let p = solve_care(&a, &b, &q, &r).unwrap();
            assert!(care_residual(&a, &b, &q, &r, &p) < 1e-12);
            let ad = &a * 0.5;
            let pd = solve_dare(&ad, &b, &q, &r).unwrap();
            assert!(dare_residual(&ad, &b, &q, &r, &pd) < 1e-12);
        }
    }
}
