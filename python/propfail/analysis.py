"""The paper's analysis (Sections III-V), computed in Rust (`propfail_core::analysis`).

Periodic solutions (Section III), the reduced-attitude linearisation (Section IV) and its
controllability, the extended system with motor states (V-C), and CARE / DARE / LQR synthesis
with the paper's cost weights (V-D, V-E, V-F).

Conventions (see ``docs/conventions.md``): propellers are numbered 1..4 as in Fig. 2 (1 at +x,
2 at +y, 3 at -x, 4 at -y); propellers 1 and 3 spin with negative speed; the reduced-attitude
state is ``s = (p, q, n_x, n_y)`` (rad/s, rad/s, -, -); inputs ``u`` are force deviations (N)
mapped to the propellers by :func:`input_map`. SI units throughout.

Example::

    import propfail
    from propfail import analysis as an

    v = propfail.Vehicle.paper()
    sol = an.periodic_solution(v, (2, 4))
    A, B = an.reduced_attitude_model(v, sol)
    Ae, Be = an.extended_model(v, A, B)
    Q, R = an.paper_costs((2, 4))
    K = an.lqr_gain(Ae, Be, Q, R, dt=1e-3)
"""

from __future__ import annotations

from typing import Any, Iterable, Sequence

import numpy as np

from . import _core
from ._arguments import flag as _flag
from ._arguments import real_number as _real
from ._core import ControllabilityConditions, LqrDesign, ModelDifference, PaperDesign, PeriodicSolution, Vehicle

__all__ = [
    "PAPER_RHO",
    "PAPER_CONTROL_DT",
    "PeriodicSolution",
    "periodic_solution",
    "rho_sweep",
    "reduced_attitude_model",
    "model_difference",
    "input_map",
    "coupling_constant",
    "controllability_matrix",
    "controllability_rank",
    "controllable",
    "ControllabilityConditions",
    "ModelDifference",
    "uncontrollable_conditions",
    "is_stabilisable",
    "extended_model",
    "solve_care",
    "solve_dare",
    "riccati_residual",
    "discretize",
    "lqr",
    "lqr_gain",
    "paper_costs",
    "LqrDesign",
    "PaperDesign",
    "paper_design",
]

#: The paper's choice rho = f2 / f1 for one lost propeller (Section V-D).
PAPER_RHO: float = _core.PAPER_RHO
#: The paper's attitude-controller period (s): 1 kHz (Section V-A).
PAPER_CONTROL_DT: float = _core.PAPER_CONTROL_DT


# Results are frozen core classes (`propfail._core`), passed back into the core as they are:
# `PeriodicSolution` (lost, rho, forces, propeller_speeds, omega_body, primary_axis, epsilon,
# total_thrust, yaw_rate, period, radius, within_limits, residual, omega_norm, omega_sum,
# check(vehicle)), `ModelDifference`, `ControllabilityConditions`, `LqrDesign`, `PaperDesign`.


# ----------------------------------------------------------------------------- validation


def _vehicle(v: Any) -> Vehicle:
    if not isinstance(v, Vehicle):
        raise TypeError(f"vehicle: expected propfail.Vehicle, got {type(v).__name__}")
    return v


def _mat(name: str, x: Any, shape: tuple[int | None, int | None] | None = None) -> np.ndarray:
    """A float64 2-D array; `shape` entries None mean any size. ValueError names `name`."""
    if np.iscomplexobj(x):
        raise TypeError(f"{name}: expected a real array, got a complex one (its imaginary part would be lost)")
    if isinstance(x, (str, bytes)) or (isinstance(x, np.ndarray) and x.dtype.kind not in "biuf"):
        raise TypeError(f"{name}: expected a real 2-D array, got {getattr(x, 'dtype', type(x).__name__)}")
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a real 2-D array, got {type(x).__name__}") from None
    if a.ndim != 2:
        want = "2-D" if shape is None else f"shape {_fmt(shape)}"
        raise ValueError(f"{name}: expected a {want} array, got shape {a.shape}")
    if shape is not None:
        for got, want in zip(a.shape, shape):
            if want is not None and got != want:
                raise ValueError(f"{name}: expected shape {_fmt(shape)}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains NaN or infinity")
    return np.ascontiguousarray(a)


def _fmt(shape: tuple[int | None, int | None]) -> str:
    return "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"


def _ab(A: Any, B: Any) -> tuple[np.ndarray, np.ndarray]:
    A = _mat("A", A)
    n = A.shape[0]
    if A.shape != (n, n) or n == 0:
        raise ValueError(f"A: expected a square (n, n) array, got shape {A.shape}")
    B = _mat("B", B)
    if B.shape[0] != n or B.shape[1] == 0:
        raise ValueError(f"B: expected shape ({n}, m) to match A {A.shape}, got {B.shape}")
    return A, B


