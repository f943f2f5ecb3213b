//! The batched spin-up: per env, full thrust, minimum thrust, then its law a = tanh(u(phi) / 2)
//! on propeller 1, and the latched hand-over to the paper's LQR near the periodic solution,
//! which then holds where that happened (or where the fall was arrested).

use super::law::{law_output, n_weights, LawRow, SpinUpLaw, ADAPT_S, L_UP, N_ADAPT, N_FEATURES};
use super::readings::{at, features, inertia_delta, inertia_reading, norm3, vehicle_delta, FeatureVehicle};
use crate::control::{LqrController, LqrDesign};
use crate::env::obs::{self, OBS_DIM};
use crate::error::ParamError;
use crate::failure::LostSet;
use crate::vehicle::Vehicle;

/// The arrest rule: a fall is v_z below FALL_VZ (m/s); it is arrested at the first step after
/// one with v_z above ARREST_VZ (m/s). Observed values, as a network's features read them.
pub const FALL_VZ: f64 = -5.0;
pub const ARREST_VZ: f64 = -2.0;

/// What the LQR holds after the hand-over.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Hold {
    /// The position where it took over.
    Position,
    /// No position error ever: it damps the velocity.
    Velocity,
    /// The velocity until the fall is arrested, then that point.
    Arrest,
}

/// When the LQR takes over.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Handover {
    /// Near the periodic solution, the angular momentum pointing up, for the law's hold time.
    Orbit,
    /// As `Orbit`, or at the latest where the fall is arrested.
    Arrest,
}

/// Which law each env flies.
#[derive(Clone, Debug, PartialEq)]
pub enum Assignment {
    /// laws[i] on envs [i * each, (i + 1) * each) of one batch (a search population).
    Population { each: usize },
    /// Law i for a body yaw rate at the first step below `yaw_rate_bounds[i]` (rad/s, increasing,
    /// the last inf); the first regime's envs whose inertia reading (`inertia_delta`) is below
    /// `inertia_bounds[j]` (increasing) fly law `regimes + j` from `ADAPT_S` on.
    Schedule { yaw_rate_bounds: Vec<f64>, inertia_bounds: Vec<f64> },
}

/// The spin-up's settings beside its laws.
#[derive(Clone, Copy, Debug)]
pub struct SpinUpSettings {
    /// Control period (s).
    pub control_dt: f64,
    pub hold: Hold,
    pub handover: Handover,
    /// The nominal vehicle's burst-over-hover thrust reading (`vehicle_delta` calls it 0).
    pub nominal_thrust_reading: f64,
    /// The nominal vehicle's inertia reading (`inertia_delta` calls it 0); NaN where no law reads it.
    pub nominal_inertia_reading: f64,
}

/// One env's memory.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnvMemory {
    /// Control steps since the failure (the episode start).
    pub steps: u64,
    /// Propeller 1's thrust at the first step (N).
    pub hover_thrust: f64,
    /// Body rates at the first step (rad/s).
    pub rates0: [f64; 3],
    /// The position the LQR holds (relative to the setpoint, m).
    pub hold: [f64; 3],
    /// The law flown: a regime's, or past the regimes' count an inertia band's.
    pub regime: usize,
    /// Consecutive steps near the periodic solution.
    pub count: u64,
    pub latched: bool,
    pub fell: bool,
    pub arrested: bool,
    /// Where the fall was arrested (m).
    pub point: [f64; 3],
}

/// The batch's spin-up memory and laws, and the LQR it hands over to.
pub struct SpinUpController {
    settings: SpinUpSettings,
    assignment: Assignment,
    laws: Vec<LawRow>,
    hidden: usize,
    vehicle: FeatureVehicle,
    omega_star: [f64; 3],
    /// The step at which adaptive laws read the vehicle.
    adapt_step: u64,
    lqr: LqrController,
    mem: Vec<EnvMemory>,
    rows: Vec<LawRow>,
    // Scratch of one step (not memory): what the LQR is shown, and what it answers.
    o_lqr: Vec<f32>,
    a_lqr: Vec<f64>,
    pending: Vec<(EnvMemory, Option<LawRow>, f64)>,
}

