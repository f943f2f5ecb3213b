//! `propfail._core.analysis`, the bindings of `propfail_core::analysis`: each function turns
//! its Python arguments into matrices and numbers (`crate::convert`) in argument order and
//! leaves every check of their values to the core (`propfail_core::analysis::check`), so the
//! Python package (`propfail.analysis`) only re-exports and documents them.

use crate::convert::{self, Given};
use crate::dynamics::parse_rigid_body;
use crate::errors;
use crate::vehicle::PyVehicle;
use nalgebra::DMatrix;
use numpy::ndarray::Array2;
use numpy::{Complex64, IntoPyArray, PyArray1, PyArray2};
use propfail_core::analysis::{self as an, check};
use propfail_core::dynamics::RigidBody;
use propfail_core::{AnalysisError, LostSet, Vehicle};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString, PyTuple};

type Arr2<'py> = Bound<'py, PyArray2<f64>>;

fn to_np<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Arr2<'py> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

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

fn vehicle_arg(obj: &Bound<'_, PyAny>) -> PyResult<Vehicle> {
    match obj.cast::<PyVehicle>() {
        Ok(v) => Ok(v.get().inner.clone()),
        Err(_) => Err(PyTypeError::new_err(format!("vehicle: expected propfail.Vehicle, got {}", type_name(obj)))),
    }
}

fn solution_arg(obj: &Bound<'_, PyAny>) -> PyResult<an::PeriodicSolution> {
    match obj.cast::<PyPeriodicSolution>() {
        Ok(s) => Ok(s.get().inner.clone()),
        Err(_) => Err(PyTypeError::new_err(format!(
            "solution: expected propfail.analysis.PeriodicSolution, got {}",
            type_name(obj)
        ))),
    }
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into())
}

/// A core check's error as the Python exception.
fn checked<T>(r: Result<T, AnalysisError>) -> PyResult<T> {
    r.map_err(errors::analysis)
}

/// (A, B) converted and checked in argument order: A, then B against A.
fn pair(a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>) -> PyResult<(DMatrix<f64>, DMatrix<f64>)> {
    let a = convert::matrix("A", a, None)?;
    let n = checked(check::state_matrix(&a))?;
    let b = convert::matrix("B", b, None)?;
    checked(check::input_matrix(n, &b))?;
    Ok((a, b))
}

/// A weight (or solution) matrix of shape (rows, cols), converted and checked.
fn sized(name: &'static str, obj: &Bound<'_, PyAny>, rows: usize, cols: usize) -> PyResult<DMatrix<f64>> {
    let m = convert::matrix(name, obj, Some([Some(rows), Some(cols)]))?;
    checked(check::sized(name, &m, rows, cols))?;
    Ok(m)
}

/// (A, B, Q, R) converted and checked in argument order.
fn weighted(
    a: &Bound<'_, PyAny>,
    b: &Bound<'_, PyAny>,
    q: &Bound<'_, PyAny>,
    r: &Bound<'_, PyAny>,
) -> PyResult<[DMatrix<f64>; 4]> {
    let (a, b) = pair(a, b)?;
    let (n, m) = (a.nrows(), b.ncols());
    let q = sized("Q", q, n, n)?;
    let r = sized("R", r, m, m)?;
    Ok([a, b, q, r])
}

/// A sample time (s): a real number, finite and > 0.
fn sample_time(dt: &Bound<'_, PyAny>) -> PyResult<f64> {
    checked(check::sample_time(convert::real("dt", dt)?))
}

fn optional_sample_time(dt: Option<&Bound<'_, PyAny>>) -> PyResult<Option<f64>> {
    match dt {
        Some(d) if !d.is_none() => Ok(Some(sample_time(d)?)),
        _ => Ok(None),
    }
}

