//! Bindings of `propfail_core::analysis`: conversion only. The documented Python API is
//! `propfail.analysis`, which validates array arguments and wraps these `analysis_*` functions.

use crate::convert;
use crate::errors;
use crate::vehicle::PyVehicle;
use nalgebra::DMatrix;
use numpy::ndarray::Array2;
use numpy::{Complex64, IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use propfail_core::analysis as an;
use propfail_core::dynamics::RigidBody;
use propfail_core::{AnalysisError, LostSet};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

type Arr2<'py> = Bound<'py, PyArray2<f64>>;

fn to_dm(a: &PyReadonlyArray2<'_, f64>) -> DMatrix<f64> {
    let v = a.as_array();
    let (r, c) = v.dim();
    DMatrix::from_fn(r, c, |i, j| v[[i, j]])
}

fn to_np<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Arr2<'py> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

fn lost_set(lost: &Bound<'_, PyAny>) -> PyResult<LostSet> {
    convert::lost(lost)
}

use crate::dynamics::parse_rigid_body as rigid_body;

/// Read-only float64 array: results are values, not buffers to edit.
fn frozen<'py>(py: Python<'py>, x: &[f64]) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let a = PyArray1::from_slice(py, x);
    let kw = PyDict::new(py);
    kw.set_item("write", false)?;
    a.call_method("setflags", (), Some(&kw))?;
    Ok(a)
}

fn frozen2<'py>(py: Python<'py>, m: &DMatrix<f64>) -> PyResult<Arr2<'py>> {
    let a = to_np(py, m);
    let kw = PyDict::new(py);
    kw.set_item("write", false)?;
    a.call_method("setflags", (), Some(&kw))?;
    Ok(a)
}

/// A periodic solution of Section III (body-frame vectors, SI units); built by
/// `periodic_solution`, passed back to the analysis functions as it is.
#[pyclass(name = "PeriodicSolution", module = "propfail._core", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyPeriodicSolution {
    pub inner: an::PeriodicSolution,
}

#[pymethods]
impl PyPeriodicSolution {
    /// The lost propellers (1-based, ascending).
    #[getter]
    fn lost<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.inner.lost.propellers())
    }
    /// f_opposite / f_side for one lost propeller (f2 / f1 for the paper's propeller 4), else None.
    #[getter]
    fn rho(&self) -> Option<f64> {
        self.inner.rho
    }
    /// (4,) thrust per propeller (N), 0 for lost ones.
    #[getter]
    fn forces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        frozen(py, &self.inner.forces)
    }
    /// (4,) signed speeds (rad/s): 1 and 3 negative, 2 and 4 positive.
    #[getter]
    fn propeller_speeds<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        frozen(py, &self.inner.propeller_speeds)
    }
    /// (3,) body rates (p, q, r) (rad/s).
    #[getter]
    fn omega_body<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        frozen(py, &self.inner.omega_body)
    }
    /// (3,) unit primary axis n = epsilon omega_body, n_z > 0, (16)-(17).
    #[getter]
    fn primary_axis<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        frozen(py, &self.inner.primary_axis)
    }
    /// epsilon of (16) (s/rad).
    #[getter]
    fn epsilon(&self) -> f64 {
        self.inner.epsilon
    }
    /// f_sum (N), with f_sum n_z = m g (18).
    #[getter]
    fn total_thrust(&self) -> f64 {
        self.inner.total_thrust
    }
    /// r (rad/s), (21).
    #[getter]
    fn yaw_rate(&self) -> f64 {
        self.inner.yaw_rate
    }
    /// T_ps = 2 pi / |omega| (s), (19).
    #[getter]
    fn period(&self) -> f64 {
        self.inner.period
    }
    /// R_ps of the horizontal orbit (m), (20).
    #[getter]
    fn radius(&self) -> f64 {
        self.inner.radius
    }
    /// Every running propeller's force lies in [f_min, f_max] (43).
    #[getter]
    fn within_limits(&self) -> bool {
        self.inner.within_limits
    }
    /// Largest relative residual of the eleven equations at the solution.
    #[getter]
    fn residual(&self) -> f64 {
        self.inner.residual
    }
    /// |omega_body| (rad/s).
    #[getter]
    fn omega_norm(&self) -> f64 {
        self.inner.omega_norm()
    }
    /// Sum of the signed propeller speeds (rad/s), as in (7).
    #[getter]
    fn omega_sum(&self) -> f64 {
        self.inner.omega_sum()
    }
    /// Relative residual of the eleven equations for `vehicle` (tiny if it belongs to it).
    fn check(&self, vehicle: PyVehicle) -> PyResult<f64> {
        errors::guard(|| self.inner.check(&vehicle.inner).map_err(errors::analysis))
    }
    fn __repr__(&self) -> String {
        let s = &self.inner;
        format!(
            "PeriodicSolution(lost={:?}, rho={}, forces={:?}, omega_body={:?}, primary_axis={:?})",
            s.lost.propellers(),
            s.rho.map_or("None".to_string(), |r| r.to_string()),
            s.forces,
            s.omega_body,
            s.primary_axis
        )
    }
}

