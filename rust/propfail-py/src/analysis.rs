//! Bindings of `propfail_core::analysis`: conversion only. The documented Python API is
//! `propfail.analysis`, which validates array arguments and wraps these `analysis_*` functions.

use crate::errors;
use crate::vehicle::PyVehicle;
use nalgebra::DMatrix;
use numpy::ndarray::Array2;
use numpy::{Complex64, IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use propfail_core::analysis as an;
use propfail_core::dynamics::RigidBody;
use propfail_core::{AnalysisError, LostSet};
use pyo3::exceptions::{PyKeyError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

type Arr2<'py> = Bound<'py, PyArray2<f64>>;

fn to_dm(a: &PyReadonlyArray2<'_, f64>) -> DMatrix<f64> {
    let v = a.as_array();
    let (r, c) = v.dim();
    DMatrix::from_fn(r, c, |i, j| v[[i, j]])
}

fn to_np<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Arr2<'py> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

fn lost_set(lost: &[i64]) -> PyResult<LostSet> {
    LostSet::from_propellers(lost).map_err(errors::param)
}

use crate::dynamics::parse_rigid_body as rigid_body;

fn solution_dict<'py>(py: Python<'py>, s: &an::PeriodicSolution) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("lost", s.lost.propellers())?;
    d.set_item("rho", s.rho)?;
    d.set_item("forces", s.forces.to_vec())?;
    d.set_item("propeller_speeds", s.propeller_speeds.to_vec())?;
    d.set_item("omega_body", s.omega_body.to_vec())?;
    d.set_item("primary_axis", s.primary_axis.to_vec())?;
    d.set_item("epsilon", s.epsilon)?;
    d.set_item("total_thrust", s.total_thrust)?;
    d.set_item("yaw_rate", s.yaw_rate)?;
    d.set_item("period", s.period)?;
    d.set_item("radius", s.radius)?;
    d.set_item("within_limits", s.within_limits)?;
    d.set_item("residual", s.residual)?;
    Ok(d)
}

fn item<'py, T: for<'a> FromPyObjectOwned<'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<T> {
    let v = d.get_item(key)?.ok_or_else(|| PyKeyError::new_err(format!("solution: missing '{key}'")))?;
    v.extract::<T>().map_err(|e| PyTypeError::new_err(format!("solution.{key}: {}", Into::<PyErr>::into(e))))
}

fn arr<const N: usize>(d: &Bound<'_, PyDict>, key: &str) -> PyResult<[f64; N]> {
    let v: Vec<f64> = item(d, key)?;
    v.try_into()
        .map_err(|v: Vec<f64>| PyValueError::new_err(format!("solution.{key}: expected {N} values, got {}", v.len())))
}

fn solution_from(d: &Bound<'_, PyDict>) -> PyResult<an::PeriodicSolution> {
    let lost: Vec<i64> = item(d, "lost")?;
    let forces: [f64; 4] = arr(d, "forces")?;
    let omega_body: [f64; 3] = arr(d, "omega_body")?;
    Ok(an::PeriodicSolution {
        lost: lost_set(&lost)?,
        rho: item(d, "rho")?,
        forces,
        propeller_speeds: arr(d, "propeller_speeds")?,
        omega_body,
        primary_axis: arr(d, "primary_axis")?,
        epsilon: item(d, "epsilon")?,
        total_thrust: item(d, "total_thrust")?,
        yaw_rate: omega_body[2],
        period: item(d, "period")?,
        radius: item(d, "radius")?,
        within_limits: item(d, "within_limits")?,
        residual: item(d, "residual")?,
    })
}

/// Periodic solution as a dict (see `propfail.analysis.periodic_solution`).
#[pyfunction]
#[pyo3(signature = (vehicle, lost, rho=None))]
fn analysis_periodic_solution<'py>(
    py: Python<'py>,
    vehicle: PyVehicle,
    lost: Vec<i64>,
    rho: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let l = lost_set(&lost)?;
    let s = an::periodic_solution(&vehicle.inner, l, rho).map_err(errors::analysis)?;
    solution_dict(py, &s)
}