def _abqr(A: Any, B: Any, Q: Any, R: Any) -> tuple[np.ndarray, ...]:
    A, B = _ab(A, B)
    n, m = B.shape
    Q = _mat("Q", Q, (n, n))
    R = _mat("R", R, (m, m))
    return A, B, Q, R


def _opt_real(name: str, x: Any) -> float | None:
    return None if x is None else _real(name, x)


def _positive_dt(dt: Any) -> float:
    dt = _real("dt", dt)
    if not np.isfinite(dt) or dt <= 0:
        raise ValueError(f"dt: must be finite and > 0 s, got {dt}")
    return dt


def _solution(sol: Any) -> PeriodicSolution:
    if not isinstance(sol, PeriodicSolution):
        raise TypeError(f"solution: expected propfail.analysis.PeriodicSolution, got {type(sol).__name__}")
    return sol


# ----------------------------------------------------------------------------- Section III


def periodic_solution(vehicle: Vehicle, lost: Sequence[int], rho: float | None = None) -> PeriodicSolution:
    """The relaxed-hover periodic solution of Section III.

    Args:
        vehicle: a :class:`propfail.Vehicle`.
        lost: lost propellers (1..4): one (any), two opposing ``(1, 3)`` or ``(2, 4)``, or three.
        rho: for one lost propeller, ``f_opposite / f_side`` with the two side propellers at equal
            force (``f2 / f1`` with ``f1 = f3`` for the paper's propeller 4 lost); default
            :data:`PAPER_RHO` (0.5). Must be None for two or three lost. rho < 2 follows the branch
            continuing from rho = 0, rho > 2 the one continuing from rho -> infinity.

    Raises:
        ValueError: unsupported lost set (two adjacent, none, four), bad rho, or no solution
            (rho = 2, where r = 0 and n_z = 0; gamma = 0; kappa_tau = 0).
        RuntimeError: the Newton iteration did not reach its residual tolerance.
    """
    return _core.analysis_periodic_solution(_vehicle(vehicle), lost, _opt_real("rho", rho))


def rho_sweep(vehicle: Vehicle, rhos: Iterable[float], lost: Sequence[int] = (4,)) -> list[PeriodicSolution | None]:
    """Periodic solutions for one lost propeller over `rhos` (Fig. 3), with continuation (warm
    starts) between consecutive points on the same side of rho = 2. Points without a solution
    (rho = 2) are ``None``."""
    rhos = [_real("rhos", r) for r in rhos]
    out = _core.analysis_rho_sweep(_vehicle(vehicle), lost, rhos)
    return [d if isinstance(d, PeriodicSolution) else None for d in out]


# ----------------------------------------------------------------------------- Section IV


def input_map(lost: Sequence[int]) -> np.ndarray:
    """The (4, m) map M from inputs u (N) to propeller-force deviations: delta f = M u.

    One lost (m = 2): u1 = differential force of the equal side pair (higher-numbered minus
    lower-numbered), u2 = deviation of the opposite propeller, total thrust held (31); for
    propeller 4 lost: f2 = f2bar + u2, f1 = (f_sum - f2 - u1)/2, f3 = (f_sum - f2 + u1)/2.
    Two lost (m = 1): f1 = (f_sum - u1)/2, f3 = (f_sum + u1)/2 (36). Three lost (m = 1): (29) with
    the missing propeller at zero force, i.e. f = fbar - u1 (B then has the form of (35))."""
    return _core.analysis_input_map(lost)


