//! Strict conversion of Python arguments, one place for all of them: numbers where numbers are
//! meant (Python and numpy scalars, never bools, strings or complex numbers), integers where
//! integers are meant, no string coercion. `TypeError` for a wrong type, `ValueError` for a
//! wrong value, each naming the argument.

use crate::errors;
use propfail_core::env::Named;
use propfail_core::LostSet;
use pyo3::exceptions::{PyOverflowError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyComplex, PyString};

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into())
}

fn is_bool(obj: &Bound<'_, PyAny>) -> bool {
    // numpy's bool scalar is not a Python bool but converts to one silently.
    obj.is_instance_of::<PyBool>() || matches!(type_name(obj).as_str(), "bool" | "bool_")
}

fn is_text_or_complex(obj: &Bound<'_, PyAny>) -> bool {
    obj.is_instance_of::<PyString>()
        || obj.is_instance_of::<PyComplex>()
        || obj.is_instance_of::<pyo3::types::PyBytes>()
        || type_name(obj).starts_with("complex")
}

/// Whether `obj` is a str (or bytes).
pub fn is_text(obj: &Bound<'_, PyAny>) -> bool {
    obj.is_instance_of::<PyString>() || obj.is_instance_of::<pyo3::types::PyBytes>()
}

/// A real number (f64).
pub fn number(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    if is_bool(obj) || is_text_or_complex(obj) {
        return Err(PyTypeError::new_err(format!("{name}: expected a real number, got {}", type_name(obj))));
    }
    obj.extract::<f64>()
        .map_err(|_| PyTypeError::new_err(format!("{name}: expected a real number, got {}", type_name(obj))))
}

/// An integer (Python or numpy), as i64.
pub fn integer(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<i64> {
    if is_bool(obj) || is_text_or_complex(obj) {
        return Err(PyTypeError::new_err(format!("{name}: expected an integer, got {}", type_name(obj))));
    }
    obj.extract::<i64>().map_err(|e| {
        if e.is_instance_of::<PyOverflowError>(obj.py()) {
            PyValueError::new_err(format!("{name}: integer out of range [{}, {}], got {obj}", i64::MIN, i64::MAX))
        } else {
            PyTypeError::new_err(format!("{name}: expected an integer, got {}", type_name(obj)))
        }
    })
}

/// A non-negative integer below `max` (inclusive).
pub fn count(name: &str, obj: &Bound<'_, PyAny>, min: u64, max: u64) -> PyResult<u64> {
    let v = integer(name, obj).or_else(|e| {
        // Beyond i64 but an integer: report the allowed range below.
        if e.is_instance_of::<PyValueError>(obj.py()) {
            Ok(i64::MAX)
        } else {
            Err(e)
        }
    })?;
    if v >= 0 && (min..=max).contains(&(v as u64)) && obj.extract::<u64>().is_ok() {
        return Ok(v as u64);
    }
    Err(PyValueError::new_err(format!("{name}: must be an integer in {min}..={max}, got {obj}")))
}

/// A bool (Python or numpy); numbers and strings are not taken for truth values.
pub fn flag(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<bool> {
    if is_bool(obj) {
        return obj.extract::<bool>().or_else(|_| obj.is_truthy());
    }
    Err(PyTypeError::new_err(format!("{name}: expected a bool, got {}", type_name(obj))))
}

/// A str.
pub fn text(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<String> {
    obj.cast::<PyString>()
        .map(|s| s.to_string())
        .map_err(|_| PyTypeError::new_err(format!("{name}: expected a str, got {}", type_name(obj))))
}

/// A name-valued keyword (`start`, `ground`, `rigid_body`).
pub fn named<T: Named>(obj: &Bound<'_, PyAny>) -> PyResult<T> {
    T::from_name(&text(T::FIELD, obj)?).map_err(errors::param)
}

/// The items of a sequence (not a str, not a scalar).
fn items<'py>(name: &str, obj: &Bound<'py, PyAny>, what: &str) -> PyResult<Vec<Bound<'py, PyAny>>> {
    if is_text_or_complex(obj) || obj.is_instance_of::<pyo3::types::PyDict>() {
        return Err(PyTypeError::new_err(format!("{name}: expected {what}, got {}", type_name(obj))));
    }
    let it =
        obj.try_iter().map_err(|_| PyTypeError::new_err(format!("{name}: expected {what}, got {}", type_name(obj))))?;
    it.collect()
}

/// Exactly `N` real numbers.
pub fn array<const N: usize>(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<[f64; N]> {
    let what = format!("a sequence of {N} numbers");
    let v = items(name, obj, &what)?;
    if v.len() != N {
        return Err(PyValueError::new_err(format!("{name}: expected {N} values, got {}", v.len())));
    }
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(&v) {
        *o = number(name, x)?;
    }
    Ok(out)
}

/// A value v (the range [v, v]) or a (lo, hi) pair.
pub fn range(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<[f64; 2]> {
    if let Ok(v) = number(name, obj) {
        return Ok([v, v]);
    }
    if is_bool(obj) || is_text_or_complex(obj) {
        return Err(PyTypeError::new_err(format!(
            "{name}: expected a number or a (lo, hi) pair, got {}",
            type_name(obj)
        )));
    }
    array::<2>(name, obj)
}

/// The lost propellers: one number 1..4 or a sequence of them (integers only).
pub fn lost(obj: &Bound<'_, PyAny>) -> PyResult<LostSet> {
    // A scalar is anything that does not iterate (a 0-d numpy array included).
    let props: Vec<i64> = if is_bool(obj) || obj.try_iter().is_err() {
        vec![integer("lost", obj)?]
    } else {
        let v = items("lost", obj, "propeller numbers 1..4")?;
        v.iter().map(|p| integer("lost", p)).collect::<PyResult<_>>()?
    };
    LostSet::from_propellers(&props).map_err(errors::param)
}