/// The relaxed-hover periodic solution of Section III.
///
/// Args:
///     vehicle: a :class:`propfail.Vehicle`.
///     lost: lost propellers (1..4): one (any), two opposing ``(1, 3)`` or ``(2, 4)``, or three.
///     rho: for one lost propeller, ``f_opposite / f_side`` with the two side propellers at equal
///         force (``f2 / f1`` with ``f1 = f3`` for the paper's propeller 4 lost); default
///         :data:`PAPER_RHO` (0.5). Must be None for two or three lost. rho < 2 follows the branch
///         continuing from rho = 0, rho > 2 the one continuing from rho -> infinity.
///
/// Raises:
///     ValueError: unsupported lost set (two adjacent, none, four), bad rho, or no solution
///         (rho = 2, where r = 0 and n_z = 0; gamma = 0; kappa_tau = 0).
///     ConvergenceError: the Newton iteration did not reach its residual tolerance.
#[pyfunction]
#[pyo3(signature = (vehicle, lost, rho=None))]
fn periodic_solution<'py>(
    vehicle: &Bound<'py, PyAny>,
    lost: &Bound<'py, PyAny>,
    rho: Option<&Bound<'py, PyAny>>,
) -> PyResult<PyPeriodicSolution> {
    let v = vehicle_arg(vehicle)?;
    let rho = convert::optional_real("rho", rho)?;
    let l = convert::lost(lost)?;
    let inner = errors::guard(|| checked(an::periodic_solution(&v, l, rho)))?;
    Ok(PyPeriodicSolution { inner })
}

/// Periodic solutions for one lost propeller over `rhos` (Fig. 3), with continuation (warm
/// starts) between consecutive points on the same side of rho = 2. Points without a solution
/// (rho = 2) are ``None``.
#[pyfunction]
#[pyo3(signature = (vehicle, rhos, lost=Given(None)), text_signature = "(vehicle, rhos, lost=(4,))")]
fn rho_sweep<'py>(
    py: Python<'py>,
    vehicle: &Bound<'py, PyAny>,
    rhos: &Bound<'py, PyAny>,
    lost: Given<'py>,
) -> PyResult<Vec<Option<PyPeriodicSolution>>> {
    let rhos: Vec<f64> = rhos.try_iter()?.map(|r| convert::real("rhos", &r?)).collect::<PyResult<_>>()?;
    let v = vehicle_arg(vehicle)?;
    let l = match &lost.0 {
        None => LostSet::PAPER_ONE,
        Some(l) => convert::lost(l)?,
    };
    let res = errors::guard(|| checked(py.detach(move || an::rho_sweep(&v, l, &rhos))))?;
    Ok(res.into_iter().map(|r| r.ok().map(|inner| PyPeriodicSolution { inner })).collect())
}

/// The (4, m) map M from inputs u (N) to propeller-force deviations: delta f = M u.
///
/// One lost (m = 2): u1 = differential force of the equal side pair (higher-numbered minus
/// lower-numbered), u2 = deviation of the opposite propeller, total thrust held (31); for
/// propeller 4 lost: f2 = f2bar + u2, f1 = (f_sum - f2 - u1)/2, f3 = (f_sum - f2 + u1)/2.
/// Two lost (m = 1): f1 = (f_sum - u1)/2, f3 = (f_sum + u1)/2 (36). Three lost (m = 1): (29) with
/// the missing propeller at zero force, i.e. f = fbar - u1 (B then has the form of (35)).
#[pyfunction]
fn input_map<'py>(py: Python<'py>, lost: &Bound<'py, PyAny>) -> PyResult<Arr2<'py>> {
    let l = convert::lost(lost)?;
    let m = errors::guard(|| checked(an::input_map(l)))?;
    Ok(to_np(py, &m))
}

