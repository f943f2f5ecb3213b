//! Core errors to Python exceptions: parameter problems are `ValueError`s naming the field.

use propfail_core::{AnalysisError, ParamError};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::PyErr;

pub fn param(e: ParamError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

pub fn analysis(e: AnalysisError) -> PyErr {
    match e {
        AnalysisError::Param(p) => param(p),
        AnalysisError::NotConverged(s) => PyRuntimeError::new_err(format!("did not converge: {s}")),
        other => PyValueError::new_err(other.to_string()),
    }
}
