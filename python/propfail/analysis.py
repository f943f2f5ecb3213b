"""The paper's analysis (Sections III-V), computed in Rust (`propfail_core::analysis`, bound as
`propfail._core.analysis`, which checks every argument): this module re-exports it.

Periodic solutions (Section III), the reduced-attitude linearisation (Section IV) and its
controllability, the extended system with motor states (V-C), and CARE / DARE / LQR synthesis
with the paper's cost weights (V-D, V-E, V-F).

Conventions (see ``docs/conventions.md``): propellers are numbered 1..4 as in Fig. 2 (1 at +x,
2 at +y, 3 at -x, 4 at -y); propellers 1 and 3 spin with negative speed; the reduced-attitude
state is ``s = (p, q, n_x, n_y)`` (rad/s, rad/s, -, -); inputs ``u`` are force deviations (N)
mapped to the propellers by :func:`input_map`. SI units throughout. A wrong type is a
TypeError, a wrong value a ValueError, each naming the argument; a numerical method that misses
its tolerance is a :class:`propfail.ConvergenceError` (a ValueError).

Constants: :data:`PAPER_RHO`, the paper's choice rho = f2 / f1 = 0.5 for one lost propeller
(Section V-D); :data:`PAPER_CONTROL_DT`, the paper's attitude-controller period, 1e-3 s (V-A).

Results are frozen core classes, passed back into the functions as they are:
`PeriodicSolution` (lost, rho, forces, propeller_speeds, omega_body, primary_axis, epsilon,
total_thrust, yaw_rate, period, radius, within_limits, residual, omega_norm, omega_sum,
check(vehicle)), `ModelDifference`, `ControllabilityConditions`, `LqrDesign`, `PaperDesign`.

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

from ._core.analysis import (
    PAPER_CONTROL_DT,
    PAPER_RHO,
    ControllabilityConditions,
    LqrDesign,
    ModelDifference,
    PaperDesign,
    PeriodicSolution,
    controllability_matrix,
    controllability_rank,
    controllable,
    coupling_constant,
    discretize,
    extended_model,
    input_map,
    is_stabilisable,
    lqr,
    lqr_gain,
    model_difference,
    paper_costs,
    paper_design,
    periodic_solution,
    reduced_attitude_model,
    rho_sweep,
    riccati_residual,
    solve_care,
    solve_dare,
    uncontrollable_conditions,
)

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
