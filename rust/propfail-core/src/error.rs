//! One error type for everything a caller can get wrong.

use std::fmt;

/// A rejected parameter or input: which field, and what was wrong with it.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamError {
    /// The offending field, named as in the public API (e.g. `"mass"`, `"lost"`).
    pub field: &'static str,
    /// What was expected and what was given.
    pub message: String,
}

impl ParamError {
    pub fn new(field: &'static str, message: impl Into<String>) -> Self {
        ParamError { field, message: message.into() }
    }
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

impl std::error::Error for ParamError {}

/// Failures of the numerical analysis (periodic solutions, Riccati equations).
#[derive(Clone, Debug, PartialEq)]
pub enum AnalysisError {
    /// The inputs were invalid.
    Param(ParamError),
    /// No solution exists for these inputs (e.g. rho = 2, or a vehicle that cannot hover).
    NoSolution(String),
    /// An iterative solver did not converge.
    NotConverged(String),
    /// The (A, B) pair is not stabilisable, so the Riccati equation has no stabilising solution.
    NotStabilisable(String),
}

impl fmt::Display for AnalysisError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AnalysisError::Param(e) => write!(f, "{e}"),
            AnalysisError::NoSolution(s) => write!(f, "no solution: {s}"),
            AnalysisError::NotConverged(s) => write!(f, "did not converge: {s}"),
            AnalysisError::NotStabilisable(s) => write!(f, "not stabilisable: {s}"),
        }
    }
}

impl std::error::Error for AnalysisError {}

/// `x` as Python's `repr` writes it (`1.0`, `1e-05`, `1e+16`, `nan`, `-inf`): messages about
/// numbers that came from Python read as the numbers the caller passed.
pub fn py_float(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    let sign = if x.is_sign_negative() { "-" } else { "" };
    if x.is_infinite() {
        return format!("{sign}inf");
    }
    // The shortest digits that round-trip (as Python's), d.ddd e exp.
    let e = format!("{:e}", x.abs());
    let (mantissa, exp) = e.split_once('e').expect("LowerExp writes an exponent");
    let digits: String = mantissa.chars().filter(|c| *c != '.').collect();
    let exp: i32 = exp.parse().expect("an integer exponent");
    // Python's repr: exponent notation when the decimal point would sit more than 16 digits
    // right of the first digit or more than 4 left of it.
    let point = exp + 1;
    if !(-4 < point && point <= 16) {
        let rest = &digits[1..];
        let mantissa = if rest.is_empty() { digits[..1].to_string() } else { format!("{}.{rest}", &digits[..1]) };
        let exp_sign = if exp < 0 { '-' } else { '+' };
        return format!("{sign}{mantissa}e{exp_sign}{:02}", exp.abs());
    }
    let n = digits.len() as i32;
    let body = if point <= 0 {
        format!("0.{}{digits}", "0".repeat((-point) as usize))
    } else if point < n {
        format!("{}.{}", &digits[..point as usize], &digits[point as usize..])
    } else {
        format!("{digits}{}.0", "0".repeat((point - n) as usize))
    };
    format!("{sign}{body}")
}

impl From<ParamError> for AnalysisError {
    fn from(e: ParamError) -> Self {
        AnalysisError::Param(e)
    }
}

#[cfg(test)]
mod tests {
    use super::py_float;

    #[test]
    fn floats_read_as_python_writes_them() {
        for (x, s) in [
            (0.0, "0.0"),
            (-0.0, "-0.0"),
            (1.0, "1.0"),
            (-2.5, "-2.5"),
            (0.001, "0.001"),
            (1e-4, "0.0001"),
            (1e-5, "1e-05"),
            (1.5e-7, "1.5e-07"),
            (123456789.0, "123456789.0"),
            (1e15, "1000000000000000.0"),
            (1e16, "1e+16"),
            (1.25e16, "1.25e+16"),
            (1e300, "1e+300"),
            (5e-324, "5e-324"),
            (0.1, "0.1"),
            (1.0 / 3.0, "0.3333333333333333"),
            (f64::NAN, "nan"),
            (f64::NEG_INFINITY, "-inf"),
        ] {
            assert_eq!(py_float(x), s, "{x:e}");
        }
    }
}
