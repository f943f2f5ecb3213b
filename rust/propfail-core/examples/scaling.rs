//! How the batch scales over threads on this machine: `BatchEnv::step` of the
//! default task (`propfail/Quadrocopter-v0`: 100 Hz, 1 ms RK4, crashes and resets included)
//! under seeded random actions, N envs on T threads, one rate per block of steps, so the
//! machine's drift shows. Run two copies with T = 1 side by side to see what a second core
//! gives when the batch does not share anything.
//!
//! Run: `cargo run --release -p propfail-core --example scaling [-- N THREADS BLOCKS STEPS]`
//! (defaults 4096 1 12 100).

use propfail_core::env::{Autoreset, BatchEnv, TaskConfig};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use std::time::Instant;

fn main() {
    let arg = |i: usize, default: usize| std::env::args().nth(i).and_then(|a| a.parse().ok()).unwrap_or(default);
    let (n, threads, blocks, steps) = (arg(1, 4096), arg(2, 1), arg(3, 12).max(1), arg(4, 100));
    let cfg = TaskConfig::default();
    let substeps = cfg.substeps() as usize;
    let mut env = BatchEnv::new(cfg, n, 0, Some(threads)).expect("valid config");
    let mut rng = Pcg64Mcg::seed_from_u64(0);
    let actions: Vec<Vec<f64>> =
        (0..64).map(|_| (0..n * 4).map(|_| rng.random::<f64>() * 2.0 - 1.0).collect()).collect();
    for a in actions.iter().take(20) {
        env.step(a, Autoreset::NextStep).expect("finite");
    }
    let mut rates = Vec::with_capacity(blocks);
    let mut k = 0;
    for _ in 0..blocks {
        let t = Instant::now();
        for _ in 0..steps {
            env.step(&actions[k % actions.len()], Autoreset::NextStep).expect("finite");
            k += 1;
        }
        rates.push((steps * n * substeps) as f64 / t.elapsed().as_secs_f64() / 1e6);
    }
    let mut sorted = rates.clone();
    sorted.sort_by(f64::total_cmp);
    let shown: Vec<String> = rates.iter().map(|r| format!("{r:.1}")).collect();
    println!(
        "N {n}, {threads} thread(s): median {:.1} M substeps/s ({:.1} ns per substep per thread); blocks: {}",
        sorted[blocks / 2],
        threads as f64 * 1e3 / sorted[blocks / 2],
        shown.join(" ")
    );
}
