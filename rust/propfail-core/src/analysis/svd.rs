//! Singular values that always terminate: nalgebra's plain `svd` iterates without bound (and
//! hangs on entries whose squares overflow, or panics on NaN). Here the entries are checked,
//! the matrix is scaled to a largest entry of 1 (singular values scale with it), and the
//! iteration count is capped.

use crate::error::AnalysisError;
use nalgebra::{ComplexField, DMatrix};

/// Iteration cap of the SVD: far above the ~2 n sweeps a well-posed small matrix needs.
const MAX_SVD_ITERATIONS: usize = 10_000;

/// Singular values of `m` (any real or complex matrix), descending order not guaranteed.
pub fn singular_values<T>(what: &str, m: &DMatrix<T>) -> Result<Vec<f64>, AnalysisError>
where
    T: ComplexField<RealField = f64>,
{
    let mut scale = 0.0f64;
    for x in m.iter() {
        let a = x.clone().modulus();
        if !a.is_finite() {
            return Err(AnalysisError::NoSolution(format!("{what}: has a non-finite entry (overflow?)")));
        }
        scale = scale.max(a);
    }
    if scale == 0.0 {
        return Ok(vec![0.0; m.nrows().min(m.ncols())]);
    }
    let unit = m.map(|x| x.unscale(scale));
    let svd = unit
        .try_svd(false, false, f64::EPSILON, MAX_SVD_ITERATIONS)
        .ok_or_else(|| AnalysisError::NotConverged(format!("{what}: the SVD did not converge")))?;
    Ok(svd.singular_values.iter().map(|s| s * scale).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extreme_scales_terminate_and_keep_the_rank() {
        for s in [1e-200, 1.0, 1e110, 1e300] {
            let m = DMatrix::<f64>::from_diagonal_element(3, 3, s);
            let sv = singular_values("m", &m).unwrap();
            assert!(sv.iter().all(|&v| (v / s - 1.0).abs() < 1e-12), "{s}: {sv:?}");
        }
        let nan = DMatrix::from_element(2, 2, f64::NAN);
        assert!(singular_values("m", &nan).is_err());
        assert_eq!(singular_values("m", &DMatrix::<f64>::zeros(2, 3)).unwrap(), vec![0.0, 0.0]);
    }
}