/// (A, B) of the reduced-attitude model about `solution`, state (p, q, n_x, n_y).
///
/// ``exact=False``: the paper's (26)-(28) with B of (33) (one lost, B (4, 2)), (35) (two lost,
/// (4, 1)) or its single-propeller form, using the corrected a-bar (I_xx^B denominator,
/// erratum 3). ``exact=True``: a central-difference Jacobian of the full nonlinear attitude
/// dynamics (the simulator's omega_dot with `rigid_body` 'paper' or 'exact', and n_dot =
/// -omega x n) with n_z eliminated by |n| = 1 and r held at r-bar; the input changes the
/// propeller speeds and hence the gyroscopic term. Units: A in 1/s, B in rad/(s^2 N) (rows 1-2).
#[pyfunction]
#[pyo3(
    signature = (vehicle, solution, exact=Given(None), rigid_body=Given(None)),
    text_signature = "(vehicle, solution, exact=False, rigid_body='paper')"
)]
fn reduced_attitude_model<'py>(
    py: Python<'py>,
    vehicle: &Bound<'py, PyAny>,
    solution: &Bound<'py, PyAny>,
    exact: Given<'py>,
    rigid_body: Given<'py>,
) -> PyResult<(Arr2<'py>, Arr2<'py>)> {
    let rb_name = match &rigid_body.0 {
        None => "paper".to_string(),
        Some(r) if r.is_instance_of::<PyString>() => r.extract::<String>()?,
        Some(r) => {
            return Err(PyTypeError::new_err(format!("rigid_body: expected 'paper' or 'exact', got {}", type_name(r))))
        }
    };
    let v = vehicle_arg(vehicle)?;
    let s = solution_arg(solution)?;
    let exact = exact.flag("exact", false)?;
    let rb = parse_rigid_body(&rb_name)?;
    let (a, b) = errors::guard(|| {
        if exact {
            checked(an::exact_attitude_jacobian(&v, &s, rb))
        } else if rb != RigidBody::Paper {
            Err(PyValueError::new_err(
                "rigid_body: the paper's model (exact=False) is defined with rigid_body='paper' only",
            ))
        } else {
            checked(an::reduced_attitude_model(&v, &s))
        }
    })?;
    Ok((to_np(py, &a), to_np(py, &b)))
}

/// How far the paper's (A, B) is from the exact Jacobian (a `ModelDifference`): relative Frobenius differences
/// ``a_relative``, ``b_relative``, largest entry differences over the largest entry
/// ``a_max_entry``, ``b_max_entry``, and the largest relative change of a single non-zero entry
/// ``a_max_entry_relative``, ``b_max_entry_relative``.
#[pyfunction]
fn model_difference(vehicle: &Bound<'_, PyAny>, solution: &Bound<'_, PyAny>) -> PyResult<PyModelDifference> {
    let (v, s) = (vehicle_arg(vehicle)?, solution_arg(solution)?);
    let inner = errors::guard(|| checked(an::model_difference(&v, &s)))?;
    Ok(PyModelDifference { inner })
}

/// a-bar of (28) (rad/s): ((I_xx^T - I_zz^T) r - I_zz^P omega_sum) / I_xx^B (corrected,
/// erratum 3); ``as_printed=True`` divides by I_zz^B as (28) prints.
#[pyfunction]
#[pyo3(
    signature = (vehicle, r_bar, omega_sum, as_printed=Given(None)),
    text_signature = "(vehicle, r_bar, omega_sum, as_printed=False)"
)]
fn coupling_constant<'py>(
    vehicle: &Bound<'py, PyAny>,
    r_bar: &Bound<'py, PyAny>,
    omega_sum: &Bound<'py, PyAny>,
    as_printed: Given<'py>,
) -> PyResult<f64> {
    let (r, w) = (convert::real("r_bar", r_bar)?, convert::real("omega_sum", omega_sum)?);
    checked(check::finite_number("r_bar", r))?;
    checked(check::finite_number("omega_sum", w))?;
    let v = vehicle_arg(vehicle)?;
    let as_printed = as_printed.flag("as_printed", false)?;
    checked(an::coupling(&v, r, w, as_printed))
}

/// [B, AB, ..., A^(n-1) B], shape (n, n m).
#[pyfunction]
#[allow(non_snake_case)]
fn controllability_matrix<'py>(py: Python<'py>, A: &Bound<'py, PyAny>, B: &Bound<'py, PyAny>) -> PyResult<Arr2<'py>> {
    let (a, b) = pair(A, B)?;
    let c = errors::guard(|| checked(an::controllability_matrix(&a, &b)))?;
    Ok(to_np(py, &c))
}

/// Rank of the controllability matrix by SVD. Default tolerance: max(n, n m) * sigma_max *
/// eps on the column-balanced matrix (blocks A^k B scaled by 1/|A|^k, a change of units that
/// leaves the rank unchanged); an explicit `tol` applies to the raw matrix's singular values.
#[pyfunction]
#[pyo3(signature = (A, B, tol=None))]
#[allow(non_snake_case)]
fn controllability_rank<'py>(
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    tol: Option<&Bound<'py, PyAny>>,
) -> PyResult<usize> {
    let (a, b) = pair(A, B)?;
    let tol = convert::optional_real("tol", tol)?;
    errors::guard(|| checked(an::controllability_rank(&a, &b, tol)))
}

