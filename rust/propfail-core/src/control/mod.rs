//! The paper's cascaded controller (Section V) as a batched policy: observation in, normalised
//! motor commands out.
//!
//! - Outer loop (44)-(46) at `outer_hz` (paper: 50 Hz): desired acceleration of a second-order
//!   system, giving the desired primary axis n_des and total thrust f_sum.
//! - Inner loop: LQR on the reduced attitude extended with motor states (47)-(49), run at the
//!   policy's rate; gains from `analysis` (continuous, or discrete at the control period).
//! - Inputs to forces by (29)-(31) / (36) (the symmetric split of docs/conventions.md), saturated.
//! - Spin-up: with one lost (and two lost from rest), the two opposing propellers first build
//!   yaw rate; the LQR takes over once |omega| exceeds a threshold (paper: 10 rad/s).
//! - [`spinup`]: the searched three-lost spin-up from a hover, handing over to this LQR.
//! - `recovery` flies the whole flight around it: a healthy hover LQR, a residual `detector`
//!   that identifies a lost set, and the switch to this controller for it.
//! - [`indi`]: incremental nonlinear dynamic inversion after Sun et al. (T-RO 2021), the second
//!   classical baseline, with `recovery`'s detector.
//! - [`network`]: a trained network policy (with its feature map, [`features`]).

mod design;
pub mod detector;
pub mod features;
pub mod indi;
pub mod network;
mod policy;
mod recovery;
mod recovery_memory;
pub mod spinup;

pub use design::{LqrDesign, LqrOptions};
pub use features::{FeatureSettings, HistoryFeatures};
pub use indi::{IndiController, IndiSettings, IndiState};
pub use network::{Activation, Dense, Handover, Mlp, NetworkPolicy, Normalizer, Residual, Scratch};
pub use policy::{ControllerState, LqrController};
pub use recovery::{check_obs, RecoveryController, RecoverySettings, RecoveryState};
