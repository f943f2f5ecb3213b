//! N environments in one contiguous vector, stepped in parallel with rayon.
//!
//! Every env owns its state and random stream, so the results do not depend on the thread
//! count, the batch size or the env's neighbours. Within a rayon task, envs whose control step
//! has no failure event and whose models have the same [`Variant`] are stepped four or eight at
//! a time by the lane kernel ([`kernel::advance`]; with a delay line [`kernel::advance_planned`]);
//! the rest, and any group in which a vehicle reaches the ground or diverges, by the scalar one.
//! Both are the same arithmetic ([`crate::kernel`]), so env i of a batch gives exactly the bits
//! of a single env with the same seed, on every path.

use super::config::TaskConfig;
use super::flight::{Flight, SubstepPlan, PLAN};
use super::slot::{Obs, Reason, Slot, SlotState, StepResult, OBS_DIM};
use crate::dynamics::{speed_commands, State};
use crate::error::ParamError;
use crate::failure::LostSet;
use crate::kernel::{self, Consts, Isa, LaneRun, Lanes, PlanRun, Variant};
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
/// Envs per rayon task (and per lane grouping).
const CHUNK: usize = 64;

pub struct BatchEnv {
    cfg: TaskConfig,
    slots: Vec<Slot>,
    out: Vec<EnvOutput>,
    pool: Option<Arc<rayon::ThreadPool>>,
    /// Instruction set of the lane kernel (2, 4 or 8 lanes); `None` steps every env with the scalar kernel.
    isa: Option<Isa>,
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
        // Every per-env buffer is counted and capped before anything is allocated, and each
        // allocation is fallible: too much memory is an error, never an abort.
        let per_env = cfg.bytes_per_env();
        let cap = super::config::limits::MAX_BATCH_BYTES;
        if num_envs.saturating_mul(per_env) > cap {
            return Err(ParamError::out_of_memory(
                "num_envs",
                format!(
                    "{num_envs} envs of this task need {} bytes ({per_env} bytes per env: delay lines of {} and {} \
                     physics steps); at most {cap} bytes (MAX_BATCH_BYTES), so at most {} envs",
                    num_envs.saturating_mul(per_env),
                    cfg.realism.obs_delay,
                    cfg.realism.action_delay,
                    cap / per_env
                ),
            ));
        }
        let oom = |what: &str, e: std::collections::TryReserveError| {
            ParamError::out_of_memory("num_envs", format!("cannot allocate {what} of {num_envs} envs: {e}"))
        };
        let mut slots = Vec::new();
        slots.try_reserve_exact(num_envs).map_err(|e| oom("the states", e))?;
        for i in 0..num_envs {
            slots.push(Slot::try_new(&cfg, seed.wrapping_add(i as u64))?);
        }
        let mut out = Vec::new();
        out.try_reserve_exact(num_envs).map_err(|e| oom("the outputs", e))?;
        out.resize(num_envs, EnvOutput::default());
        Ok(BatchEnv { cfg, slots, out, pool, isa: Some(kernel::best_isa()) })
    }

    /// The kernel used for groups of four envs: `Some(isa)` (the default is the best this CPU
    /// has), or `None` for the scalar kernel only. The results are the same bits either way;
    /// this exists for tests and benchmarks.
    pub fn set_isa(&mut self, isa: Option<Isa>) {
        self.isa = isa;
    }

    pub fn isa(&self) -> Option<Isa> {
        self.isa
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
        let isa = self.isa;
        let work = |slots: &mut [Slot], acts: &[f64], outs: &mut [EnvOutput]| {
            for ((s, a), o) in slots.chunks_mut(CHUNK).zip(acts.chunks(CHUNK * 4)).zip(outs.chunks_mut(CHUNK)) {
                step_chunk(cfg, isa, s, a, o, mode);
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

/// Steps up to [`CHUNK`] envs: groups of 2, 4 or 8 in lanes where possible, the rest one by one.
fn step_chunk(
    cfg: &TaskConfig,
    isa: Option<Isa>,
    slots: &mut [Slot],
    acts: &[f64],
    outs: &mut [EnvOutput],
    mode: Autoreset,
) {
    let action = |i: usize| -> [f64; 4] { [acts[4 * i], acts[4 * i + 1], acts[4 * i + 2], acts[4 * i + 3]] };
    let Some(isa) = isa.filter(|i| slots.len() >= i.lanes()) else {
        for (i, (slot, out)) in slots.iter_mut().zip(outs.iter_mut()).enumerate() {
            *out = step_one(cfg, slot, action(i), mode);
        }
        return;
    };
    // Envs that may go in lanes, by model variant (16 kinds; one or two in practice).
    let mut buckets = [[0u8; CHUNK]; 16];
    let mut counts = [0usize; 16];
    for (i, (slot, out)) in slots.iter_mut().zip(outs.iter_mut()).enumerate() {
        if !(mode == Autoreset::NextStep && slot.done) && slot.quiet_step(cfg) {
            let b = slot.model.variant().index();
            buckets[b][counts[b]] = i as u8;
            counts[b] += 1;
        } else {
            *out = step_one(cfg, slot, action(i), mode);
        }
    }
    for (bucket, &count) in buckets.iter().zip(counts.iter()) {
        if count == 0 {
            continue;
        }
        let idx = &bucket[..count];
        let rest = match isa.lanes() {
            8 => step_groups::<8>(cfg, isa, slots, &action, outs, mode, idx),
            4 => step_groups::<4>(cfg, isa, slots, &action, outs, mode, idx),
            _ => step_groups::<2>(cfg, isa, slots, &action, outs, mode, idx),
        };
        for &i in rest {
            let i = i as usize;
            outs[i] = step_one(cfg, &mut slots[i], action(i), mode);
        }
    }
}

/// Steps the envs `idx` of `slots` in groups of `N` (a last group of at least `N / 2` with
/// empty lanes); returns the envs left to the scalar loop.
fn step_groups<'i, const N: usize>(
    cfg: &TaskConfig,
    isa: Isa,
    slots: &mut [Slot],
    action: &impl Fn(usize) -> [f64; 4],
    outs: &mut [EnvOutput],
    mode: Autoreset,
    idx: &'i [u8],
) -> &'i [u8]
where
    Scratch<N>: PerThread,
{
    if idx.len() * 2 < N {
        return idx;
    }
    if Slot::no_delays(cfg) {
        step_groups_with::<N>(cfg, isa, slots, action, outs, mode, idx, None)
    } else {
        // This thread's buffers, made once (not ~25 kB built and copied per bucket and step).
        Scratch::<N>::with(|scratch| step_groups_with::<N>(cfg, isa, slots, action, outs, mode, idx, Some(scratch)))
    }
}

#[allow(clippy::too_many_arguments)]
fn step_groups_with<'i, const N: usize>(
    cfg: &TaskConfig,
    isa: Isa,
    slots: &mut [Slot],
    action: &impl Fn(usize) -> [f64; 4],
    outs: &mut [EnvOutput],
    mode: Autoreset,
    idx: &'i [u8],
    mut scratch: Option<&mut Scratch<N>>,
) -> &'i [u8]
where
    Scratch<N>: PerThread,
{
    let mut groups = idx.chunks_exact(N);
    for g in &mut groups {
        let ids: [usize; N] = std::array::from_fn(|j| g[j] as usize);
        let lanes = slots.get_disjoint_mut(ids).expect("distinct indices");
        let results = step_lanes_any(cfg, isa, lanes.map(Some), &ids.map(action), scratch.as_deref_mut());
        for j in 0..N {
            outs[ids[j]] = output(cfg, &mut slots[ids[j]], results[j], mode);
        }
    }
    let rest = groups.remainder();
    // A remainder of at least half a group goes in lanes too, the empty lanes masked.
    if rest.len() * 2 < N {
        return rest;
    }
    let mut lanes: [Option<&mut Slot>; N] = std::array::from_fn(|_| None);
    let mut m = 0;
    for (i, slot) in slots.iter_mut().enumerate() {
        // `rest` is in increasing order (buckets are filled in slot order).
        if m < rest.len() && i == rest[m] as usize {
            lanes[m] = Some(slot);
            m += 1;
        }
    }
    let acts: [[f64; 4]; N] = std::array::from_fn(|j| if j < rest.len() { action(rest[j] as usize) } else { [0.0; 4] });
    let results = step_lanes_any(cfg, isa, lanes, &acts, scratch);
    for (j, &i) in rest.iter().enumerate() {
        outs[i as usize] = output(cfg, &mut slots[i as usize], results[j], mode);
    }
    &[]
}

/// [`step_lanes`] on the paper's loop, [`step_lanes_planned`] (with `scratch`) with
/// per-substep realism work.
fn step_lanes_any<const N: usize>(
    cfg: &TaskConfig,
    isa: Isa,
    s: [Option<&mut Slot>; N],
    acts: &[[f64; 4]; N],
    scratch: Option<&mut Scratch<N>>,
) -> [StepResult; N] {
    match scratch {
        Some(scratch) => step_lanes_planned(cfg, isa, s, acts, scratch),
        None => step_lanes(cfg, isa, s, acts),
    }
}

/// The planned lane path's buffers (about 15 kB at 8 lanes), made once per thread rather than
/// once per group.
struct Scratch<const N: usize> {
    plans: [SubstepPlan; N],
    cmd: [[Lanes<N>; 4]; PLAN],
    /// Telemetry commands (the speeds as if intact) per substep.
    tcmd: [[Lanes<N>; 4]; PLAN],
    /// The state the observation delay line keeps from a plan.
    kept: [Lanes<N>; 17],
}

/// A [`Scratch`] per thread and lane width.
trait PerThread: Sized {
    fn with<R>(f: impl FnOnce(&mut Self) -> R) -> R;
}

macro_rules! per_thread {
    ($n:literal, $name:ident) => {
        thread_local! {
            static $name: std::cell::RefCell<Box<Scratch<$n>>> = std::cell::RefCell::new(Box::default());
        }
        impl PerThread for Scratch<$n> {
            fn with<R>(f: impl FnOnce(&mut Self) -> R) -> R {
                $name.with(|s| f(&mut s.borrow_mut()))
            }
        }
    };
}
per_thread!(2, SCRATCH2);
per_thread!(4, SCRATCH4);
per_thread!(8, SCRATCH8);

impl<const N: usize> Default for Scratch<N> {
    fn default() -> Self {
        Scratch {
            plans: std::array::from_fn(|_| SubstepPlan::default()),
            cmd: [[Lanes::default(); 4]; PLAN],
            tcmd: [[Lanes::default(); 4]; PLAN],
            kept: [Lanes::default(); 17],
        }
    }
}

/// One control step of up to `N` envs (`None`: an empty lane) whose models share a variant
/// and see no failure event during the step: [`Slot::step`] with the substeps in lanes. If any
/// lane leaves the clear case (ground, divergence), every env runs that substep with the scalar
/// loop (same bits, and the per-env ground and divergence rules); envs that go on re-enter the
/// lanes (finished and empty lanes carry a copy of a live one), unless one rests on the ground.
fn step_lanes<const N: usize>(
    cfg: &TaskConfig,
    isa: Isa,
    mut s: [Option<&mut Slot>; N],
    acts: &[[f64; 4]; N],
) -> [StepResult; N] {
    let mut x_start = [State::zeros(); N];
    let (mut live, first, f_cmd) = lane_start(&s, acts, &mut x_start);
    let cmd: [[f64; 4]; N] = std::array::from_fn(|j| {
        s[j].as_ref().map_or([0.0; 4], |sl| speed_commands(&sl.model.vehicle, sl.lost_now, &f_cmd[j]))
    });
    // Hidden-failure telemetry: the commanded speeds as if intact, in lanes.
    let hidden = s.iter().flatten().any(|sl| Flight::telemetry_moves(cfg, sl.lost_now));
    let mut tcmd = [[Lanes::<N>::default(); 4]; 1];
    if hidden {
        for (j, sl) in s.iter().enumerate() {
            if let Some(sl) = sl {
                let t = speed_commands(&sl.model.vehicle, LostSet::NONE, &f_cmd[j]);
                for (l, v) in tcmd[0].iter_mut().zip(t) {
                    l.0[j] = v;
                }
            }
        }
    }
    let mut c1 = [Consts::<f64>::default(); N];
    for (c, sl) in c1.iter_mut().zip(s.iter()) {
        if let Some(sl) = sl {
            *c = sl.model.kernel_consts();
        }
    }
    let variant: Variant = s[first].as_ref().expect("live").model.variant();
    let n = cfg.substeps();
    let dt = cfg.physics_dt;
    let mut reasons = [Reason::None; N];
    let mut k = 0u32;
    while k < n {
        // Substeps in lanes; a lane without a live env carries a copy of a live one.
        let Some(first) = (0..N).find(|&j| live[j]) else { break };
        let pick = |j: usize| if live[j] { j } else { first };
        let consts = Consts::gather(std::array::from_fn(|j| &c1[pick(j)]));
        let cmd_l: [Lanes<N>; 4] = std::array::from_fn(|i| Lanes(std::array::from_fn(|j| cmd[pick(j)][i])));
        let mut x: [Lanes<N>; 17] =
            std::array::from_fn(|i| Lanes(std::array::from_fn(|j| s[pick(j)].as_ref().expect("live").x[i])));
        let run = LaneRun { consts: &consts, variant, cmd: &cmd_l, dt, substeps: n - k, max_rate: cfg.max_body_rate };
        let done = kernel::advance(isa, &run, &mut x);
        k += done;
        for (j, slot) in s.iter_mut().enumerate() {
            let Some(slot) = slot.as_mut().filter(|_| live[j]) else { continue };
            for (i, xi) in x.iter().enumerate() {
                slot.x[i] = xi.0[j];
            }
            if done > 0 {
                // As the scalar loop leaves them after substep k - 1 (clear: above the ground).
                slot.t = slot.steps as f64 * cfg.control_dt + k as f64 * dt;
                slot.on_ground = false;
            }
        }
        if hidden && done > 0 {
            telemetry_lanes(&mut s, &live, &tcmd[..1], done as usize);
        }
        if k == n {
            break;
        }
        k += 1;
        if scalar_substep(cfg, &mut s, &mut live, &mut reasons, &f_cmd, k - 1, n) {
            break;
        }
    }
    finish_lanes(cfg, s, acts, &x_start, &reasons)
}

/// What both lane paths start a control step from: which lanes hold an env, the first that does,
/// each env's thrust commands (N); and each env's state at the step's start into `x_start`.
fn lane_start<const N: usize>(
    s: &[Option<&mut Slot>; N],
    acts: &[[f64; 4]; N],
    x_start: &mut [State; N],
) -> ([bool; N], usize, [[f64; 4]; N]) {
    let live: [bool; N] = std::array::from_fn(|j| s[j].is_some());
    let first = live.iter().position(|&l| l).expect("at least one env");
    let f_cmd: [[f64; 4]; N] =
        std::array::from_fn(|j| s[j].as_ref().map_or([0.0; 4], |sl| sl.thrust_commands(&acts[j])));
    // Filled in place (plain loops: `array::from_fn` moved each ~250-byte element with memcpy).
    for (x, sl) in x_start.iter_mut().zip(s.iter()) {
        if let Some(sl) = sl {
            *x = sl.x;
        }
    }
    (live, first, f_cmd)
}

/// Substep `k` of every live env with the scalar loop (ground contact, divergence, crash), then,
/// if a live env rests on the ground (it would stop the lanes at once), the rest of the step up
/// to `n` too: returns whether the step is finished that way.
fn scalar_substep<const N: usize>(
    cfg: &TaskConfig,
    s: &mut [Option<&mut Slot>; N],
    live: &mut [bool; N],
    reasons: &mut [Reason; N],
    f_cmd: &[[f64; 4]; N],
    k: u32,
    n: u32,
) -> bool {
    let mut resting = false;
    for (j, slot) in s.iter_mut().enumerate() {
        let Some(slot) = slot.as_mut().filter(|_| live[j]) else { continue };
        reasons[j] = slot.substeps_range(cfg, &f_cmd[j], k, k + 1);
        live[j] = reasons[j] == Reason::None;
        resting |= live[j] && slot.on_ground;
    }
    if resting {
        for (j, slot) in s.iter_mut().enumerate() {
            let Some(slot) = slot.as_mut().filter(|_| live[j]) else { continue };
            reasons[j] = slot.substeps_range(cfg, &f_cmd[j], k + 1, n);
        }
    }
    resting
}

/// Every env of a lane group finishes its control step (observation, reward, termination).
fn finish_lanes<const N: usize>(
    cfg: &TaskConfig,
    mut s: [Option<&mut Slot>; N],
    acts: &[[f64; 4]; N],
    x_start: &[State; N],
    reasons: &[Reason; N],
) -> [StepResult; N] {
    let mut results = [StepResult::default(); N];
    for (j, slot) in s.iter_mut().enumerate() {
        if let Some(slot) = slot {
            results[j] = slot.finish_step(cfg, &acts[j], &x_start[j], reasons[j]);
        }
    }
    results
}

/// [`step_lanes`] for a task with a delay line (action or observation delay): the step is
/// planned [`PLAN`] substeps at a time ([`Flight::plan`](super::flight::Flight::plan): each
/// substep's delayed command; the wind is held over a control step and is in the model), the
/// planned substeps run in lanes with a command per substep (converted only where a lane's
/// delayed command changes: once per step for a delay shorter than the step), the
/// hidden-failure telemetry follows in lanes ([`telemetry_lanes`]), and
/// [`Flight::commit`](super::flight::Flight::commit) leaves each env's delay lines exactly as
/// the scalar loop would after the substeps taken. A lane leaving the clear case stops the
/// group before that substep, which every env then runs with the scalar loop, as in
/// [`step_lanes`].
fn step_lanes_planned<const N: usize>(
    cfg: &TaskConfig,
    isa: Isa,
    mut s: [Option<&mut Slot>; N],
    acts: &[[f64; 4]; N],
    scratch: &mut Scratch<N>,
) -> [StepResult; N] {
    let mut x_start = [State::zeros(); N];
    let (mut live, first, f_cmd) = lane_start(&s, acts, &mut x_start);
    let mut c1 = [Consts::<f64>::default(); N];
    for (c, sl) in c1.iter_mut().zip(s.iter()) {
        if let Some(sl) = sl {
            *c = sl.model.kernel_consts();
        }
    }
    let variant: Variant = s[first].as_ref().expect("live").model.variant();
    let n = cfg.substeps();
    let dt = cfg.physics_dt;
    let Scratch { plans, cmd: cmd_l, tcmd: tcmd_l, kept } = scratch;
    let hidden = s.iter().flatten().any(|sl| Flight::telemetry_moves(cfg, sl.lost_now));
    let mut reasons = [Reason::None; N];
    let mut k = 0u32;
    // The delay lines' steady state first ([`step_lanes_in_runs`]); the planned loop otherwise,
    // or from where a lane left the clear case.
    let mut held = [None; N];
    let steady = s.iter_mut().zip(held.iter_mut()).all(|(sl, h)| match sl {
        None => true,
        Some(sl) => sl.flight.steady_held(cfg, &sl.x, &sl.model).map(|line| *h = line).is_some(),
    });
    if steady {
        let pick = |j: usize| if live[j] { j } else { first };
        let consts = Consts::gather(std::array::from_fn(|j| &c1[pick(j)]));
        let run = Runs { consts: &consts, variant, f_cmd: &f_cmd, held: &held, hidden };
        k = step_lanes_in_runs(cfg, isa, &mut s, &live, &run, kept);
    }
    while k < n {
        let m = PLAN.min((n - k) as usize);
        for (j, slot) in s.iter_mut().enumerate() {
            let Some(sl) = slot.as_mut().filter(|_| live[j]) else { continue };
            sl.flight.plan(cfg, &f_cmd[j], m, &sl.x, &sl.model, &mut plans[j]);
        }
        let Some(first) = (0..N).find(|&j| live[j]) else { break };
        let pick = |j: usize| if live[j] { j } else { first };
        let consts = Consts::gather(std::array::from_fn(|j| &c1[pick(j)]));
        // The delayed command changes at most a few times per step (with a delay shorter than
        // the step: once, at the delay): a substep where no lane's command changes copies the
        // previous substep's lanes; the others convert the changed commands.
        for i in 0..m {
            let changed = |j: usize| {
                let p = pick(j);
                i == 0 || plans[p].f_now[i].map(f64::to_bits) != plans[p].f_now[i - 1].map(f64::to_bits)
            };
            if i > 0 && !(0..N).any(changed) {
                cmd_l[i] = cmd_l[i - 1];
                tcmd_l[i] = tcmd_l[i - 1];
                continue;
            }
            for j in 0..N {
                let p = pick(j);
                let (c, t): ([f64; 4], [f64; 4]) = if changed(j) {
                    lane_speeds(s[p].as_ref().expect("live"), &plans[p].f_now[i])
                } else {
                    (std::array::from_fn(|a| cmd_l[i - 1][a].0[j]), std::array::from_fn(|a| tcmd_l[i - 1][a].0[j]))
                };
                for ((l, tl), (v, tv)) in cmd_l[i].iter_mut().zip(tcmd_l[i].iter_mut()).zip(c.into_iter().zip(t)) {
                    l.0[j] = v;
                    tl.0[j] = tv;
                }
            }
        }
        let mut x: [Lanes<N>; 17] =
            std::array::from_fn(|i| Lanes(std::array::from_fn(|j| s[pick(j)].as_ref().expect("live").x[i])));
        let run = PlanRun { consts: &consts, variant, cmd: &cmd_l[..m], dt, max_rate: cfg.max_body_rate };
        // The one substep of the plan whose state the observation delay line keeps, if any
        // (the same for every lane: it depends on the substep's place in the control step).
        let keep_at = Flight::kept_substep(cfg, k, m);
        let done = kernel::advance_planned(isa, &run, &mut x, keep_at.map(|at| (at, &mut *kept)));
        commit_lanes(cfg, &mut s, &live, &x, (k, k + done), keep_at.map(|at| k + at), kept, &f_cmd);
        k += done;
        if hidden && done > 0 {
            telemetry_lanes(&mut s, &live, &tcmd_l[..done as usize], done as usize);
        }
        if k == n {
            break;
        }
        if (done as usize) < m {
            k += 1;
            if scalar_substep(cfg, &mut s, &mut live, &mut reasons, &f_cmd, k - 1, n) {
                break;
            }
        }
    }
    finish_lanes(cfg, s, acts, &x_start, &reasons)
}

/// What [`step_lanes_in_runs`] runs with: the lanes' constants, each env's thrust command (N) and
/// the command its action delay line holds (None without a delay), whether telemetry moves.
struct Runs<'a, const N: usize> {
    consts: &'a Consts<Lanes<N>>,
    variant: Variant,
    f_cmd: &'a [[f64; 4]; N],
    held: &'a [Option<[f64; 4]>; N],
    hidden: bool,
}