def reduced_attitude_model(vehicle: Vehicle, solution: PeriodicSolution, exact: bool = False,
                           rigid_body: str = "paper") -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the reduced-attitude model about `solution`, state (p, q, n_x, n_y).

    ``exact=False``: the paper's (26)-(28) with B of (33) (one lost, B (4, 2)), (35) (two lost,
    (4, 1)) or its single-propeller form, using the corrected a-bar (I_xx^B denominator,
    erratum 3). ``exact=True``: a central-difference Jacobian of the full nonlinear attitude
    dynamics (the simulator's omega_dot with `rigid_body` 'paper' or 'exact', and n_dot =
    -omega x n) with n_z eliminated by |n| = 1 and r held at r-bar; the input changes the
    propeller speeds and hence the gyroscopic term. Units: A in 1/s, B in rad/(s^2 N) (rows 1-2).
    """
    if not isinstance(rigid_body, str):
        raise TypeError(f"rigid_body: expected 'paper' or 'exact', got {type(rigid_body).__name__}")
    return _core.analysis_reduced_attitude_model(_vehicle(vehicle), _solution(solution), _flag("exact", exact), rigid_body)


def model_difference(vehicle: Vehicle, solution: PeriodicSolution) -> ModelDifference:
    """How far the paper's (A, B) is from the exact Jacobian (a `ModelDifference`): relative Frobenius differences
    ``a_relative``, ``b_relative``, largest entry differences over the largest entry
    ``a_max_entry``, ``b_max_entry``, and the largest relative change of a single non-zero entry
    ``a_max_entry_relative``, ``b_max_entry_relative``."""
    return _core.analysis_model_difference(_vehicle(vehicle), _solution(solution))


def coupling_constant(vehicle: Vehicle, r_bar: float, omega_sum: float, as_printed: bool = False) -> float:
    """a-bar of (28) (rad/s): ((I_xx^T - I_zz^T) r - I_zz^P omega_sum) / I_xx^B (corrected,
    erratum 3); ``as_printed=True`` divides by I_zz^B as (28) prints."""
    r, w = _real("r_bar", r_bar), _real("omega_sum", omega_sum)
    for name, v in (("r_bar", r), ("omega_sum", w)):
        if not np.isfinite(v):
            raise ValueError(f"{name}: must be finite, got {v}")
    return float(_core.analysis_coupling_constant(_vehicle(vehicle), r, w, _flag("as_printed", as_printed)))


def controllability_matrix(A: Any, B: Any) -> np.ndarray:
    """[B, AB, ..., A^(n-1) B], shape (n, n m)."""
    A, B = _ab(A, B)
    return _core.analysis_controllability_matrix(A, B)


def controllability_rank(A: Any, B: Any, tol: float | None = None) -> int:
    """Rank of the controllability matrix by SVD. Default tolerance: max(n, n m) * sigma_max *
    eps on the column-balanced matrix (blocks A^k B scaled by 1/|A|^k, a change of units that
    leaves the rank unchanged); an explicit `tol` applies to the raw matrix's singular values."""
    A, B = _ab(A, B)
    return int(_core.analysis_controllability_rank(A, B, _opt_real("tol", tol)))


def controllable(A: Any, B: Any) -> bool:
    """Whether (A, B) is controllable (full :func:`controllability_rank`)."""
    A, B = _ab(A, B)
    return controllability_rank(A, B) == A.shape[0]


def uncontrollable_conditions(vehicle: Vehicle, solution: PeriodicSolution) -> ControllabilityConditions:
    """The paper's analytic conditions at `solution` (Section IV), a `ControllabilityConditions`:

    - ``inputs``: 2 for one lost (controllable iff l != 0 and n_z != 0), 1 otherwise;
    - ``a_bar`` (corrected (28)), ``a_bar_as_printed``, ``r_bar``, ``n_z``, ``omega_sum``,
      ``l_over_ixx`` (rad/s, rad/s, -, rad/s, 1/(kg m));
    - ``determinant_37``: a r n_z^2 (a + r)^2 (l/I_xx^B)^4 (single input; |det C|), else None;
    - ``condition_a_zero`` = I_xx^B a-bar = (I_xx^T - I_zz^T) r - I_zz^P omega_sum (kg m^2/s):
      zero is (39) for two lost and the sign-corrected (41) for three lost (erratum 4);
    - ``condition_a_plus_r_zero`` = I_xx^B (a-bar + r-bar): zero is (40) / corrected (42);
    - ``controllable``: the verdict of these conditions.
    """
    return _core.analysis_controllability_conditions(_vehicle(vehicle), _solution(solution))


def is_stabilisable(A: Any, B: Any, discrete: bool = False) -> bool:
    """PBH test on the eigenvalues of A outside the open left half plane (unit disc if
    `discrete`)."""
    A, B = _ab(A, B)
    return bool(_core.analysis_is_stabilisable(A, B, _flag("discrete", discrete)))


def extended_model(vehicle_or_sigma: Vehicle | float, A: Any, B: Any) -> tuple[np.ndarray, np.ndarray]:
    """The extended system (47)-(49) with first-order motor states:
    A_e = [[A, B], [0, -I/sigma_mot]], B_e = [0; I/sigma_mot]. The first argument is a Vehicle
    (its ``sigma_mot``, s) or sigma_mot itself (s, > 0)."""
    sigma = vehicle_or_sigma.sigma_mot if isinstance(vehicle_or_sigma, Vehicle) else _real("sigma_mot", vehicle_or_sigma)
    if not (np.isfinite(sigma) and sigma > 0 and np.isfinite(1.0 / sigma)):
        raise ValueError(f"sigma_mot: must be finite and > 0 s (with a finite 1 / sigma_mot), got {sigma}")
    A, B = _ab(A, B)
    return _core.analysis_extended_model(A, B, sigma)