/// Whether (A, B) is controllable (full :func:`controllability_rank`).
#[pyfunction]
#[allow(non_snake_case)]
fn controllable<'py>(A: &Bound<'py, PyAny>, B: &Bound<'py, PyAny>) -> PyResult<bool> {
    let (a, b) = pair(A, B)?;
    errors::guard(|| checked(an::controllable(&a, &b)))
}

/// The paper's analytic conditions at `solution` (Section IV), a `ControllabilityConditions`:
///
/// - ``inputs``: 2 for one lost (controllable iff l != 0 and n_z != 0), 1 otherwise;
/// - ``a_bar`` (corrected (28)), ``a_bar_as_printed``, ``r_bar``, ``n_z``, ``omega_sum``,
///   ``l_over_ixx`` (rad/s, rad/s, -, rad/s, 1/(kg m));
/// - ``determinant_37``: a r n_z^2 (a + r)^2 (l/I_xx^B)^4 (single input; |det C|), else None;
/// - ``condition_a_zero`` = I_xx^B a-bar = (I_xx^T - I_zz^T) r - I_zz^P omega_sum (kg m^2/s):
///   zero is (39) for two lost and the sign-corrected (41) for three lost (erratum 4);
/// - ``condition_a_plus_r_zero`` = I_xx^B (a-bar + r-bar): zero is (40) / corrected (42);
/// - ``controllable``: the verdict of these conditions.
#[pyfunction]
fn uncontrollable_conditions(
    vehicle: &Bound<'_, PyAny>,
    solution: &Bound<'_, PyAny>,
) -> PyResult<PyControllabilityConditions> {
    let (v, s) = (vehicle_arg(vehicle)?, solution_arg(solution)?);
    let inner = errors::guard(|| checked(an::controllability_conditions(&v, &s)))?;
    Ok(PyControllabilityConditions { inner })
}

/// PBH test on the eigenvalues of A outside the open left half plane (unit disc if
/// `discrete`).
#[pyfunction]
#[pyo3(signature = (A, B, discrete=Given(None)), text_signature = "(A, B, discrete=False)")]
#[allow(non_snake_case)]
fn is_stabilisable<'py>(A: &Bound<'py, PyAny>, B: &Bound<'py, PyAny>, discrete: Given<'py>) -> PyResult<bool> {
    let (a, b) = pair(A, B)?;
    let discrete = discrete.flag("discrete", false)?;
    errors::guard(|| checked(an::is_stabilisable(&a, &b, discrete)))
}

/// The extended system (47)-(49) with first-order motor states:
/// A_e = [[A, B], [0, -I/sigma_mot]], B_e = [0; I/sigma_mot]. The first argument is a Vehicle
/// (its ``sigma_mot``, s) or sigma_mot itself (s, > 0).
#[pyfunction]
#[allow(non_snake_case)]
fn extended_model<'py>(
    py: Python<'py>,
    vehicle_or_sigma: &Bound<'py, PyAny>,
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
) -> PyResult<(Arr2<'py>, Arr2<'py>)> {
    let sigma = match vehicle_or_sigma.cast::<PyVehicle>() {
        Ok(v) => v.get().inner.sigma_mot,
        Err(_) => convert::real("sigma_mot", vehicle_or_sigma)?,
    };
    checked(check::motor_time_constant(sigma))?;
    let (a, b) = pair(A, B)?;
    let (ae, be) = errors::guard(|| checked(an::extended_model(&a, &b, sigma)))?;
    Ok((to_np(py, &ae), to_np(py, &be)))
}

/// Stabilising P of A^T P + P A - P B R^-1 B^T P + Q = 0 (as
/// ``scipy.linalg.solve_continuous_are``): matrix-sign-function method on the Hamiltonian plus
/// Newton-Kleinman refinement. Q symmetric (n, n), R symmetric positive definite (m, m).
///
/// Raises ValueError (bad shapes/values, or not stabilisable: the message says so), and
/// ConvergenceError if the residual check fails.
#[pyfunction]
#[allow(non_snake_case)]
fn solve_care<'py>(
    py: Python<'py>,
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    Q: &Bound<'py, PyAny>,
    R: &Bound<'py, PyAny>,
) -> PyResult<Arr2<'py>> {
    let [a, b, q, r] = weighted(A, B, Q, R)?;
    let p = errors::guard(|| checked(py.detach(move || an::solve_care(&a, &b, &q, &r))))?;
    Ok(to_np(py, &p))
}

