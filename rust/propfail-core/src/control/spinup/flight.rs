//! Model flights of a spin-up population: every env of a batch from the start state it holds to
//! a horizon, with the per-flight figures a planner costs them by.

use super::controller::SpinUpController;
use crate::dynamics::POS;
use crate::env::obs::{self, OBS_DIM};
use crate::env::{Autoreset, BatchEnv};
use crate::error::ParamError;

/// What must hold over the last `steps` control steps for an arrested descent: |v_z| below
/// `max_vz` and |v_xy| below `max_vxy` (m/s, observed values, judged in float32 as the
/// Python rule judges its observations).
#[derive(Clone, Copy, Debug)]
pub struct TailRule {
    pub steps: usize,
    pub max_vz: f32,
    pub max_vxy: f32,
}

/// Per flight: the lowest height flown relative to the start (m, <= 0), the control steps
/// flown (alive before the step), whether it terminated (crash, out of bounds, diverged),
/// whether it stayed settled over the tail, and its largest |v_z| over the tail (m/s).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Flights {
    pub z_min: Vec<f64>,
    pub flown: Vec<u64>,
    pub terminated: Vec<bool>,
    pub settled: Vec<bool>,
    pub vz_tail: Vec<f64>,
}

impl SpinUpController {
    /// Flies env i of `env` (no autoreset; each starts where it is) with this controller's
    /// env i for `steps` control steps, every episode started afresh; stops early once every
    /// flight has ended (terminated or truncated).
    pub fn fly(&mut self, env: &mut BatchEnv, steps: usize, tail: &TailRule) -> Result<Flights, ParamError> {
        let n = env.num_envs();
        if n != self.num_envs() {
            return Err(ParamError::new("env", format!("expected {} envs (one per flight), got {n}", self.num_envs())));
        }
        self.reset(&vec![true; n])?;
        let mut o = vec![0f32; n * OBS_DIM];
        env.observe_into(&mut o);
        let z0: Vec<f64> = env.slots().iter().map(|s| s.x[POS + 2]).collect();
        let mut out = Flights {
            z_min: vec![0.0; n],
            flown: vec![0; n],
            terminated: vec![false; n],
            settled: vec![true; n],
            vz_tail: vec![0.0; n],
        };
        let mut alive = vec![true; n];
        let mut a = vec![0f32; 4 * n];
        let mut a64 = vec![0f64; 4 * n];
        let tail_from = steps as i64 - tail.steps as i64;
        for k in 0..steps {
            self.act(&o, &[], &mut a)?;
            for (d, s) in a64.iter_mut().zip(&a) {
                *d = *s as f64;
            }
            env.step(&a64, Autoreset::Disabled)?;
            let in_tail = k as i64 >= tail_from;
            for (i, (slot, res)) in env.slots().iter().zip(env.outputs()).enumerate() {
                o[i * OBS_DIM..(i + 1) * OBS_DIM].copy_from_slice(&res.obs);
                if !alive[i] {
                    continue;
                }
                let z = slot.x[POS + 2] - z0[i];
                out.z_min[i] = out.z_min[i].min(z);
                out.flown[i] += 1;
                out.terminated[i] |= res.result.terminated;
                if in_tail {
                    let v = &res.obs[obs::VEL];
                    let vxy = (v[0] * v[0] + v[1] * v[1]).sqrt();
                    out.settled[i] &= v[2].abs() < tail.max_vz && vxy < tail.max_vxy;
                    out.vz_tail[i] = out.vz_tail[i].max(v[2].abs() as f64);
                }
                alive[i] = !(res.result.terminated || res.result.truncated);
            }
            if !alive.iter().any(|&l| l) {
                break;
            }
        }
        Ok(out)
    }
}