# ----------------------------------------------------------------------------- Section V


def solve_care(A: Any, B: Any, Q: Any, R: Any) -> np.ndarray:
    """Stabilising P of A^T P + P A - P B R^-1 B^T P + Q = 0 (as
    ``scipy.linalg.solve_continuous_are``): matrix-sign-function method on the Hamiltonian plus
    Newton-Kleinman refinement. Q symmetric (n, n), R symmetric positive definite (m, m).

    Raises ValueError (bad shapes/values, or not stabilisable: the message says so), and
    RuntimeError if the residual check fails."""
    return _core.analysis_solve_care(*_abqr(A, B, Q, R))


def solve_dare(A: Any, B: Any, Q: Any, R: Any) -> np.ndarray:
    """Stabilising P of A^T P A - P - A^T P B (R + B^T P B)^-1 B^T P A + Q = 0 (as
    ``scipy.linalg.solve_discrete_are``): structure-preserving doubling plus Newton-Hewer
    refinement. Errors as :func:`solve_care`."""
    return _core.analysis_solve_dare(*_abqr(A, B, Q, R))


def riccati_residual(A: Any, B: Any, Q: Any, R: Any, P: Any, discrete: bool = False) -> float:
    """Relative residual |Ric(P)|_F / (sum of the terms' norms) of the CARE (or DARE)."""
    A, B, Q, R = _abqr(A, B, Q, R)
    P = _mat("P", P, (A.shape[0], A.shape[0]))
    res = float(_core.analysis_riccati_residual(A, B, Q, R, P, _flag("discrete", discrete)))
    if not np.isfinite(res):
        raise ValueError("P: the residual overflows for matrices of this scale (scale A, B, Q, R, P down)")
    return res


def discretize(A: Any, B: Any, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation (A_d, B_d) at sample time `dt` (s) via the matrix
    exponential of [[A, B], [0, 0]] dt."""
    A, B = _ab(A, B)
    return _core.analysis_discretize(A, B, _positive_dt(dt))


def lqr(A: Any, B: Any, Q: Any, R: Any, dt: float | None = None) -> LqrDesign:
    """LQR for the continuous-time pair (A, B). ``dt=None``: K = R^-1 B^T P (CARE). Otherwise
    (A, B) is discretised by zero-order hold at `dt` (s) and K = (R + B_d^T P B_d)^-1 B_d^T P A_d
    (DARE) with the same Q and R per step (scaling Q and R together does not change K)."""
    A, B, Q, R = _abqr(A, B, Q, R)
    return _core.analysis_lqr(A, B, Q, R, None if dt is None else _positive_dt(dt))


def lqr_gain(A: Any, B: Any, Q: Any, R: Any, dt: float | None = None) -> np.ndarray:
    """The gain K of :func:`lqr` (u = -K x), shape (m, n)."""
    return np.array(lqr(A, B, Q, R, dt).K)


def paper_costs(lost: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
    """(Q, R) of the paper for the extended state (p, q, n_x, n_y, motor states):
    one lost (V-D) Q = diag(1, 1, 20, 20, 0, 0), R = I_2; two lost (V-E)
    Q = diag(0, 0, 1000, 2, 0), R = 0.75; three lost (V-F) Q = diag(1, 1, 100, 100, 0), R = 4.
    Units: s^2/rad^2 on rates, 1 on n, N^-2 on inputs."""
    return _core.analysis_paper_costs(lost)


def paper_design(vehicle: Vehicle, lost: Sequence[int], rho: float | None = None, dt: float | None = None,
                 exact: bool = False) -> PaperDesign:
    """The paper's complete inner-loop design for `lost`, computed in the core: a `PaperDesign`
    with ``solution``, ``A``, ``B`` (reduced model; exact Jacobian if `exact`), ``Ae``, ``Be``
    (extended system with the vehicle's sigma_mot), ``Q``, ``R`` (:func:`paper_costs`) and ``lqr``
    (:class:`LqrDesign`, continuous if `dt` is None, else ZOH-discrete at `dt`)."""
    dt = None if dt is None else _positive_dt(dt)
    return _core.analysis_paper_design(_vehicle(vehicle), lost, _opt_real("rho", rho), dt, _flag("exact", exact))
