//! N environments in one contiguous vector, stepped in parallel with rayon.
//!
//! Every env owns its state and random stream and is stepped by the same [`Slot::step`], so the
//! results do not depend on the thread count, the batch size or the env's neighbours.

use super::config::TaskConfig;
use super::slot::{Obs, Slot, SlotState, StepResult, OBS_DIM};
use crate::error::ParamError;
use rayon::prelude::*;
use std::sync::Arc;

/// Gymnasium 1.x autoreset modes (`gymnasium.vector.AutoresetMode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Autoreset {
    /// A finished env is reset on the *next* step, which returns its first observation with
    /// reward 0 and no termination (gymnasium's default).
    NextStep,
    /// A finished env is reset in the same step; its last observation is kept as `final_obs`.
    SameStep,
    /// Never reset automatically; the caller resets with a mask.
    Disabled,
}

/// Per-env outcome of one batched step.
#[derive(Clone, Copy, Debug, Default)]
pub struct EnvOutput {
    pub obs: Obs,
    pub result: StepResult,
    /// Whether this env was reset instead of stepped (NextStep) or after stepping (SameStep).
    pub reset: bool,
    /// The observation that ended the episode (SameStep only, when `reset`).
    pub final_obs: Obs,
}

/// Batches smaller than this are stepped on the calling thread: rayon's fork-join costs more
/// than a few envs' worth of physics.
const PARALLEL_MIN: usize = 64;
/// Envs per rayon task.
const CHUNK: usize = 32;

pub struct BatchEnv {
    cfg: TaskConfig,
    slots: Vec<Slot>,
    out: Vec<EnvOutput>,
    pool: Option<Arc<rayon::ThreadPool>>,
}

impl BatchEnv {
    /// `seed` seeds env i's stream with `seed + i` (as gymnasium's vector envs do), so env i of
    /// a batch equals a single env seeded with `seed + i`. `threads`: `None` uses rayon's global
    /// pool, `Some(k)` a private pool of k threads.
    pub fn new(cfg: TaskConfig, num_envs: usize, seed: u64, threads: Option<usize>) -> Result<Self, ParamError> {
        cfg.validate()?;
        if num_envs == 0 || num_envs > super::config::limits::MAX_NUM_ENVS {
            return Err(ParamError::new(
                "num_envs",
                format!("must be in 1..={}, got {num_envs}", super::config::limits::MAX_NUM_ENVS),
            ));
        }
        let pool = match threads {
            None => None,
            Some(0) => return Err(ParamError::new("num_threads", "must be >= 1")),
            Some(k) => Some(Arc::new(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(k)
                    .build()
                    .map_err(|e| ParamError::new("num_threads", e.to_string()))?,
            )),
        };
        let slots = (0..num_envs).map(|i| Slot::new(&cfg, seed.wrapping_add(i as u64))).collect();
        Ok(BatchEnv { cfg, slots, out: vec![EnvOutput::default(); num_envs], pool })
    }