/// [`step_lanes_planned`] in the delay lines' steady state: the action delay line of every env
/// holds one command ([`Flight::steady_held`]), or there is no action delay. The control step is
/// then at most two runs of a constant command (the held one over the first `action_delay`
/// substeps, then this step's), which the plain lane kernel runs with the command in registers
/// (no plan per substep), copying out the state the observation delay line keeps. Returns the
/// substeps taken, all unless a lane left the clear case (the planned loop goes on from there),
/// with every env's state, clock, delay lines and telemetry as after them.
fn step_lanes_in_runs<const N: usize>(
    cfg: &TaskConfig,
    isa: Isa,
    s: &mut [Option<&mut Slot>; N],
    live: &[bool; N],
    r: &Runs<'_, N>,
    kept: &mut [Lanes<N>; 17],
) -> u32 {
    let n = cfg.substeps();
    let dt = cfg.physics_dt;
    let d = cfg.realism.action_delay;
    let first = live.iter().position(|&l| l).expect("a live lane");
    let pick = |j: usize| if live[j] { j } else { first };
    // Each env's speed commands and telemetry commands of a thrust command, in lanes.
    let convert = |f: &dyn Fn(usize) -> [f64; 4]| {
        let mut c = [Lanes::<N>::default(); 4];
        let mut t = [Lanes::<N>::default(); 4];
        for j in 0..N {
            let (cv, tv) = lane_speeds(s[pick(j)].as_ref().expect("live"), &f(pick(j)));
            for a in 0..4 {
                (c[a].0[j], t[a].0[j]) = (cv[a], tv[a]);
            }
        }
        (c, t)
    };
    let now = convert(&|j| r.f_cmd[j]);
    let before = if d > 0 { convert(&|j| r.held[j].expect("a held command")) } else { now };
    let keep_at = Flight::kept_substep(cfg, 0, n as usize);
    let mut x: [Lanes<N>; 17] =
        std::array::from_fn(|i| Lanes(std::array::from_fn(|j| s[pick(j)].as_ref().expect("live").x[i])));
    let mut k = 0u32;
    for (start, end) in [(0, d), (d, n)] {
        if end <= start {
            continue;
        }
        let (cmd, tcmd) = if start < d { &before } else { &now };
        let run = LaneRun {
            consts: r.consts,
            variant: r.variant,
            cmd,
            dt,
            substeps: end - start,
            max_rate: cfg.max_body_rate,
        };
        let keep = keep_at.filter(|at| (start..end).contains(at)).map(|at| (at - start, &mut *kept));
        let done = kernel::advance_keeping(isa, &run, &mut x, keep);
        if r.hidden && done > 0 {
            telemetry_lanes(s, live, std::slice::from_ref(tcmd), done as usize);
        }
        k += done;
        if k < end {
            break;
        }
    }
    commit_lanes(cfg, s, live, &x, (0, k), keep_at, kept, r.f_cmd);
    k
}