/// Stabilising P of A^T P A - P - A^T P B (R + B^T P B)^-1 B^T P A + Q = 0 (as
/// ``scipy.linalg.solve_discrete_are``): structure-preserving doubling plus Newton-Hewer
/// refinement. Errors as :func:`solve_care`.
#[pyfunction]
#[allow(non_snake_case)]
fn solve_dare<'py>(
    py: Python<'py>,
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    Q: &Bound<'py, PyAny>,
    R: &Bound<'py, PyAny>,
) -> PyResult<Arr2<'py>> {
    let [a, b, q, r] = weighted(A, B, Q, R)?;
    let p = errors::guard(|| checked(py.detach(move || an::solve_dare(&a, &b, &q, &r))))?;
    Ok(to_np(py, &p))
}

/// Relative residual |Ric(P)|_F / (sum of the terms' norms) of the CARE (or DARE).
#[pyfunction]
#[pyo3(signature = (A, B, Q, R, P, discrete=Given(None)), text_signature = "(A, B, Q, R, P, discrete=False)")]
#[allow(non_snake_case)]
fn riccati_residual<'py>(
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    Q: &Bound<'py, PyAny>,
    R: &Bound<'py, PyAny>,
    P: &Bound<'py, PyAny>,
    discrete: Given<'py>,
) -> PyResult<f64> {
    let [a, b, q, r] = weighted(A, B, Q, R)?;
    let n = a.nrows();
    let p = sized("P", P, n, n)?;
    let discrete = discrete.flag("discrete", false)?;
    errors::guard(|| checked(an::riccati_residual(&a, &b, &q, &r, &p, discrete)))
}

/// Zero-order-hold discretisation (A_d, B_d) at sample time `dt` (s) via the matrix
/// exponential of [[A, B], [0, 0]] dt.
#[pyfunction]
#[allow(non_snake_case)]
fn discretize<'py>(
    py: Python<'py>,
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    dt: &Bound<'py, PyAny>,
) -> PyResult<(Arr2<'py>, Arr2<'py>)> {
    let (a, b) = pair(A, B)?;
    let dt = sample_time(dt)?;
    let (ad, bd) = errors::guard(|| checked(an::discretize_zoh(&a, &b, dt)))?;
    Ok((to_np(py, &ad), to_np(py, &bd)))
}

/// The LQR design of the arguments (the GIL released while it runs).
fn design(py: Python<'_>, abqr: [&Bound<'_, PyAny>; 4], dt: Option<&Bound<'_, PyAny>>) -> PyResult<an::Lqr> {
    let [a, b, q, r] = weighted(abqr[0], abqr[1], abqr[2], abqr[3])?;
    let dt = optional_sample_time(dt)?;
    errors::guard(|| checked(py.detach(move || an::lqr(&a, &b, &q, &r, dt))))
}

/// LQR for the continuous-time pair (A, B). ``dt=None``: K = R^-1 B^T P (CARE). Otherwise
/// (A, B) is discretised by zero-order hold at `dt` (s) and K = (R + B_d^T P B_d)^-1 B_d^T P A_d
/// (DARE) with the same Q and R per step (scaling Q and R together does not change K).
#[pyfunction]
#[pyo3(signature = (A, B, Q, R, dt=None))]
#[allow(non_snake_case)]
fn lqr<'py>(
    py: Python<'py>,
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    Q: &Bound<'py, PyAny>,
    R: &Bound<'py, PyAny>,
    dt: Option<&Bound<'py, PyAny>>,
) -> PyResult<PyLqrDesign> {
    Ok(PyLqrDesign { inner: design(py, [A, B, Q, R], dt)? })
}

/// The gain K of :func:`lqr` (u = -K x), shape (m, n).
#[pyfunction]
#[pyo3(signature = (A, B, Q, R, dt=None))]
#[allow(non_snake_case)]
fn lqr_gain<'py>(
    py: Python<'py>,
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    Q: &Bound<'py, PyAny>,
    R: &Bound<'py, PyAny>,
    dt: Option<&Bound<'py, PyAny>>,
) -> PyResult<Arr2<'py>> {
    Ok(to_np(py, &design(py, [A, B, Q, R], dt)?.k))
}