fn solution(py: Python<'_>, s: an::PeriodicSolution) -> PyResult<Bound<'_, PyAny>> {
    Ok(Bound::new(py, PyPeriodicSolution { inner: s })?.into_any())
}

/// How far the paper's (A, B) is from the exact Jacobian.
#[pyclass(name = "ModelDifference", module = "propfail._core", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyModelDifference {
    inner: an::ModelDifference,
}

#[pymethods]
impl PyModelDifference {
    /// |A_exact - A_paper|_F / |A_exact|_F.
    #[getter]
    fn a_relative(&self) -> f64 {
        self.inner.a_relative
    }
    /// |B_exact - B_paper|_F / |B_exact|_F.
    #[getter]
    fn b_relative(&self) -> f64 {
        self.inner.b_relative
    }
    /// Largest entry difference of A over its largest entry.
    #[getter]
    fn a_max_entry(&self) -> f64 {
        self.inner.a_max_entry
    }
    /// Largest entry difference of B over its largest entry.
    #[getter]
    fn b_max_entry(&self) -> f64 {
        self.inner.b_max_entry
    }
    /// Largest relative change of a non-zero entry of A.
    #[getter]
    fn a_max_entry_relative(&self) -> f64 {
        self.inner.a_max_entry_relative
    }
    /// Largest relative change of a non-zero entry of B.
    #[getter]
    fn b_max_entry_relative(&self) -> f64 {
        self.inner.b_max_entry_relative
    }
    fn __repr__(&self) -> String {
        format!("{:?}", self.inner)
    }
}

/// The paper's analytic controllability conditions (37)-(42) at a periodic solution.
#[pyclass(name = "ControllabilityConditions", module = "propfail._core", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyControllabilityConditions {
    inner: an::ControllabilityConditions,
}

#[pymethods]
impl PyControllabilityConditions {
    /// 2 for one lost, 1 otherwise.
    #[getter]
    fn inputs(&self) -> usize {
        self.inner.inputs
    }
    /// Corrected a-bar of (28) (rad/s), docs/errata.md E3.
    #[getter]
    fn a_bar(&self) -> f64 {
        self.inner.a_bar
    }
    /// a-bar as (28) prints it (I_zz^B denominator).
    #[getter]
    fn a_bar_as_printed(&self) -> f64 {
        self.inner.a_bar_as_printed
    }
    /// r-bar (rad/s).
    #[getter]
    fn r_bar(&self) -> f64 {
        self.inner.r_bar
    }
    /// n_z-bar.
    #[getter]
    fn n_z(&self) -> f64 {
        self.inner.n_z
    }
    /// omega_sum-bar (rad/s).
    #[getter]
    fn omega_sum(&self) -> f64 {
        self.inner.omega_sum
    }
    /// l / I_xx^B (1/(kg m)).
    #[getter]
    fn l_over_ixx(&self) -> f64 {
        self.inner.l_over_ixx
    }
    /// (37): a r n_z^2 (a + r)^2 (l/I_xx^B)^4 for a single input, else None.
    #[getter]
    fn determinant_37(&self) -> Option<f64> {
        self.inner.determinant_37
    }
    /// I_xx^B a-bar (kg m^2/s): zero is (39) for two lost, the sign-corrected (41) for three.
    #[getter]
    fn condition_a_zero(&self) -> f64 {
        self.inner.condition_a_zero
    }
    /// I_xx^B (a-bar + r-bar): zero is (40) / the corrected (42).
    #[getter]
    fn condition_a_plus_r_zero(&self) -> f64 {
        self.inner.condition_a_plus_r_zero
    }
    /// The verdict of these conditions.
    #[getter]
    fn controllable(&self) -> bool {
        self.inner.controllable
    }
    fn __repr__(&self) -> String {
        format!("{:?}", self.inner)
    }
}

