//! propfail-core: a quadrocopter that has lost one, two (opposing) or three propellers, after
//! Mueller & D'Andrea, "Stability and control of a quadrocopter despite the complete loss of
//! one, two, or three propellers", ICRA 2014. Pure Rust, no Python.
//!
//! - [`vehicle`]: parameters (Section V-A) and geometry.
//! - [`failure`]: which propellers are lost.
//! - [`dynamics`], [`integrator`]: Section II's equations of motion and RK4.
//! - [`kernel`]: the right-hand side and RK4 step generic over a lane type (1 or 4 vehicles).
//! - [`env`]: the batched simulator with start distribution, reward and termination.

pub mod analysis;
pub mod control;
pub mod dynamics;
pub mod env;
pub mod error;
pub mod failure;
pub mod integrator;
pub mod kernel;
pub mod vehicle;

pub use error::{AnalysisError, ParamError};
pub use failure::LostSet;
pub use vehicle::{Vehicle, VEHICLE_FIELDS, VEHICLE_PRESETS};
