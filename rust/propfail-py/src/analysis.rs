//! Bindings of `propfail_core::analysis` (filled in by the analysis work).
use pyo3::prelude::*;

pub fn register(_m: &Bound<'_, PyModule>) -> PyResult<()> {
    Ok(())
}