/// The observation limits of the LQR (`LqrController.act`): inside them every quantity of the
/// cascade stays finite.
fn obs_limit(i: usize) -> f64 {
    if obs::ROT.contains(&i) || obs::LOST.contains(&i) {
        1.0 + 1e-6
    } else if obs::THRUST.contains(&i) {
        1e7
    } else {
        1e9
    }
}

fn block_name(i: usize) -> &'static str {
    obs::LAYOUT.iter().find(|(_, r, _, _)| r.contains(&i)).map_or("?", |(n, _, _, _)| n)
}

fn check_laws(laws: &[SpinUpLaw], assignment: &Assignment) -> Result<usize, ParamError> {
    let Some(first) = laws.first() else { return Err(ParamError::new("laws", "need at least one law")) };
    for l in laws {
        l.validate()?;
    }
    if laws.iter().any(|l| l.hidden != first.hidden) {
        return Err(ParamError::new("laws", "all must have the same hidden size"));
    }
    match assignment {
        Assignment::Population { each } => {
            if *each == 0 {
                return Err(ParamError::new("each", "must be >= 1 (envs per law)"));
            }
        }
        Assignment::Schedule { yaw_rate_bounds: y, inertia_bounds: b } => {
            if y.is_empty() || y.windows(2).any(|p| p[0] >= p[1]) || *y.last().expect("one") != f64::INFINITY {
                return Err(ParamError::new("regimes", format!("bounds must increase and end with inf, got {y:?}")));
            }
            if !b.is_empty() {
                let last = *b.last().expect("one");
                if b[..b.len() - 1].iter().any(|x| !x.is_finite())
                    || last.is_nan()
                    || last == f64::NEG_INFINITY
                    || b.windows(2).any(|p| p[0] >= p[1])
                {
                    return Err(ParamError::new(
                        "inertia_bands",
                        format!(
                            "bounds (inertia_delta) must increase, finite but the last (which may be inf), got {b:?}"
                        ),
                    ));
                }
                let banded = std::iter::once(&laws[0]).chain(&laws[y.len().min(laws.len())..]);
                if banded.into_iter().any(|l| l.full_thrust_s < ADAPT_S) {
                    return Err(ParamError::new(
                        "inertia_bands",
                        format!("the first regime's law and every band's must still be in their burst when the vehicle is read: full_thrust_s >= {ADAPT_S} s"),
                    ));
                }
            }
            if y.len() + b.len() != laws.len() {
                return Err(ParamError::new(
                    "laws",
                    format!("expected one law per regime and band ({}), got {}", y.len() + b.len(), laws.len()),
                ));
            }
        }
    }
    Ok(first.hidden)
}