/// An LQR design: gain K (m, n) for u = -K x, Riccati solution P (n, n), closed-loop
/// eigenvalues (of A - B K, or A_d - B_d K when discrete), and dt (s, None = continuous).
#[pyclass(name = "LqrDesign", module = "propfail._core", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyLqrDesign {
    inner: an::Lqr,
}

#[pymethods]
impl PyLqrDesign {
    #[getter]
    #[allow(non_snake_case)]
    fn K<'py>(&self, py: Python<'py>) -> PyResult<Arr2<'py>> {
        frozen2(py, &self.inner.k)
    }
    #[getter]
    #[allow(non_snake_case)]
    fn P<'py>(&self, py: Python<'py>) -> PyResult<Arr2<'py>> {
        frozen2(py, &self.inner.p)
    }
    #[getter]
    fn closed_loop_eigenvalues<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<Complex64>> {
        let eig: Vec<Complex64> =
            self.inner.closed_loop_eigenvalues.iter().map(|z| Complex64::new(z.re, z.im)).collect();
        eig.into_pyarray(py)
    }
    #[getter]
    fn dt(&self) -> Option<f64> {
        self.inner.dt
    }
    fn __repr__(&self) -> String {
        format!("LqrDesign(K={}, dt={:?})", self.inner.k, self.inner.dt)
    }
}

/// The paper's complete inner-loop design for a lost set (`paper_design`).
#[pyclass(name = "PaperDesign", module = "propfail._core", frozen)]
pub struct PyPaperDesign {
    inner: an::Design,
}

#[pymethods]
impl PyPaperDesign {
    /// The periodic solution linearised about.
    #[getter]
    fn solution(&self) -> PyPeriodicSolution {
        PyPeriodicSolution { inner: self.inner.solution.clone() }
    }
    /// Reduced-attitude A (4, 4).
    #[getter]
    #[allow(non_snake_case)]
    fn A<'py>(&self, py: Python<'py>) -> PyResult<Arr2<'py>> {
        frozen2(py, &self.inner.a)
    }
    /// Reduced-attitude B (4, m).
    #[getter]
    #[allow(non_snake_case)]
    fn B<'py>(&self, py: Python<'py>) -> PyResult<Arr2<'py>> {
        frozen2(py, &self.inner.b)
    }
    /// Extended A_e (4 + m, 4 + m), (47)-(49).
    #[getter]
    #[allow(non_snake_case)]
    fn Ae<'py>(&self, py: Python<'py>) -> PyResult<Arr2<'py>> {
        frozen2(py, &self.inner.a_ext)
    }
    /// Extended B_e (4 + m, m).
    #[getter]
    #[allow(non_snake_case)]
    fn Be<'py>(&self, py: Python<'py>) -> PyResult<Arr2<'py>> {
        frozen2(py, &self.inner.b_ext)
    }
    /// The paper's Q.
    #[getter]
    #[allow(non_snake_case)]
    fn Q<'py>(&self, py: Python<'py>) -> PyResult<Arr2<'py>> {
        frozen2(py, &self.inner.q)
    }
    /// The paper's R.
    #[getter]
    #[allow(non_snake_case)]
    fn R<'py>(&self, py: Python<'py>) -> PyResult<Arr2<'py>> {
        frozen2(py, &self.inner.r)
    }
    /// The LQR on (A_e, B_e, Q, R).
    #[getter]
    fn lqr(&self) -> PyLqrDesign {
        PyLqrDesign { inner: self.inner.lqr.clone() }
    }
}