/// (Q, R) of the paper for the extended state (p, q, n_x, n_y, motor states):
/// one lost (V-D) Q = diag(1, 1, 20, 20, 0, 0), R = I_2; two lost (V-E)
/// Q = diag(0, 0, 1000, 2, 0), R = 0.75; three lost (V-F) Q = diag(1, 1, 100, 100, 0), R = 4.
/// Units: s^2/rad^2 on rates, 1 on n, N^-2 on inputs.
#[pyfunction]
fn paper_costs<'py>(py: Python<'py>, lost: &Bound<'py, PyAny>) -> PyResult<(Arr2<'py>, Arr2<'py>)> {
    let l = convert::lost(lost)?;
    let (q, r) = errors::guard(|| checked(an::paper_costs(l)))?;
    Ok((to_np(py, &q), to_np(py, &r)))
}

/// The paper's complete inner-loop design for `lost`, computed in the core: a `PaperDesign`
/// with ``solution``, ``A``, ``B`` (reduced model; exact Jacobian if `exact`), ``Ae``, ``Be``
/// (extended system with the vehicle's sigma_mot), ``Q``, ``R`` (:func:`paper_costs`) and ``lqr``
/// (:class:`LqrDesign`, continuous if `dt` is None, else ZOH-discrete at `dt`).
#[pyfunction]
#[pyo3(
    signature = (vehicle, lost, rho=None, dt=None, exact=Given(None)),
    text_signature = "(vehicle, lost, rho=None, dt=None, exact=False)"
)]
fn paper_design<'py>(
    py: Python<'py>,
    vehicle: &Bound<'py, PyAny>,
    lost: &Bound<'py, PyAny>,
    rho: Option<&Bound<'py, PyAny>>,
    dt: Option<&Bound<'py, PyAny>>,
    exact: Given<'py>,
) -> PyResult<PyPaperDesign> {
    let dt = optional_sample_time(dt)?;
    let v = vehicle_arg(vehicle)?;
    let rho = convert::optional_real("rho", rho)?;
    let exact = exact.flag("exact", false)?;
    let l = convert::lost(lost)?;
    let inner = errors::guard(|| checked(py.detach(move || an::paper_design(&v, l, rho, dt, exact))))?;
    Ok(PyPaperDesign { inner })
}

/// `propfail._core.analysis`: the functions of `propfail.analysis` (which documents them) and
/// their result classes.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(periodic_solution, m)?)?;
    m.add_function(wrap_pyfunction!(rho_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(input_map, m)?)?;
    m.add_function(wrap_pyfunction!(reduced_attitude_model, m)?)?;
    m.add_function(wrap_pyfunction!(model_difference, m)?)?;
    m.add_function(wrap_pyfunction!(coupling_constant, m)?)?;
    m.add_function(wrap_pyfunction!(controllability_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(controllability_rank, m)?)?;
    m.add_function(wrap_pyfunction!(controllable, m)?)?;
    m.add_function(wrap_pyfunction!(uncontrollable_conditions, m)?)?;
    m.add_function(wrap_pyfunction!(is_stabilisable, m)?)?;
    m.add_function(wrap_pyfunction!(extended_model, m)?)?;
    m.add_function(wrap_pyfunction!(solve_care, m)?)?;
    m.add_function(wrap_pyfunction!(solve_dare, m)?)?;
    m.add_function(wrap_pyfunction!(riccati_residual, m)?)?;
    m.add_function(wrap_pyfunction!(discretize, m)?)?;
    m.add_function(wrap_pyfunction!(lqr, m)?)?;
    m.add_function(wrap_pyfunction!(lqr_gain, m)?)?;
    m.add_function(wrap_pyfunction!(paper_costs, m)?)?;
    m.add_function(wrap_pyfunction!(paper_design, m)?)?;
    add_classes(m)?;
    m.add("PAPER_RHO", an::PAPER_RHO)?;
    m.add("PAPER_CONTROL_DT", an::PAPER_CONTROL_DT)?;
    Ok(())
}

/// The result classes (also at the top of `propfail._core`, the module they name).
pub fn add_classes(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPeriodicSolution>()?;
    m.add_class::<PyModelDifference>()?;
    m.add_class::<PyControllabilityConditions>()?;
    m.add_class::<PyLqrDesign>()?;
    m.add_class::<PyPaperDesign>()?;
    Ok(())
}