impl SpinUpController {
    /// `laws` flown by `assignment` on `vehicle` (the nominal one: the features use its inertia
    /// and thrust limit), handing over to the LQR of `design` (propellers 2-4 lost), for
    /// `num_envs` envs (a population: laws x each). Everything is checked first.
    pub fn new(
        vehicle: &Vehicle,
        design: LqrDesign,
        laws: &[SpinUpLaw],
        assignment: Assignment,
        settings: SpinUpSettings,
        num_envs: usize,
    ) -> Result<Self, ParamError> {
        let hidden = check_laws(laws, &assignment)?;
        if design.lost != LostSet::from_propellers(&[2, 3, 4])? {
            return Err(ParamError::new("lost", "the spin-up law is for lost propellers (2, 3, 4)"));
        }
        let dt = settings.control_dt;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ParamError::new("control_dt", format!("must be finite and > 0 s, got {dt}")));
        }
        if (design.options.control_dt - dt).abs() > 1e-12 * dt {
            return Err(ParamError::new("control_dt", "the LQR is designed for another control period"));
        }
        if !(settings.nominal_thrust_reading.is_finite() && settings.nominal_thrust_reading > 0.0) {
            return Err(ParamError::new("nominal_thrust_reading", "must be finite and > 0"));
        }
        let reads = laws.iter().any(|l| !(l.adapt_inertia.is_empty() && l.adapt_inertia_low.is_empty()))
            || matches!(&assignment, Assignment::Schedule { inertia_bounds, .. } if !inertia_bounds.is_empty());
        if reads && !settings.nominal_inertia_reading.is_finite() {
            return Err(ParamError::new(
                "nominal_inertia_reading",
                "must be finite: a law or band reads the inertia ratio",
            ));
        }
        if let Assignment::Population { each } = assignment {
            if num_envs != laws.len() * each {
                return Err(ParamError::new(
                    "num_envs",
                    format!(
                        "a population of {} laws x {each} flies {} envs, got {num_envs}",
                        laws.len(),
                        laws.len() * each
                    ),
                ));
            }
        }
        let omega_star = design.omega_bar;
        let lqr = LqrController::new(design, num_envs)?;
        let mut c = SpinUpController {
            settings,
            assignment,
            laws: laws.iter().map(LawRow::from).collect(),
            hidden,
            vehicle: FeatureVehicle::of(vehicle),
            omega_star,
            adapt_step: (ADAPT_S / dt).round_ties_even() as u64,
            lqr,
            mem: Vec::new(),
            rows: Vec::new(),
            o_lqr: Vec::new(),
            a_lqr: Vec::new(),
            pending: Vec::new(),
        };
        c.start(num_envs)?;
        Ok(c)
    }

    pub fn num_envs(&self) -> usize {
        self.mem.len()
    }

    pub fn hidden(&self) -> usize {
        self.hidden
    }

    pub fn settings(&self) -> &SpinUpSettings {
        &self.settings
    }

    pub fn assignment(&self) -> &Assignment {
        &self.assignment
    }

    /// Each env's memory.
    pub fn memory(&self) -> &[EnvMemory] {
        &self.mem
    }

    /// The law each env flies now (after its shifts).
    pub fn rows(&self) -> &[LawRow] {
        &self.rows
    }

    fn initial_row(&self, e: usize) -> LawRow {
        match self.assignment {
            Assignment::Population { each } => self.laws[e / each].clone(),
            Assignment::Schedule { .. } => self.laws[0].clone(),
        }
    }

    /// Fresh memory for `num_envs` envs, all at the start of an episode.
    pub fn start(&mut self, num_envs: usize) -> Result<(), ParamError> {
        if let Assignment::Population { each } = self.assignment {
            if num_envs != self.laws.len() * each {
                return Err(ParamError::new(
                    "num_envs",
                    format!("this population flies {} envs, got {num_envs}", self.laws.len() * each),
                ));
            }
        }
        self.lqr = LqrController::new(self.lqr.design.clone(), num_envs)?;
        self.mem = vec![EnvMemory::default(); num_envs];
        self.rows = (0..num_envs).map(|e| self.initial_row(e)).collect();
        Ok(())
    }

    /// A population's laws replaced by `laws` (the same envs per law), all memory fresh.
    pub fn set_population(&mut self, laws: &[SpinUpLaw]) -> Result<(), ParamError> {
        let Assignment::Population { each } = self.assignment else {
            return Err(ParamError::new("laws", "only a population's laws can be replaced"));
        };
        let hidden = check_laws(laws, &self.assignment)?;
        let reads = laws.iter().any(|l| !(l.adapt_inertia.is_empty() && l.adapt_inertia_low.is_empty()));
        if reads && !self.settings.nominal_inertia_reading.is_finite() {
            return Err(ParamError::new("nominal_inertia_reading", "must be finite: a law reads the inertia ratio"));
        }
        self.laws = laws.iter().map(LawRow::from).collect();
        self.hidden = hidden;
        self.start(laws.len() * each)
    }

    /// Starts the episodes of the envs in `mask` afresh (the latch, the arrest point, the
    /// clock, the LQR; a population's law rows). The readings and the held position are set
    /// again at the first step.
    pub fn reset(&mut self, mask: &[bool]) -> Result<(), ParamError> {
        let n = self.num_envs();
        if mask.len() != n {
            return Err(ParamError::new("mask", format!("expected shape ({n},), got ({},)", mask.len())));
        }
        for e in (0..n).filter(|&e| mask[e]) {
            if let Assignment::Population { .. } = self.assignment {
                self.rows[e] = self.initial_row(e);
            }
            let m = &mut self.mem[e];
            (m.steps, m.count, m.latched, m.fell, m.arrested, m.point) = (0, 0, false, false, false, [0.0; 3]);
        }
        self.lqr.reset(mask);
        Ok(())
    }

    /// Every env's memory as numbers, for pickling: per env its memory (16 numbers: steps,
    /// hover thrust, rates0 (3), hold (3), regime, count, latched, fell, arrested, point (3)),
    /// its law row ([`LawRow::to_vec`]) and its LQR memory.
    pub fn memory_state(&self) -> Vec<[Vec<f64>; 3]> {
        let b = |x: bool| f64::from(u8::from(x));
        (self.mem.iter().zip(&self.rows).zip(self.lqr.states()))
            .map(|((m, r), l)| {
                let mut v = vec![m.steps as f64, m.hover_thrust];
                v.extend_from_slice(&m.rates0);
                v.extend_from_slice(&m.hold);
                v.extend_from_slice(&[m.regime as f64, m.count as f64, b(m.latched), b(m.fell), b(m.arrested)]);
                v.extend_from_slice(&m.point);
                [v, r.to_vec(), l.to_vec()]
            })
            .collect()
    }

    /// The inverse of [`Self::memory_state`] for as many envs as this controller flies; checked
    /// before anything changes.
    pub fn set_memory_state(&mut self, state: &[[Vec<f64>; 3]]) -> Result<(), ParamError> {
        let n = self.num_envs();
        let bad = |why: String| ParamError::new("state", format!("spin-up memory: {why}"));
        if state.len() != n {
            return Err(bad(format!("expected {n} envs, got {}", state.len())));
        }
        let count = |x: f64, max: f64| -> Result<u64, ParamError> {
            if x >= 0.0 && x.fract() == 0.0 && x <= max {
                Ok(x as u64)
            } else {
                Err(bad("counter out of range".into()))
            }
        };
        let w = n_weights(self.hidden);
        let mut mem = Vec::with_capacity(n);
        let mut rows = Vec::with_capacity(n);
        for [m, r, _] in state {
            if m.len() != 16 || !m.iter().all(|x| x.is_finite()) {
                return Err(bad("expected 16 finite numbers per env".into()));
            }
            let regime = count(m[8], self.laws.len() as f64 - 1.0)? as usize;
            mem.push(EnvMemory {
                steps: count(m[0], 9.0e15)?,
                hover_thrust: m[1],
                rates0: [m[2], m[3], m[4]],
                hold: [m[5], m[6], m[7]],
                regime,
                count: count(m[9], 9.0e15)?,
                latched: m[10] != 0.0,
                fell: m[11] != 0.0,
                arrested: m[12] != 0.0,
                point: [m[13], m[14], m[15]],
            });
            rows.push(LawRow::from_vec(r, w).map_err(|e| bad(e.to_string()))?);
        }
        let lqr: Vec<Vec<f64>> = state.iter().map(|[_, _, l]| l.clone()).collect();
        self.lqr.set_states(&lqr)?;
        self.mem = mem;
        self.rows = rows;
        Ok(())
    }

    /// The checks of `act` on observations (num_envs x 26): finite, inside the LQR's ranges.
    pub fn check_obs(&self, o: &[f32]) -> Result<(), ParamError> {
        let n = self.num_envs();
        if o.len() != n * OBS_DIM {
            return Err(ParamError::new(
                "observation",
                format!("expected shape ({n}, {OBS_DIM}), got {} values", o.len()),
            ));
        }
        if let Some(k) = o.iter().position(|v| !v.is_finite()) {
            return Err(ParamError::new(
                "observation",
                format!("must be finite (env {}, entry {})", k / OBS_DIM, k % OBS_DIM),
            ));
        }
        if let Some(k) = o.iter().enumerate().position(|(k, v)| v.abs() as f64 > obs_limit(k % OBS_DIM)) {
            let j = k % OBS_DIM;
            return Err(ParamError::new(
                "observation",
                format!(
                    "'{}' of env {} is {}, outside the controller's range |x| <= {:e}",
                    block_name(j),
                    k / OBS_DIM,
                    o[k],
                    obs_limit(j)
                ),
            ));
        }
        Ok(())
    }

    /// The law env `e` flies at this step (a schedule's choice at the first step, the band and
    /// the shifts read at `ADAPT_S`) and its memory after those readings: `None` where the row
    /// stays the one it flies.
    fn law_now(&self, e: usize, o: &[f32]) -> (EnvMemory, Option<LawRow>) {
        let mut m = self.mem[e];
        let mut row: Option<LawRow> = None;
        let r0 = obs::RATES.start;
        let rates = [at(o, r0), at(o, r0 + 1), at(o, r0 + 2)];
        let f1 = at(o, obs::THRUST.start);
        if m.steps == 0 {
            if let Assignment::Schedule { yaw_rate_bounds, .. } = &self.assignment {
                m.regime = yaw_rate_bounds.iter().filter(|&&b| b <= rates[2]).count();
                row = Some(self.laws[m.regime].clone());
            }
            m.hover_thrust = f1;
            m.rates0 = rates;
        }
        if m.steps == self.adapt_step {
            let nominal_i = self.settings.nominal_inertia_reading;
            if let Assignment::Schedule { yaw_rate_bounds, inertia_bounds } = &self.assignment {
                if !inertia_bounds.is_empty() && m.regime == 0 {
                    let d_i = inertia_delta(inertia_reading(&m.rates0, &rates), nominal_i);
                    let band = inertia_bounds.iter().filter(|&&b| b <= d_i).count();
                    if band < inertia_bounds.len() {
                        m.regime = yaw_rate_bounds.len() + band;
                        row = Some(self.laws[m.regime].clone());
                    }
                }
            }
            let cur = row.as_ref().unwrap_or(&self.rows[e]);
            if cur.adaptive || cur.reads_inertia {
                let vd = vehicle_delta(m.hover_thrust, f1, self.settings.nominal_thrust_reading);
                let mut s: [f64; N_ADAPT] = std::array::from_fn(|k| cur.adapt[k] * vd);
                if cur.reads_inertia {
                    let d_i = inertia_delta(inertia_reading(&m.rates0, &rates), nominal_i);
                    for (k, sk) in s.iter_mut().enumerate() {
                        *sk += cur.adapt_inertia[k] * d_i;
                    }
                    if cur.adaptive_low {
                        for (k, sk) in s.iter_mut().enumerate() {
                            *sk += cur.adapt_inertia_low[k] * d_i.min(0.0);
                        }
                    }
                }
                let mut shifted = cur.clone();
                shifted.shift(&s);
                row = Some(shifted);
            }
        }
        (m, row)
    }

    /// What `act` would fly env `e` at this step before its law runs: (the law's index, the
    /// law after this step's readings) for observation `o` (26,), nothing changed.
    pub fn law_at_step(&self, e: usize, o: &[f32]) -> Result<(usize, LawRow), ParamError> {
        let n = self.num_envs();
        if e >= n || o.len() != OBS_DIM {
            return Err(ParamError::new("env_index", format!("must be in 0..{n}, with one observation of {OBS_DIM}")));
        }
        let (m, row) = self.law_now(e, o);
        Ok((m.regime, row.unwrap_or_else(|| self.rows[e].clone())))
    }

    /// One step of env `e`: its memory after the step, its law row if it changes, and the
    /// law's action on propeller 1; the LQR's observation into `o_lqr`.
    fn step_env(
        &self,
        e: usize,
        o: &[f32],
        over: Option<&LawRow>,
        o_lqr: &mut [f32],
    ) -> (EnvMemory, Option<LawRow>, f64) {
        let (mut m, mut new_row) = self.law_now(e, o);
        if let Some(r) = over {
            new_row = Some(r.clone());
        }
        let row = new_row.as_ref().unwrap_or(&self.rows[e]);
        let dt = self.settings.control_dt;
        let phi = features(&self.vehicle, o);
        let t = m.steps as f64 * dt;
        let a_law = if t < row.t_full {
            1.0
        } else if t < row.t_coast {
            -1.0
        } else {
            // a linear law's weights on the stack (this runs per env and step)
            let mut stack = [0.0; 2 * N_FEATURES];
            let mut heap = Vec::new();
            let w: &mut [f64] = if row.row_len() <= stack.len() {
                &mut stack[..row.row_len()]
            } else {
                heap.resize(row.row_len(), 0.0);
                &mut heap
            };
            row.weights_at(t - row.t_coast, w);
            (0.5 * law_output(self.hidden, w, &phi).clamp(-60.0, 60.0)).tanh()
        };
        let r0 = obs::RATES.start;
        let err: [f64; 3] = std::array::from_fn(|i| at(o, r0 + i) - self.omega_star[i]);
        let near = norm3(err) < row.rate_error && phi[L_UP] > row.up;
        let hold_steps = (row.hold_s / dt).round_ties_even().max(1.0);
        m.count = if near && !m.latched { m.count + 1 } else { 0 };
        m.latched |= m.count as f64 >= hold_steps;
        let pos: [f64; 3] = std::array::from_fn(|i| at(o, obs::POS.start + i));
        if self.settings.hold == Hold::Arrest || self.settings.handover == Handover::Arrest {
            let vz = at(o, obs::VEL.start + 2);
            let now = m.fell && !m.arrested && vz > ARREST_VZ;
            if now {
                m.point = pos;
            }
            m.arrested |= now;
            m.fell |= vz < FALL_VZ;
            if self.settings.handover == Handover::Arrest {
                m.latched |= m.arrested;
            }
        }
        m.hold = match self.settings.hold {
            Hold::Position if m.latched => m.hold,
            Hold::Arrest if m.arrested => m.point,
            _ => pos,
        };
        // The LQR sees zero position error until it takes over, then the error to the hold.
        o_lqr.copy_from_slice(o);
        for i in 0..3 {
            o_lqr[obs::POS.start + i] = (pos[i] - m.hold[i]) as f32;
        }
        m.steps += 1;
        (m, new_row, a_law)
    }

    /// Actions (num_envs x 4, in [-1, 1]) for observations (num_envs x 26); `overrides`
    /// replaces the law of env i from this step on (after its readings). Everything is checked
    /// before any memory changes: a rejected call leaves the controller as it was.
    pub fn act(&mut self, o: &[f32], overrides: &[(usize, LawRow)], actions: &mut [f32]) -> Result<(), ParamError> {
        self.check_obs(o)?;
        let n = self.num_envs();
        if actions.len() != 4 * n {
            return Err(ParamError::new("action", format!("expected room for ({n}, 4) actions")));
        }
        let w = n_weights(self.hidden);
        for (e, r) in overrides {
            if *e >= n {
                return Err(ParamError::new("env_index", format!("must be in 0..{n}, got {e}")));
            }
            if r.knots.is_empty() || r.weights.len() != r.knots.len() * w {
                return Err(ParamError::new("laws", format!("a law of {w} weights per knot (hidden={})", self.hidden)));
            }
        }
        let mut o_lqr = std::mem::take(&mut self.o_lqr);
        let mut pending = std::mem::take(&mut self.pending);
        o_lqr.resize(n * OBS_DIM, 0.0);
        pending.clear();
        for (e, (oe, ol)) in o.chunks_exact(OBS_DIM).zip(o_lqr.chunks_exact_mut(OBS_DIM)).enumerate() {
            let over = overrides.iter().rev().find(|(i, _)| *i == e).map(|(_, r)| r);
            pending.push(self.step_env(e, oe, over, ol));
        }
        let bad = o_lqr
            .chunks_exact(OBS_DIM)
            .enumerate()
            .find_map(|(k, row)| row[obs::POS].iter().find(|v| v.abs() as f64 > obs_limit(0)).map(|v| (k, *v)));
        if let Some((k, v)) = bad {
            self.o_lqr = o_lqr;
            self.pending = pending;
            return Err(ParamError::new(
                "observation",
                format!("'pos' of env {k} is {v} from the held position, outside the controller's range |x| <= 1e9"),
            ));
        }
        let mut a_lqr = std::mem::take(&mut self.a_lqr);
        a_lqr.resize(4 * n, 0.0);
        self.lqr.act(&o_lqr, &mut a_lqr);
        for (e, (m, row, a_law)) in pending.drain(..).enumerate() {
            self.mem[e] = m;
            if let Some(r) = row {
                self.rows[e] = r;
            }
            let a = &mut actions[4 * e..4 * e + 4];
            if m.latched {
                for i in 0..4 {
                    a[i] = a_lqr[4 * e + i] as f32;
                }
            } else {
                a.copy_from_slice(&[a_law as f32, -1.0, -1.0, -1.0]);
            }
        }
        self.o_lqr = o_lqr;
        self.a_lqr = a_lqr;
        self.pending = pending;
        Ok(())
    }
}