/// Sweep over rho: a list with a dict per solved point and the error message (str) otherwise.
#[pyfunction]
fn analysis_rho_sweep<'py>(
    py: Python<'py>,
    vehicle: PyVehicle,
    lost: Vec<i64>,
    rhos: Vec<f64>,
) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let l = lost_set(&lost)?;
    let v = vehicle.inner.clone();
    let res = py.detach(move || an::rho_sweep(&v, l, &rhos)).map_err(errors::analysis)?;
    res.iter()
        .map(|r| match r {
            Ok(s) => Ok(solution_dict(py, s)?.into_any()),
            Err(e) => Ok(e.to_string().into_pyobject(py)?.into_any()),
        })
        .collect()
}

/// Relative residual of the eleven periodic-solution equations for this vehicle.
#[pyfunction]
fn analysis_check_solution(vehicle: PyVehicle, solution: &Bound<'_, PyDict>) -> PyResult<f64> {
    let s = solution_from(solution)?;
    s.check(&vehicle.inner).map_err(errors::analysis)
}

/// (A, B) of the reduced-attitude model: the paper's (27)/(33)/(35), or the exact Jacobian.
#[pyfunction]
#[pyo3(signature = (vehicle, solution, exact=false, rigid_body="paper"))]
fn analysis_reduced_attitude_model<'py>(
    py: Python<'py>,
    vehicle: PyVehicle,
    solution: &Bound<'py, PyDict>,
    exact: bool,
    rigid_body: &str,
) -> PyResult<(Arr2<'py>, Arr2<'py>)> {
    let s = solution_from(solution)?;
    let rb = self::rigid_body(rigid_body)?;
    let (a, b) = if exact {
        an::exact_attitude_jacobian(&vehicle.inner, &s, rb)
    } else {
        if rb != RigidBody::Paper {
            return Err(PyValueError::new_err(
                "rigid_body: the paper's model (exact=False) is defined with rigid_body='paper' only",
            ));
        }
        an::reduced_attitude_model(&vehicle.inner, &s)
    }
    .map_err(errors::analysis)?;
    Ok((to_np(py, &a), to_np(py, &b)))
}

/// Relative differences between the paper's model and the exact Jacobian (dict).
#[pyfunction]
fn analysis_model_difference<'py>(
    py: Python<'py>,
    vehicle: PyVehicle,
    solution: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyDict>> {
    let s = solution_from(solution)?;
    let m = an::model_difference(&vehicle.inner, &s).map_err(errors::analysis)?;
    let d = PyDict::new(py);
    d.set_item("a_relative", m.a_relative)?;
    d.set_item("b_relative", m.b_relative)?;
    d.set_item("a_max_entry", m.a_max_entry)?;
    d.set_item("b_max_entry", m.b_max_entry)?;
    d.set_item("a_max_entry_relative", m.a_max_entry_relative)?;
    d.set_item("b_max_entry_relative", m.b_max_entry_relative)?;
    Ok(d)
}

/// The 4 x m input map (delta f = M u).
#[pyfunction]
fn analysis_input_map<'py>(py: Python<'py>, lost: Vec<i64>) -> PyResult<Arr2<'py>> {
    let m = an::input_map(lost_set(&lost)?).map_err(errors::analysis)?;
    Ok(to_np(py, &m))
}

/// a-bar of (28) (corrected, or as printed).
#[pyfunction]
#[pyo3(signature = (vehicle, r_bar, omega_sum, as_printed=false))]
fn analysis_coupling_constant(vehicle: PyVehicle, r_bar: f64, omega_sum: f64, as_printed: bool) -> f64 {
    if as_printed {
        an::coupling_constant_as_printed(&vehicle.inner, r_bar, omega_sum)
    } else {
        an::coupling_constant(&vehicle.inner, r_bar, omega_sum)
    }
}

