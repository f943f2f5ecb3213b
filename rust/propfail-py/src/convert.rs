//! Strict conversion of Python arguments, one place for all of them: numbers where numbers are
//! meant (Python and numpy scalars, never bools, strings or complex numbers), integers where
//! integers are meant, no string coercion. `TypeError` for a wrong type, `ValueError` for a
//! wrong value, each naming the argument.

use crate::errors;
use nalgebra::DMatrix;
use numpy::PyReadonlyArray2;
use propfail_core::env::Named;
use propfail_core::LostSet;
use pyo3::exceptions::{PyOverflowError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyComplex, PyDict, PyFloat, PyInt, PyString, PyTuple};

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
    // As i128: every u64 and i64 exactly (an integer beyond both is out of range), never
    // saturated, so that two different integers never give one count.
    let v: Option<i128> = match integer(name, obj) {
        Ok(v) => Some(v as i128),
        Err(e) if e.is_instance_of::<PyValueError>(obj.py()) => obj.extract::<u64>().ok().map(|u| u as i128),
        Err(e) => return Err(e),
    };
    if let Some(v) = v.filter(|v| (min as i128..=max as i128).contains(v)) {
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

/// An argument that may be left out: `Given(None)` when it was, so that a Python default that
/// is not None (`exact=False`, `lost=(4,)`) keeps its meaning and a `None` passed for it is
/// rejected as the wrong type.
pub struct Given<'py>(pub Option<Bound<'py, PyAny>>);

impl<'a, 'py> FromPyObject<'a, 'py> for Given<'py> {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        Ok(Given(Some(obj.to_owned())))
    }
}

impl<'py> Given<'py> {
    /// A flag ([`flag`]); `default` when left out.
    pub fn flag(&self, name: &str, default: bool) -> PyResult<bool> {
        match &self.0 {
            None => Ok(default),
            Some(v) => flag(name, v),
        }
    }
}

/// A real number as the analysis functions take it, the rule of `propfail._arguments.real_number`:
/// an int, float or numpy scalar (`numbers.Real`, `numpy.integer`, `numpy.floating`), not a
/// bool, as float; an int beyond float's range is a ValueError.
pub fn real(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    let py = obj.py();
    let np = py.import("numpy")?;
    let real_types =
        PyTuple::new(py, [py.import("numbers")?.getattr("Real")?, np.getattr("integer")?, np.getattr("floating")?])?;
    if is_bool(obj) || !obj.is_instance(real_types.as_any())? {
        return Err(PyTypeError::new_err(format!(
            "{name}: expected a real number, got {} {}",
            type_name(obj),
            obj.repr()?
        )));
    }
    match py.get_type::<PyFloat>().call1((obj,)) {
        Ok(f) => f.extract::<f64>(),
        Err(e) if e.is_instance_of::<PyOverflowError>(py) => {
            let bits = py.get_type::<PyInt>().call1((obj,))?.call_method0("bit_length")?;
            Err(PyValueError::new_err(format!("{name}: must be finite, got an int of {bits} bits")))
        }
        Err(e) => Err(e),
    }
}

/// [`real`], or None.
pub fn optional_real(name: &str, obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<f64>> {
    match obj {
        Some(v) if !v.is_none() => Ok(Some(real(name, v)?)),
        _ => Ok(None),
    }
}

/// A real 2-D array as float64: complex arrays, strings and arrays of other kinds (objects,
/// dates) are TypeErrors, what numpy cannot convert and other dimensions ValueErrors naming
/// the argument. `shape` (None entries: any size) only words the dimension error; the sizes and
/// values are the core's checks (`propfail_core::analysis::check`).
pub fn matrix(name: &str, obj: &Bound<'_, PyAny>, shape: Option<[Option<usize>; 2]>) -> PyResult<DMatrix<f64>> {
    let py = obj.py();
    let np = py.import("numpy")?;
    if np.getattr("iscomplexobj")?.call1((obj,))?.is_truthy()? {
        return Err(PyTypeError::new_err(format!(
            "{name}: expected a real array, got a complex one (its imaginary part would be lost)"
        )));
    }
    let ndarray = np.getattr("ndarray")?;
    let other_kind =
        obj.is_instance(&ndarray)? && !"biuf".contains(&*obj.getattr("dtype")?.getattr("kind")?.str()?.to_cow()?);
    if is_text(obj) || other_kind {
        let what = if other_kind { obj.getattr("dtype")?.str()?.to_string() } else { type_name(obj) };
        return Err(PyTypeError::new_err(format!("{name}: expected a real 2-D array, got {what}")));
    }
    let kw = PyDict::new(py);
    kw.set_item("dtype", np.getattr("float64")?)?;
    let a = match np.getattr("asarray")?.call((obj,), Some(&kw)) {
        Ok(a) => a,
        Err(e) if e.is_instance_of::<PyTypeError>(py) || e.is_instance_of::<PyValueError>(py) => {
            return Err(PyValueError::new_err(format!("{name}: expected a real 2-D array, got {}", type_name(obj))));
        }
        Err(e) => return Err(e),
    };
    let ndim: usize = a.getattr("ndim")?.extract()?;
    if ndim != 2 {
        let want = match shape {
            None => "2-D".to_string(),
            Some(s) => {
                let dim = |d: Option<usize>| d.map_or("n".to_string(), |v| v.to_string());
                format!("shape ({}, {})", dim(s[0]), dim(s[1]))
            }
        };
        return Err(PyValueError::new_err(format!(
            "{name}: expected a {want} array, got shape {}",
            a.getattr("shape")?.repr()?
        )));
    }
    let a: PyReadonlyArray2<'_, f64> = a.extract()?;
    let v = a.as_array();
    let (r, c) = v.dim();
    Ok(DMatrix::from_fn(r, c, |i, j| v[[i, j]]))
}
