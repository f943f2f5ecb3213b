//! The three-lost spin-up (propellers 2-4 lost) as a batched controller: per env, full thrust,
//! minimum thrust, then a searched law a = tanh(u(phi) / 2) on propeller 1 whose weights may
//! vary in time and shift by readings of the vehicle in the burst, and the latched hand-over to
//! the paper's LQR ([`LqrController`](super::LqrController)) near the periodic solution.
//!
//! - [`law`]: one law's numbers ([`SpinUpLaw`]) and the row an env flies ([`LawRow`]).
//! - [`readings`]: the features phi and the thrust and inertia readings.
//! - [`controller`]: [`SpinUpController`], the batch's memory, with per-env laws (a search
//!   population or a schedule by start regime and inertia band).
//! - [`flight`]: model flights of a population on a [`BatchEnv`](crate::env::BatchEnv) to a
//!   horizon, the figures a planner costs them by.
//!
//! The Python package's `SpinUpPolicy` is a thin wrapper of this; its numpy implementation is
//! the reference the arithmetic follows, operation for operation.

pub mod controller;
pub mod flight;
pub mod law;
pub mod readings;

pub use controller::{Assignment, EnvMemory, Handover, Hold, SpinUpController, SpinUpSettings, ARREST_VZ, FALL_VZ};
pub use flight::{Flights, TailRule};
pub use law::{n_weights, LawRow, SpinUpLaw, ADAPT_S, L_UP, N_ADAPT, N_FEATURES};
