//! Section III-V analysis: periodic solutions, linearisation, controllability, LQR synthesis.
//!
//! - [`periodic`]: the periodic solutions of Section III (any lost index), the rho sweep of Fig. 3.
//! - [`linear`]: the reduced-attitude model (26)-(35) and the exact Jacobian, controllability
//!   (37)-(42), the extended system with motor states (47)-(49).
//! - [`riccati`]: CARE / DARE solvers, zero-order-hold discretisation, LQR gains.
//! - [`presets`]: the paper's cost weights (V-D, V-E, V-F) and a complete LQR design per case.

pub mod check;
pub mod linear;
pub mod periodic;
pub mod presets;
pub mod riccati;
pub mod svd;

pub use linear::{
    controllability_conditions, controllability_matrix, controllability_rank, controllable, coupling,
    coupling_constant, coupling_constant_as_printed, exact_attitude_jacobian, extended_model, input_map,
    model_difference, numerical_rank, reduced_attitude_model, ControllabilityConditions, ModelDifference,
};
pub use periodic::{periodic_solution, rho_sweep, LossCase, PeriodicSolution, PAPER_RHO, RESIDUAL_TOL};
pub use presets::{paper_costs, paper_design, Design, PAPER_CONTROL_DT};
pub use riccati::{
    care_residual, dare_residual, discretize_zoh, eigenvalues, is_stabilisable, lqr, riccati_residual, solve_care,
    solve_dare, Lqr, RICCATI_TOL,
};
