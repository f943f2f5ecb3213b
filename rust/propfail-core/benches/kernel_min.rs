//! Minimum-of-many timings of the kernels, robust on a shared machine (descheduled runs only
//! make a sample slower, so the minimum over many short samples is the undisturbed cost).
//!
//! Run: `cargo bench -p propfail-core --bench kernel_min` (about 20 s). Prints ns per vehicle
//! substep for the scalar RK4 step, the lane kernels of each instruction set this CPU has at 2, 4, 8
//! and 16 lanes (the batch uses 8 for AVX-512, 4 for AVX2, 2 for the portable build), and
//! `BatchEnv::step` on one thread at N = 256 and 4096 (each available instruction set, and scalar only).
//! `KERNEL_MIN_PROFILE=1` runs only the AVX-512 batch at N = 4096 (for `perf record`),
//! `KERNEL_MIN_TWO_THREADS=1` steps the batches on a 2-thread pool, `KERNEL_MIN_DEFAULT_TASK=1`
//! uses the default task (crashes and resets included) instead of the high, wide-bounds one.

use propfail_core::dynamics::{speed_commands, Model, State, PROP, QUAT, VEL};
use propfail_core::env::{Autoreset, BatchEnv, TaskConfig};
use propfail_core::integrator::rk4_step;
use propfail_core::kernel::{self, Consts, Isa, LaneRun, Lanes};
use propfail_core::{LostSet, Vehicle};
use std::hint::black_box;
use std::time::Instant;

/// Minimum and median over `samples` of the time of `f` (s).
fn min_median(samples: usize, mut f: impl FnMut()) -> (f64, f64) {
    let mut t: Vec<f64> = (0..samples)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
    (t[0], t[samples / 2])
}

fn main() {
    let model = Model::paper();
    let v = &model.vehicle;
    let f = v.weight() / 3.0;
    let cmd = speed_commands(v, LostSet::PAPER_ONE, &[f, 0.8 * f, f, f]);
    let mut x = State::zeros();
    x[2] = 100.0;
    x[VEL] = 0.3;
    x[QUAT] = 1.0;
    x[10] = 0.5;
    x[11] = -0.2;
    x[12] = 20.0;
    for i in 0..4 {
        x[PROP + i] = cmd[i];
    }
    let reps = if std::env::var("KERNEL_MIN_PROFILE").is_ok() { 1 } else { 200 };
    let (lo, med) = min_median(2000, || {
        let mut y = x;
        for _ in 0..reps {
            y = rk4_step(black_box(&model), &y, black_box(&cmd), 1e-3);
        }
        black_box(y);
    });
    println!(
        "scalar rk4_step:          min {:6.1} ns  median {:6.1} ns per vehicle substep",
        lo / reps as f64 * 1e9,
        med / reps as f64 * 1e9
    );

    let c1 = model.kernel_consts();
    // Each instruction set at 2-16 lanes: which width suits it (`Isa::lanes`; wider than the
    // vector registers, the state spills).
    for isa in [Isa::Avx512, Isa::Avx2, Isa::Portable] {
        if !isa.available() || std::env::var("KERNEL_MIN_PROFILE").is_ok() {
            continue;
        }
        for width in [2usize, 4, 8, 16] {
            let (lo, med) = match width {
                2 => lanes::<2>(isa, &model, &c1, &x, &cmd),
                4 => lanes::<4>(isa, &model, &c1, &x, &cmd),
                8 => lanes::<8>(isa, &model, &c1, &x, &cmd),
                _ => lanes::<16>(isa, &model, &c1, &x, &cmd),
            };
            println!(
                "{width}-lane kernel ({isa:?}): min {:6.1} ns  median {:6.1} ns per vehicle substep",
                lo * 1e9,
                med * 1e9
            );
        }
    }

    let mut cfg = TaskConfig { lost: LostSet::PAPER_ONE, vehicle: Vehicle::paper(), ..TaskConfig::default() };
    cfg.start.height = 100.0;
    cfg.bounds = [1000.0, 1000.0, 1000.0];
    if std::env::var("KERNEL_MIN_DEFAULT_TASK").is_ok() {
        // The default task (propfail/Quadrocopter-v0's keywords): random actions crash now and then.
        cfg = TaskConfig::default();
    }
    println!("size_of::<Slot>() = {} bytes", std::mem::size_of::<propfail_core::env::Slot>());
    for n in [256usize, 4096] {
        let acts: Vec<f64> = (0..n * 4).map(|i| ((i * 7919) % 2001) as f64 / 1000.0 - 1.0).collect();
        for (name, isa) in [
            ("avx512", Some(Isa::Avx512)),
            ("avx2", Some(Isa::Avx2)),
            ("portable", Some(Isa::Portable)),
            ("scalar", None),
        ] {
            if std::env::var("KERNEL_MIN_PROFILE").is_ok() && (name != "avx512" || n != 4096) {
                continue;
            }
            if isa.is_some_and(|i| !i.available()) {
                continue; // (it would run the portable code at that instruction set's width)
            }
            let threads = if std::env::var("KERNEL_MIN_TWO_THREADS").is_ok() { Some(2) } else { Some(1) };
            let mut env = BatchEnv::new(cfg.clone(), n, 0, threads).expect("valid");
            env.set_isa(isa);
            let (lo, med) = min_median(if n > 1000 { 60 } else { 600 }, || {
                black_box(env.step(black_box(&acts), Autoreset::NextStep).expect("finite")[0].result.reward);
            });
            let per = (n * cfg.substeps() as usize) as f64;
            println!(
            "BatchEnv::step {} thread(s) N={n} {name:6}: min {:6.1} ns  median {:6.1} ns per vehicle substep (env step incl.)",
            threads.unwrap_or(1),
            lo / per * 1e9,
            med / per * 1e9
        );
        }
    }
}

/// Min and median seconds per vehicle substep of the `N`-lane kernel, 50 substeps per call.
fn lanes<const N: usize>(
    isa: Isa,
    model: &Model,
    c1: &propfail_core::kernel::Consts<f64>,
    x: &State,
    cmd: &[f64; 4],
) -> (f64, f64) {
    let c = Consts::gather([c1; N]);
    let x0: [Lanes<N>; 17] = std::array::from_fn(|i| Lanes([x[i]; N]));
    let cmd_l: [Lanes<N>; 4] = std::array::from_fn(|i| Lanes([cmd[i]; N]));
    let run = LaneRun { consts: &c, variant: model.variant(), cmd: &cmd_l, dt: 1e-3, substeps: 50, max_rate: 1e4 };
    let (lo, med) = min_median(2000, || {
        let mut y = black_box(x0);
        let k = kernel::advance(isa, black_box(&run), &mut y);
        black_box((k, y));
    });
    let per = (50 * N) as f64;
    (lo / per, med / per)
}