/// The speed commands of thrust command `f` (N) for env `sl`, the lost propellers stopped, and
/// its telemetry's (the speeds as if intact).
#[inline]
fn lane_speeds(sl: &Slot, f: &[f64; 4]) -> ([f64; 4], [f64; 4]) {
    let t = speed_commands(&sl.model.vehicle, LostSet::NONE, f);
    (std::array::from_fn(|a| if sl.lost_now.is_lost(a) { 0.0 } else { t[a] }), t)
}

/// After the lanes took the substeps `from..to` of the control step (state `x`): each live env's
/// state and clock as the scalar loop leaves them, and its delay lines ([`Flight::commit`]),
/// with the state the kernel kept (`kept`, after substep `keep_at` of the step) if it was taken.
#[allow(clippy::too_many_arguments)]
fn commit_lanes<const N: usize>(
    cfg: &TaskConfig,
    s: &mut [Option<&mut Slot>; N],
    live: &[bool; N],
    x: &[Lanes<N>; 17],
    (from, to): (u32, u32),
    keep_at: Option<u32>,
    kept: &[Lanes<N>; 17],
    f_cmd: &[[f64; 4]; N],
) {
    if to == from {
        return;
    }
    for (j, slot) in s.iter_mut().enumerate() {
        let Some(slot) = slot.as_mut().filter(|_| live[j]) else { continue };
        for (i, xi) in x.iter().enumerate() {
            slot.x[i] = xi.0[j];
        }
        // As the scalar loop leaves them after substep to - 1 (clear: above the ground).
        slot.t = slot.steps as f64 * cfg.control_dt + to as f64 * cfg.physics_dt;
        slot.on_ground = false;
        let state: Option<(u64, [f64; 17])> = keep_at
            .filter(|&at| at < to)
            .map(|at| (slot.substep_count(cfg, at), std::array::from_fn(|i| kept[i].0[j])));
        slot.flight.commit(cfg, &f_cmd[j], (to - from) as usize, state.as_ref().map(|(c, x)| (*c, x)));
    }
}