/// Periodic solution of `lost` (see `propfail.analysis.periodic_solution`).
#[pyfunction]
#[pyo3(signature = (vehicle, lost, rho=None))]
fn analysis_periodic_solution<'py>(
    py: Python<'py>,
    vehicle: PyVehicle,
    lost: &Bound<'py, PyAny>,
    rho: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let l = lost_set(lost)?;
    let s = errors::guard(|| an::periodic_solution(&vehicle.inner, l, rho).map_err(errors::analysis))?;
    solution(py, s)
}

/// Sweep over rho: a solution per solved point and the error message (str) otherwise.
#[pyfunction]
fn analysis_rho_sweep<'py>(
    py: Python<'py>,
    vehicle: PyVehicle,
    lost: &Bound<'py, PyAny>,
    rhos: Vec<f64>,
) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let l = lost_set(lost)?;
    let v = vehicle.inner.clone();
    let res = errors::guard(|| py.detach(move || an::rho_sweep(&v, l, &rhos)).map_err(errors::analysis))?;
    res.into_iter()
        .map(|r| match r {
            Ok(s) => solution(py, s),
            Err(e) => Ok(e.to_string().into_pyobject(py)?.into_any()),
        })
        .collect()
}

/// (A, B) of the reduced-attitude model: the paper's (27)/(33)/(35), or the exact Jacobian.
#[pyfunction]
#[pyo3(signature = (vehicle, solution, exact=false, rigid_body="paper"))]
fn analysis_reduced_attitude_model<'py>(
    py: Python<'py>,
    vehicle: PyVehicle,
    solution: PyRef<'py, PyPeriodicSolution>,
    exact: bool,
    rigid_body: &str,
) -> PyResult<(Arr2<'py>, Arr2<'py>)> {
    let s = &solution.inner;
    let rb = self::rigid_body(rigid_body)?;
    let (a, b) = if exact {
        an::exact_attitude_jacobian(&vehicle.inner, s, rb)
    } else {
        if rb != RigidBody::Paper {
            return Err(PyValueError::new_err(
                "rigid_body: the paper's model (exact=False) is defined with rigid_body='paper' only",
            ));
        }
        an::reduced_attitude_model(&vehicle.inner, s)
    }
    .map_err(errors::analysis)?;
    Ok((to_np(py, &a), to_np(py, &b)))
}

/// Relative differences between the paper's model and the exact Jacobian.
#[pyfunction]
fn analysis_model_difference(
    vehicle: PyVehicle,
    solution: PyRef<'_, PyPeriodicSolution>,
) -> PyResult<PyModelDifference> {
    let inner = errors::guard(|| an::model_difference(&vehicle.inner, &solution.inner).map_err(errors::analysis))?;
    Ok(PyModelDifference { inner })
}

/// The 4 x m input map (delta f = M u).
#[pyfunction]
fn analysis_input_map<'py>(py: Python<'py>, lost: &Bound<'py, PyAny>) -> PyResult<Arr2<'py>> {
    let m = errors::guard(|| an::input_map(lost_set(lost)?).map_err(errors::analysis))?;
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

/// The analytic conditions (37)-(42) at a solution.
#[pyfunction]
fn analysis_controllability_conditions(
    vehicle: PyVehicle,
    solution: PyRef<'_, PyPeriodicSolution>,
) -> PyResult<PyControllabilityConditions> {
    let inner =
        errors::guard(|| an::controllability_conditions(&vehicle.inner, &solution.inner).map_err(errors::analysis))?;
    Ok(PyControllabilityConditions { inner })
}

#[pyfunction]
fn analysis_controllability_matrix<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray2<'py, f64>,
) -> PyResult<Arr2<'py>> {
    let c = errors::guard(|| an::controllability_matrix(&to_dm(&a), &to_dm(&b)).map_err(errors::analysis))?;
    Ok(to_np(py, &c))
}

