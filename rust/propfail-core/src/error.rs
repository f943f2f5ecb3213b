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

impl From<ParamError> for AnalysisError {
    fn from(e: ParamError) -> Self {
        AnalysisError::Param(e)
    }
}
