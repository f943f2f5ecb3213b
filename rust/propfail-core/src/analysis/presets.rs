//! The paper's LQR cost weights (Sections V-D, V-E, V-F) on the extended system (47)-(49), and a
//! complete inner-loop design per loss case.

use crate::analysis::linear::{exact_attitude_jacobian, extended_model, reduced_attitude_model};
use crate::analysis::periodic::{periodic_solution, LossCase, PeriodicSolution};
use crate::analysis::riccati::{lqr, Lqr};
use crate::dynamics::RigidBody;
use crate::error::AnalysisError;
use crate::failure::LostSet;
use crate::vehicle::Vehicle;
use nalgebra::{DMatrix, DVector};

/// The paper's controller rate, 1 kHz (Section V-A).
pub const PAPER_CONTROL_DT: f64 = 1e-3;

/// (Q, R) for the extended state (p, q, n_x, n_y, motor states):
/// - one lost (V-D): 1 s^2/rad^2 on the rates, 20 on the primary-axis deviations, 0 on the two
///   motor states, R = I (N^-2);
/// - two lost (V-E): 0 on the rates, 1000 on n_x, 2 on n_y, 0 on the motor state, R = 0.75;
/// - three lost (V-F): 1 on the rates, 100 on the attitude, 0 on the motor state, R = 4.
pub fn paper_costs(lost: LostSet) -> Result<(DMatrix<f64>, DMatrix<f64>), AnalysisError> {
    let (q, r): (Vec<f64>, Vec<f64>) = match LossCase::from_lost(lost)? {
        LossCase::One { .. } => (vec![1.0, 1.0, 20.0, 20.0, 0.0, 0.0], vec![1.0, 1.0]),
        LossCase::TwoOpposing { .. } => (vec![0.0, 0.0, 1000.0, 2.0, 0.0], vec![0.75]),
        LossCase::Three { .. } => (vec![1.0, 1.0, 100.0, 100.0, 0.0], vec![4.0]),
    };
    Ok((DMatrix::from_diagonal(&DVector::from_vec(q)), DMatrix::from_diagonal(&DVector::from_vec(r))))
}

/// Everything of one inner-loop design.
#[derive(Clone, Debug)]
pub struct Design {
    pub solution: PeriodicSolution,
    /// Reduced-attitude model (4 x 4, 4 x m): the paper's, or the exact Jacobian.
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    /// Extended system (47)-(49).
    pub a_ext: DMatrix<f64>,
    pub b_ext: DMatrix<f64>,
    pub q: DMatrix<f64>,
    pub r: DMatrix<f64>,
    pub lqr: Lqr,
}

/// The paper's inner-loop LQR for `lost`: periodic solution (rho default 0.5 for one lost),
/// reduced-attitude model (`exact`: the exact Jacobian instead of (27)), extended system with the
/// vehicle's sigma_mot, the paper's costs, and a continuous (`dt = None`) or ZOH-discrete gain.
pub fn paper_design(
    vehicle: &Vehicle,
    lost: LostSet,
    rho: Option<f64>,
    dt: Option<f64>,
    exact: bool,
) -> Result<Design, AnalysisError> {
    if let Some(h) = dt {
        crate::analysis::check::sample_time(h)?;
    }
    let solution = periodic_solution(vehicle, lost, rho)?;
    let (a, b) = if exact {
        exact_attitude_jacobian(vehicle, &solution, RigidBody::Paper)?
    } else {
        reduced_attitude_model(vehicle, &solution)?
    };
    let (a_ext, b_ext) = extended_model(&a, &b, vehicle.sigma_mot)?;
    let (q, r) = paper_costs(lost)?;
    let lqr = lqr(&a_ext, &b_ext, &q, &r, dt)?;
    Ok(Design { solution, a, b, a_ext, b_ext, q, r, lqr })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::riccati::eigenvalues;

    #[test]
    fn costs_have_the_extended_dimensions() {
        let (q, r) = paper_costs(LostSet::PAPER_ONE).unwrap();
        assert_eq!((q.nrows(), r.nrows()), (6, 2));
        let (q, r) = paper_costs(LostSet::PAPER_TWO).unwrap();
        assert_eq!((q.nrows(), r.nrows(), q[(2, 2)], q[(3, 3)], r[(0, 0)]), (5, 1, 1000.0, 2.0, 0.75));
        let (q, r) = paper_costs(LostSet::PAPER_THREE).unwrap();
        assert_eq!((q.nrows(), r[(0, 0)]), (5, 4.0));
        assert!(paper_costs(LostSet::from_propellers(&[1, 2]).unwrap()).is_err());
    }

    #[test]
    fn gains_on_either_model_stabilise_the_exact_linearisation() {
        let v = Vehicle::paper();
        for lost in [LostSet::PAPER_ONE, LostSet::PAPER_TWO, LostSet::PAPER_THREE] {
            let exact = paper_design(&v, lost, None, None, true).unwrap();
            for use_exact in [false, true] {
                for dt in [None, Some(PAPER_CONTROL_DT)] {
                    let d = paper_design(&v, lost, None, dt, use_exact).unwrap();
                    let stable = match dt {
                        None => {
                            eigenvalues(&(&exact.a_ext - &exact.b_ext * &d.lqr.k)).unwrap().iter().all(|z| z.re < 0.0)
                        }
                        Some(h) => {
                            let (ad, bd) =
                                crate::analysis::riccati::discretize_zoh(&exact.a_ext, &exact.b_ext, h).unwrap();
                            eigenvalues(&(&ad - &bd * &d.lqr.k)).unwrap().iter().all(|z| z.norm() < 1.0)
                        }
                    };
                    assert!(stable, "{lost:?} exact={use_exact} dt={dt:?}");
                }
            }
        }
    }
}
