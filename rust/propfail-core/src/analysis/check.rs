//! The argument checks of the analysis, one place for the Rust API and the Python bindings
//! (`propfail.analysis`): which matrix is wrong, in the order the arguments come, with the
//! messages the Python functions have always given. The bindings only turn Python objects into
//! matrices and numbers; every check on their values is here.

use crate::error::{py_float, AnalysisError, ParamError};
use nalgebra::DMatrix;

type M = DMatrix<f64>;

fn param(field: &'static str, msg: impl Into<String>) -> AnalysisError {
    AnalysisError::Param(ParamError::new(field, msg))
}

fn shape(m: &M) -> String {
    format!("({}, {})", m.nrows(), m.ncols())
}

/// Every entry of `m` finite.
pub fn finite(field: &'static str, m: &M) -> Result<(), AnalysisError> {
    if m.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(param(field, "contains NaN or infinity"))
    }
}

/// The state matrix A: finite, square (n, n) with n >= 1. Returns n.
pub fn state_matrix(a: &M) -> Result<usize, AnalysisError> {
    finite("A", a)?;
    let n = a.nrows();
    if n == 0 || a.ncols() != n {
        return Err(param("A", format!("expected a square (n, n) array, got shape {}", shape(a))));
    }
    Ok(n)
}

/// The input matrix B of an n-state A: finite, (n, m) with m >= 1. Returns m.
pub fn input_matrix(n: usize, b: &M) -> Result<usize, AnalysisError> {
    finite("B", b)?;
    if b.nrows() != n || b.ncols() == 0 {
        return Err(param("B", format!("expected shape ({n}, m) to match A ({n}, {n}), got {}", shape(b))));
    }
    Ok(b.ncols())
}

/// A matrix of shape (rows, cols), finite.
pub fn sized(field: &'static str, m: &M, rows: usize, cols: usize) -> Result<(), AnalysisError> {
    if m.nrows() != rows || m.ncols() != cols {
        return Err(param(field, format!("expected shape ({rows}, {cols}), got {}", shape(m))));
    }
    finite(field, m)
}

/// A system (A, B): [`state_matrix`], [`input_matrix`]. Returns (n, m).
pub fn pair(a: &M, b: &M) -> Result<(usize, usize), AnalysisError> {
    let n = state_matrix(a)?;
    Ok((n, input_matrix(n, b)?))
}

/// A linear-quadratic problem (A, B, Q, R): [`pair`], Q (n, n) and R (m, m), all finite.
/// Returns (n, m).
pub fn weighted(a: &M, b: &M, q: &M, r: &M) -> Result<(usize, usize), AnalysisError> {
    let (n, m) = pair(a, b)?;
    sized("Q", q, n, n)?;
    sized("R", r, m, m)?;
    Ok((n, m))
}

/// A sample time `dt` (s): finite and > 0.
pub fn sample_time(dt: f64) -> Result<f64, AnalysisError> {
    if dt.is_finite() && dt > 0.0 {
        Ok(dt)
    } else {
        Err(param("dt", format!("must be finite and > 0 s, got {}", py_float(dt))))
    }
}

/// The motor time constant of the extended system (s): finite and > 0, and 1 / sigma_mot
/// finite (a subnormal one would put an infinity into A_e).
pub fn motor_time_constant(sigma_mot: f64) -> Result<f64, AnalysisError> {
    if sigma_mot.is_finite() && sigma_mot > 0.0 && (1.0 / sigma_mot).is_finite() {
        Ok(sigma_mot)
    } else {
        Err(param(
            "sigma_mot",
            format!("must be finite and > 0 s (with a finite 1 / sigma_mot), got {}", py_float(sigma_mot)),
        ))
    }
}

/// A finite number.
pub fn finite_number(field: &'static str, v: f64) -> Result<f64, AnalysisError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(param(field, format!("must be finite, got {}", py_float(v))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(e: AnalysisError) -> String {
        e.to_string()
    }

    #[test]
    fn messages_name_the_matrix_and_the_shapes() {
        let a = M::identity(2, 2);
        assert_eq!(
            message(pair(&M::zeros(2, 3), &a).unwrap_err()),
            "A: expected a square (n, n) array, got shape (2, 3)"
        );
        assert_eq!(
            message(pair(&a, &M::zeros(3, 1)).unwrap_err()),
            "B: expected shape (2, m) to match A (2, 2), got (3, 1)"
        );
        let b = M::zeros(2, 1);
        assert_eq!(message(weighted(&a, &b, &M::zeros(1, 1), &a).unwrap_err()), "Q: expected shape (2, 2), got (1, 1)");
        let mut q = a.clone();
        q[(0, 1)] = f64::NAN;
        assert_eq!(message(weighted(&a, &b, &q, &M::zeros(1, 1)).unwrap_err()), "Q: contains NaN or infinity");
        assert_eq!(message(sample_time(-1.0).unwrap_err()), "dt: must be finite and > 0 s, got -1.0");
        assert_eq!(
            message(motor_time_constant(1e-320).unwrap_err()),
            "sigma_mot: must be finite and > 0 s (with a finite 1 / sigma_mot), got 1e-320"
        );
        assert_eq!(message(finite_number("r_bar", f64::INFINITY).unwrap_err()), "r_bar: must be finite, got inf");
    }
}
