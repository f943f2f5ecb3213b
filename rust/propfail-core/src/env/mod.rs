//! The reinforcement-learning task on top of the dynamics: start distribution, reward,
//! termination, and the batched environment.

mod batch;
mod config;
mod reset;
mod slot;

pub use batch::{Autoreset, BatchEnv, EnvOutput};
pub use config::{Ground, PeriodicStart, RewardWeights, StartDistribution, StartMode, TaskConfig};
pub use slot::{Obs, Reason, Slot, StepResult, OBS_DIM};