/// The analytic conditions (37)-(42) at a solution (dict).
#[pyfunction]
fn analysis_controllability_conditions<'py>(
    py: Python<'py>,
    vehicle: PyVehicle,
    solution: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyDict>> {
    let s = solution_from(solution)?;
    let c = an::controllability_conditions(&vehicle.inner, &s).map_err(errors::analysis)?;
    let d = PyDict::new(py);
    d.set_item("inputs", c.inputs)?;
    d.set_item("a_bar", c.a_bar)?;
    d.set_item("a_bar_as_printed", c.a_bar_as_printed)?;
    d.set_item("r_bar", c.r_bar)?;
    d.set_item("n_z", c.n_z)?;
    d.set_item("omega_sum", c.omega_sum)?;
    d.set_item("l_over_ixx", c.l_over_ixx)?;
    d.set_item("determinant_37", c.determinant_37)?;
    d.set_item("condition_a_zero", c.condition_a_zero)?;
    d.set_item("condition_a_plus_r_zero", c.condition_a_plus_r_zero)?;
    d.set_item("controllable", c.controllable)?;
    Ok(d)
}

#[pyfunction]
fn analysis_controllability_matrix<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray2<'py, f64>,
) -> PyResult<Arr2<'py>> {
    let c = an::controllability_matrix(&to_dm(&a), &to_dm(&b)).map_err(errors::analysis)?;
    Ok(to_np(py, &c))
}

#[pyfunction]
#[pyo3(signature = (a, b, tol=None))]
fn analysis_controllability_rank(
    a: PyReadonlyArray2<'_, f64>,
    b: PyReadonlyArray2<'_, f64>,
    tol: Option<f64>,
) -> PyResult<usize> {
    an::controllability_rank(&to_dm(&a), &to_dm(&b), tol).map_err(errors::analysis)
}

#[pyfunction]
#[pyo3(signature = (a, b, discrete=false))]
fn analysis_is_stabilisable(
    a: PyReadonlyArray2<'_, f64>,
    b: PyReadonlyArray2<'_, f64>,
    discrete: bool,
) -> PyResult<bool> {
    an::is_stabilisable(&to_dm(&a), &to_dm(&b), discrete).map_err(errors::analysis)
}

#[pyfunction]
fn analysis_extended_model<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray2<'py, f64>,
    sigma_mot: f64,
) -> PyResult<(Arr2<'py>, Arr2<'py>)> {
    let (ae, be) = an::extended_model(&to_dm(&a), &to_dm(&b), sigma_mot).map_err(errors::analysis)?;
    Ok((to_np(py, &ae), to_np(py, &be)))
}

fn four(
    a: PyReadonlyArray2<'_, f64>,
    b: PyReadonlyArray2<'_, f64>,
    q: PyReadonlyArray2<'_, f64>,
    r: PyReadonlyArray2<'_, f64>,
) -> [DMatrix<f64>; 4] {
    [to_dm(&a), to_dm(&b), to_dm(&q), to_dm(&r)]
}

#[pyfunction]
fn analysis_solve_care<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray2<'py, f64>,
    q: PyReadonlyArray2<'py, f64>,
    r: PyReadonlyArray2<'py, f64>,
) -> PyResult<Arr2<'py>> {
    let [a, b, q, r] = four(a, b, q, r);
    let p = py.detach(move || an::solve_care(&a, &b, &q, &r)).map_err(errors::analysis)?;
    Ok(to_np(py, &p))
}

#[pyfunction]
fn analysis_solve_dare<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray2<'py, f64>,
    q: PyReadonlyArray2<'py, f64>,
    r: PyReadonlyArray2<'py, f64>,
) -> PyResult<Arr2<'py>> {
    let [a, b, q, r] = four(a, b, q, r);
    let p = py.detach(move || an::solve_dare(&a, &b, &q, &r)).map_err(errors::analysis)?;
    Ok(to_np(py, &p))
}