    pub fn config(&self) -> &TaskConfig {
        &self.cfg
    }

    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }

    pub fn slots(&self) -> &[Slot] {
        &self.slots
    }

    pub fn slot_mut(&mut self, i: usize) -> Result<&mut Slot, ParamError> {
        let n = self.slots.len();
        self.slots.get_mut(i).ok_or_else(|| ParamError::new("env_index", format!("must be in 0..{n}, got {i}")))
    }

    /// Resets the envs selected by `mask` (all when `None`). With `seed`, env i restarts its
    /// stream from `seed + i`; without, it continues it.
    pub fn reset(&mut self, seed: Option<u64>, mask: Option<&[bool]>) -> Result<(), ParamError> {
        if let Some(m) = mask {
            if m.len() != self.slots.len() {
                return Err(ParamError::new("mask", format!("expected length {}, got {}", self.slots.len(), m.len())));
            }
        }
        for (i, slot) in self.slots.iter_mut().enumerate() {
            if mask.is_none_or(|m| m[i]) {
                slot.reset(&self.cfg, seed.map(|s| s.wrapping_add(i as u64)));
            }
        }
        Ok(())
    }

    /// Resets the envs selected by `mask` (all when `None`), env i from its own `seeds[i]`
    /// (`None`: continue its stream). Everything is checked before any env changes.
    pub fn reset_each(&mut self, seeds: &[Option<u64>], mask: Option<&[bool]>) -> Result<(), ParamError> {
        let n = self.slots.len();
        if seeds.len() != n {
            return Err(ParamError::new("seed", format!("expected {n} seeds, got {}", seeds.len())));
        }
        if let Some(m) = mask {
            if m.len() != n {
                return Err(ParamError::new("mask", format!("expected length {n}, got {}", m.len())));
            }
        }
        for (i, slot) in self.slots.iter_mut().enumerate() {
            if mask.is_none_or(|m| m[i]) {
                slot.reset(&self.cfg, seeds[i]);
            }
        }
        Ok(())
    }

    /// Replaces every env's state (as from [`Slot::snapshot`]); checked before any change.
    pub fn restore(&mut self, states: &[SlotState]) -> Result<(), ParamError> {
        if states.len() != self.slots.len() {
            return Err(ParamError::new(
                "state",
                format!("expected {} env states, got {}", self.slots.len(), states.len()),
            ));
        }
        let restored: Vec<Slot> = states.iter().map(|s| Slot::restore(&self.cfg, s)).collect::<Result<_, _>>()?;
        self.slots = restored;
        Ok(())
    }

    /// Current observations into `obs` (num_envs x 26).
    pub fn observe_into(&self, obs: &mut [f32]) {
        for (slot, o) in self.slots.iter().zip(obs.chunks_exact_mut(OBS_DIM)) {
            o.copy_from_slice(&slot.observe_with(&self.cfg));
        }
    }

    /// Checks a batch of normalised actions (num_envs x 4) before anything is stepped, so a bad
    /// action leaves every env unchanged.
    pub fn check_actions(&self, actions: &[f64]) -> Result<(), ParamError> {
        let n = self.slots.len();
        if actions.len() != n * 4 {
            return Err(ParamError::new("action", format!("expected shape ({n}, 4), got {} values", actions.len())));
        }
        if let Some(k) = actions.iter().position(|a| !a.is_finite()) {
            return Err(ParamError::new(
                "action",
                format!("must be finite (NaN/inf at env {}, motor {}: {})", k / 4, k % 4, actions[k]),
            ));
        }
        Ok(())
    }

    /// Steps every env one control period. Results are in [`BatchEnv::outputs`].
    pub fn step(&mut self, actions: &[f64], mode: Autoreset) -> Result<&[EnvOutput], ParamError> {
        self.check_actions(actions)?;
        let cfg = &self.cfg;
        let work = |slots: &mut [Slot], acts: &[f64], outs: &mut [EnvOutput]| {
            for ((slot, a), out) in slots.iter_mut().zip(acts.chunks_exact(4)).zip(outs.iter_mut()) {
                *out = step_one(cfg, slot, [a[0], a[1], a[2], a[3]], mode);
            }
        };
        if self.slots.len() < PARALLEL_MIN {
            work(&mut self.slots, actions, &mut self.out);
        } else {
            let par = |slots: &mut Vec<Slot>, outs: &mut Vec<EnvOutput>| {
                slots
                    .par_chunks_mut(CHUNK)
                    .zip(actions.par_chunks(CHUNK * 4))
                    .zip(outs.par_chunks_mut(CHUNK))
                    .for_each(|((s, a), o)| work(s, a, o));
            };
            match &self.pool {
                Some(pool) => pool.install(|| par(&mut self.slots, &mut self.out)),
                None => par(&mut self.slots, &mut self.out),
            }
        }
        Ok(&self.out)
    }

    pub fn outputs(&self) -> &[EnvOutput] {
        &self.out
    }
}

fn step_one(cfg: &TaskConfig, slot: &mut Slot, action: [f64; 4], mode: Autoreset) -> EnvOutput {
    let mut out = EnvOutput::default();
    if mode == Autoreset::NextStep && slot.done {
        slot.reset(cfg, None);
        out.obs = slot.observe_with(cfg);
        out.reset = true;
        return out;
    }
    out.result = slot.step(cfg, &action);
    out.obs = slot.observe_with(cfg);
    if mode == Autoreset::SameStep && slot.done {
        out.final_obs = out.obs;
        slot.reset(cfg, None);
        out.obs = slot.observe_with(cfg);
        out.reset = true;
    }
    out
}
