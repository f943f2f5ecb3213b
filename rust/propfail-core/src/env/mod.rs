//! The reinforcement-learning task on top of the dynamics: start distribution, reward,
//! termination, and the batched environment.

mod batch;
mod config;
mod flight;
mod normal;
pub mod obs;
pub mod realism;
mod reset;
mod slot;
pub mod spec;

pub use batch::{Autoreset, BatchEnv, EnvOutput};
pub use config::{limits, Ground, PeriodicStart, RewardWeights, StartDistribution, StartMode, TaskConfig};
pub use obs::{Obs, OBS_DIM};
pub use slot::{Reason, Slot, SlotState, StepResult};
pub use spec::{EnvSpec, GroundKind, Named, ParamDoc, StartKind, PARAMETERS, REWARD_PARAMETERS};