#[pyfunction]
#[pyo3(signature = (a, b, q, r, p, discrete=false))]
fn analysis_riccati_residual(
    a: PyReadonlyArray2<'_, f64>,
    b: PyReadonlyArray2<'_, f64>,
    q: PyReadonlyArray2<'_, f64>,
    r: PyReadonlyArray2<'_, f64>,
    p: PyReadonlyArray2<'_, f64>,
    discrete: bool,
) -> PyResult<f64> {
    let [a, b, q, r] = four(a, b, q, r);
    let p = to_dm(&p);
    let n = a.nrows();
    let m = b.ncols();
    let shapes_ok =
        a.ncols() == n && b.nrows() == n && q.shape() == (n, n) && r.shape() == (m, m) && p.shape() == (n, n);
    if !shapes_ok {
        return Err(errors::analysis(AnalysisError::Param(propfail_core::ParamError::new(
            "P",
            "shapes of A, B, Q, R, P are inconsistent",
        ))));
    }
    if r.clone().cholesky().is_none() {
        return Err(PyValueError::new_err("R: must be positive definite"));
    }
    Ok(if discrete { an::dare_residual(&a, &b, &q, &r, &p) } else { an::care_residual(&a, &b, &q, &r, &p) })
}

#[pyfunction]
fn analysis_discretize<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray2<'py, f64>,
    dt: f64,
) -> PyResult<(Arr2<'py>, Arr2<'py>)> {
    let (ad, bd) = an::discretize_zoh(&to_dm(&a), &to_dm(&b), dt).map_err(errors::analysis)?;
    Ok((to_np(py, &ad), to_np(py, &bd)))
}

/// (K, P, closed-loop eigenvalues) of the continuous (dt=None) or ZOH-discrete LQR.
#[pyfunction]
#[pyo3(signature = (a, b, q, r, dt=None))]
#[allow(clippy::type_complexity)]
fn analysis_lqr<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray2<'py, f64>,
    q: PyReadonlyArray2<'py, f64>,
    r: PyReadonlyArray2<'py, f64>,
    dt: Option<f64>,
) -> PyResult<(Arr2<'py>, Arr2<'py>, Bound<'py, PyArray1<Complex64>>)> {
    let [a, b, q, r] = four(a, b, q, r);
    let d = py.detach(move || an::lqr(&a, &b, &q, &r, dt)).map_err(errors::analysis)?;
    let eig: Vec<Complex64> = d.closed_loop_eigenvalues.iter().map(|z| Complex64::new(z.re, z.im)).collect();
    Ok((to_np(py, &d.k), to_np(py, &d.p), eig.into_pyarray(py)))
}

/// (Q, R) of the paper for the extended system of `lost`.
#[pyfunction]
fn analysis_paper_costs<'py>(py: Python<'py>, lost: Vec<i64>) -> PyResult<(Arr2<'py>, Arr2<'py>)> {
    let (q, r) = an::paper_costs(lost_set(&lost)?).map_err(errors::analysis)?;
    Ok((to_np(py, &q), to_np(py, &r)))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(analysis_periodic_solution, m)?)?;
    m.add_function(wrap_pyfunction!(analysis_rho_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(analysis_check_solution, m)?)?;
    m.add_function(wrap_pyfunction!(analysis_reduced_attitude_model, m)?)?;
    m.add_function(wrap_pyfunction!(analysis_model_difference, m)?)?;
    m.add_function(wrap_pyfunction!(analysis_input_map, m)?)?;
    m.add_function(wrap_pyfunction!(analysis_coupling_constant, m)?)?;
    m.add_function(wrap_pyfunction!(analysis_controllability_conditions, m)?)?;
    m.add_function(wrap_pyfunction!(analysis_controllability_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(analysis_controllability_rank, m)?)?;
    m.add_function(wrap_pyfunction!(analysis_is_stabilisable, m)?)?;
    m.add_function(wrap_pyfunction!(analysis_extended_model, m)?)?;
    m.add_function(wrap_pyfunction!(analysis_solve_care, m)?)?;
    m.add_function(wrap_pyfunction!(analysis_solve_dare, m)?)?;
    m.add_function(wrap_pyfunction!(analysis_riccati_residual, m)?)?;
    m.add_function(wrap_pyfunction!(analysis_discretize, m)?)?;
    m.add_function(wrap_pyfunction!(analysis_lqr, m)?)?;
    m.add_function(wrap_pyfunction!(analysis_paper_costs, m)?)?;
    m.add("PAPER_RHO", an::PAPER_RHO)?;
    m.add("PAPER_CONTROL_DT", an::PAPER_CONTROL_DT)?;
    Ok(())
}
