//! Python bindings of propfail-core: only conversion, validation of Python-side types, and
//! releasing the GIL around batched work.

use pyo3::prelude::*;

mod analysis;
mod config;
mod control;
mod convert;
mod dynamics;
mod env;
mod errors;
mod vehicle;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ConvergenceError", m.py().get_type::<errors::ConvergenceError>())?;
    m.add("InternalError", m.py().get_type::<errors::InternalError>())?;
    m.add_class::<vehicle::PyVehicle>()?;
    m.add_class::<config::PyEnvConfig>()?;
    m.add_class::<env::PyBatchEnv>()?;
    m.add_class::<control::PyLqrController>()?;
    analysis::register(m)?;
    m.add_function(wrap_pyfunction!(dynamics::derivative, m)?)?;
    m.add_function(wrap_pyfunction!(dynamics::rk4, m)?)?;
    m.add("OBS_DIM", propfail_core::env::OBS_DIM)?;
    let layout: Vec<(&str, usize, usize, &str, &str)> =
        propfail_core::env::obs::LAYOUT.iter().map(|(n, r, u, m)| (*n, r.start, r.end, *u, *m)).collect();
    m.add("OBS_LAYOUT", layout)?;
    m.add("REASONS", propfail_core::env::Reason::ALL.iter().map(|r| r.name()).collect::<Vec<_>>())?;
    Ok(())
}
