//! Core errors to Python exceptions: parameter problems are `ValueError`s naming the field; a
//! numerical method that misses its tolerance is a `ConvergenceError` (a `ValueError`); a Rust
//! panic, which validation should make impossible, is caught here and becomes an
//! `InternalError` instead of pyo3's `PanicException` (which `except Exception` misses).

use propfail_core::{AnalysisError, ParamError};
use pyo3::exceptions::{PyMemoryError, PyRuntimeError, PyValueError};
use pyo3::{create_exception, PyErr, PyResult};
use std::panic::{catch_unwind, AssertUnwindSafe};

create_exception!(
    _core,
    ConvergenceError,
    PyValueError,
    "A numerical method (Newton, Riccati, Schur, SVD) did not reach its tolerance for these inputs."
);
create_exception!(
    _core,
    InternalError,
    PyRuntimeError,
    "A bug in propfail: a Rust panic caught at the binding boundary (please report it with the inputs)."
);

/// A parameter problem is a `ValueError` naming the field; a request beyond the memory cap,
/// or an allocation that failed, a `MemoryError` (nothing was changed).
pub fn param(e: ParamError) -> PyErr {
    if e.is_out_of_memory() {
        PyMemoryError::new_err(e.to_string())
    } else {
        PyValueError::new_err(e.to_string())
    }
}

pub fn analysis(e: AnalysisError) -> PyErr {
    match e {
        AnalysisError::Param(p) => param(p),
        AnalysisError::NotConverged(s) => ConvergenceError::new_err(format!("did not converge: {s}")),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// Runs `f`, turning a panic into `InternalError` with the panic's message.
pub fn guard<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|payload| {
        let msg = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        Err(InternalError::new_err(format!("internal error in propfail-core: {msg}")))
    })
}