/// The hidden-failure telemetry of the live lanes whose propellers are lost over `done`
/// substeps, `tcmd[i]` (or `tcmd[0]` if it holds one entry) the telemetry commands of substep
/// i: [`Flight::after_substep`]'s operations, all lanes and propellers side by side.
fn telemetry_lanes<const N: usize>(
    s: &mut [Option<&mut Slot>; N],
    live: &[bool; N],
    tcmd: &[[Lanes<N>; 4]],
    done: usize,
) {
    let mut w = [Lanes::<N>::default(); 4];
    let mut gain = Lanes::<N>::default();
    for (j, sl) in s.iter().enumerate() {
        if let Some(sl) = sl.as_ref().filter(|_| live[j]) {
            let (t, a) = sl.flight.telemetry_lane();
            for (l, v) in w.iter_mut().zip(t) {
                l.0[j] = v;
            }
            gain.0[j] = a;
        }
    }
    for i in 0..done {
        let c = &tcmd[i.min(tcmd.len() - 1)];
        for p in 0..4 {
            w[p] = w[p] + (c[p] - w[p]) * gain;
        }
    }
    for (j, sl) in s.iter_mut().enumerate() {
        if let Some(sl) = sl.as_mut().filter(|_| live[j]) {
            let lost = sl.lost_now;
            sl.flight.set_telemetry(lost, std::array::from_fn(|p| w[p].0[j]));
        }
    }
}

fn step_one(cfg: &TaskConfig, slot: &mut Slot, action: [f64; 4], mode: Autoreset) -> EnvOutput {
    if mode == Autoreset::NextStep && slot.done {
        slot.reset(cfg, None);
        return EnvOutput { obs: slot.observe_with(cfg), reset: true, ..EnvOutput::default() };
    }
    let result = slot.step(cfg, &action);
    output(cfg, slot, result, mode)
}

/// The output of a stepped env: its observation, and the SameStep reset.
fn output(cfg: &TaskConfig, slot: &mut Slot, result: StepResult, mode: Autoreset) -> EnvOutput {
    let mut out = EnvOutput { result, ..EnvOutput::default() };
    out.obs = slot.observe_with(cfg);
    if mode == Autoreset::SameStep && slot.done {
        out.final_obs = out.obs;
        slot.reset(cfg, None);
        out.obs = slot.observe_with(cfg);
        out.reset = true;
    }
    out
}