#[pyfunction]
#[pyo3(signature = (a, b, tol=None))]
fn analysis_controllability_rank(
    a: PyReadonlyArray2<'_, f64>,
    b: PyReadonlyArray2<'_, f64>,
    tol: Option<f64>,
) -> PyResult<usize> {
    errors::guard(|| an::controllability_rank(&to_dm(&a), &to_dm(&b), tol).map_err(errors::analysis))
}

#[pyfunction]
#[pyo3(signature = (a, b, discrete=false))]
fn analysis_is_stabilisable(
    a: PyReadonlyArray2<'_, f64>,
    b: PyReadonlyArray2<'_, f64>,
    discrete: bool,
) -> PyResult<bool> {
    errors::guard(|| an::is_stabilisable(&to_dm(&a), &to_dm(&b), discrete).map_err(errors::analysis))
}

#[pyfunction]
fn analysis_extended_model<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray2<'py, f64>,
    sigma_mot: f64,
) -> PyResult<(Arr2<'py>, Arr2<'py>)> {
    let (ae, be) = errors::guard(|| an::extended_model(&to_dm(&a), &to_dm(&b), sigma_mot).map_err(errors::analysis))?;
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
    let p = errors::guard(|| py.detach(move || an::solve_care(&a, &b, &q, &r)).map_err(errors::analysis))?;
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
    let p = errors::guard(|| py.detach(move || an::solve_dare(&a, &b, &q, &r)).map_err(errors::analysis))?;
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
    let (ad, bd) = errors::guard(|| an::discretize_zoh(&to_dm(&a), &to_dm(&b), dt).map_err(errors::analysis))?;
    Ok((to_np(py, &ad), to_np(py, &bd)))
}

/// The continuous (dt=None) or ZOH-discrete LQR design.
#[pyfunction]
#[pyo3(signature = (a, b, q, r, dt=None))]
fn analysis_lqr<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray2<'py, f64>,
    q: PyReadonlyArray2<'py, f64>,
    r: PyReadonlyArray2<'py, f64>,
    dt: Option<f64>,
) -> PyResult<PyLqrDesign> {
    let [a, b, q, r] = four(a, b, q, r);
    let inner = errors::guard(|| py.detach(move || an::lqr(&a, &b, &q, &r, dt)).map_err(errors::analysis))?;
    Ok(PyLqrDesign { inner })
}

/// The paper's complete inner-loop design for `lost`.
#[pyfunction]
#[pyo3(signature = (vehicle, lost, rho=None, dt=None, exact=false))]
fn analysis_paper_design(
    py: Python<'_>,
    vehicle: PyVehicle,
    lost: &Bound<'_, PyAny>,
    rho: Option<f64>,
    dt: Option<f64>,
    exact: bool,
) -> PyResult<PyPaperDesign> {
    let l = lost_set(lost)?;
    let v = vehicle.inner;
    let inner = errors::guard(|| py.detach(move || an::paper_design(&v, l, rho, dt, exact)).map_err(errors::analysis))?;
    Ok(PyPaperDesign { inner })
}

/// (Q, R) of the paper for the extended system of `lost`.
#[pyfunction]
fn analysis_paper_costs<'py>(py: Python<'py>, lost: &Bound<'py, PyAny>) -> PyResult<(Arr2<'py>, Arr2<'py>)> {
    let (q, r) = errors::guard(|| an::paper_costs(lost_set(lost)?).map_err(errors::analysis))?;
    Ok((to_np(py, &q), to_np(py, &r)))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(analysis_periodic_solution, m)?)?;
    m.add_function(wrap_pyfunction!(analysis_rho_sweep, m)?)?;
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
    m.add_function(wrap_pyfunction!(analysis_paper_design, m)?)?;
    m.add_class::<PyPeriodicSolution>()?;
    m.add_class::<PyModelDifference>()?;
    m.add_class::<PyControllabilityConditions>()?;
    m.add_class::<PyLqrDesign>()?;
    m.add_class::<PyPaperDesign>()?;
    m.add("PAPER_RHO", an::PAPER_RHO)?;
    m.add("PAPER_CONTROL_DT", an::PAPER_CONTROL_DT)?;
    Ok(())
}
