//! Criterion benchmarks of the core: `BatchEnv::step` (one control period = 10 RK4 substeps at
//! the defaults, 100 Hz / 1 ms) at N = 1 .. 65536 on the global pool, the same on one thread with
//! the lane kernel (best, AVX2, portable) and with the scalar kernel only (per-vehicle substep cost), a single
//! `integrator::rk4_step`, and one lane group alone (`kernel::advance`, 10 substeps).
//!
//! Run: `cargo bench -p propfail-core --bench step` (a few minutes). Throughput is reported in
//! env steps (elements) per second. Compare with `benchmarks/throughput.py`, which measures the
//! same through gymnasium and against numpy.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use propfail_core::dynamics::{speed_commands, Model, State, PROP, QUAT, VEL};
use propfail_core::env::{Autoreset, BatchEnv, TaskConfig};
use propfail_core::integrator::rk4_step;
use propfail_core::kernel::{self, best_isa, Consts, Isa, LaneRun, Lanes};
use propfail_core::{LostSet, Vehicle};
use std::hint::black_box;
use std::time::Duration;

const SIZES: [usize; 6] = [1, 64, 256, 1024, 4096, 65536];
/// Distinct pre-generated action batches, cycled.
const POOL: usize = 16;

/// Deterministic uniform numbers in [-1, 1) (xorshift64*), so the bench needs no RNG crate API.
fn actions(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..n * 4)
        .map(|_| {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            let u = (s.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
            2.0 * u - 1.0
        })
        .collect()
}

fn config() -> TaskConfig {
    let mut cfg = TaskConfig { lost: LostSet::PAPER_ONE, vehicle: Vehicle::paper(), ..TaskConfig::default() };
    // High start and wide bounds so random actions rarely end an episode (resets are cheap and
    // handled by NextStep when they do happen, e.g. at the 10 s time limit).
    cfg.start.height = 100.0;
    cfg.bounds = [1000.0, 1000.0, 1000.0];
    cfg
}

fn bench_batch_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("BatchEnv::step");
    group.measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1)).sample_size(20);
    for &n in &SIZES {
        let mut env = BatchEnv::new(config(), n, 0, None).expect("valid config");
        let pool: Vec<Vec<f64>> = (0..POOL).map(|k| actions(n, k as u64 + 1)).collect();
        let mut k = 0usize;
        group.throughput(Throughput::Elements(n as u64));
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                let out = env.step(black_box(&pool[k % POOL]), Autoreset::NextStep).expect("finite actions");
                black_box(out[0].result.reward);
                k += 1;
            })
        });
    }
    group.finish();

    // One core: env steps of a 4096 batch on a private 1-thread pool, lanes vs scalar only.
    let mut group = c.benchmark_group("BatchEnv::step_1thread");
    group.measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1)).sample_size(20);
    let n = 4096;
    for (name, isa) in
        [("best", Some(best_isa())), ("avx2", Some(Isa::Avx2)), ("portable", Some(Isa::Portable)), ("scalar", None)]
    {
        let mut env = BatchEnv::new(config(), n, 0, Some(1)).expect("valid config");
        env.set_isa(isa);
        let pool: Vec<Vec<f64>> = (0..POOL).map(|k| actions(n, k as u64 + 1)).collect();
        let mut k = 0usize;
        group.throughput(Throughput::Elements(n as u64));
        group.bench_function(BenchmarkId::new(name, n), |b| {
            b.iter(|| {
                let out = env.step(black_box(&pool[k % POOL]), Autoreset::NextStep).expect("finite actions");
                black_box(out[0].result.reward);
                k += 1;
            })
        });
    }
    group.finish();
}

fn bench_rk4(c: &mut Criterion) {
    let model = Model::paper();
    let v = &model.vehicle;
    let lost = LostSet::PAPER_ONE;
    let f = v.weight() / 3.0;
    let cmd = speed_commands(v, lost, &[f, 0.8 * f, f, f]);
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
    let mut group = c.benchmark_group("integrator");
    group.measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1)).sample_size(20);
    group.throughput(Throughput::Elements(1));
    group.bench_function("rk4_step", |b| {
        b.iter(|| black_box(rk4_step(black_box(&model), black_box(&x), black_box(&cmd), black_box(1e-3))))
    });
    // One lane group (2, 4 or 8 vehicles), ten substeps per call (one control step).
    let c1 = model.kernel_consts();
    for isa in [Isa::Avx512, Isa::Avx2, Isa::Portable] {
        if !isa.available() {
            continue;
        }
        let n = isa.lanes();
        group.throughput(Throughput::Elements(10 * n as u64));
        group.bench_function(format!("lanes_10_substeps/{isa:?}"), |b| match n {
            8 => b.iter(|| lane_group::<8>(isa, &model, &c1, &x, &cmd)),
            4 => b.iter(|| lane_group::<4>(isa, &model, &c1, &x, &cmd)),
            _ => b.iter(|| lane_group::<2>(isa, &model, &c1, &x, &cmd)),
        });
    }
    group.finish();
}

/// Ten substeps of one group of `N` copies of `x`.
fn lane_group<const N: usize>(isa: Isa, model: &Model, c1: &Consts<f64>, x: &State, cmd: &[f64; 4]) {
    let c = Consts::gather([c1; N]);
    let mut y: [Lanes<N>; 17] = black_box(std::array::from_fn(|i| Lanes([x[i]; N])));
    let cmd_l: [Lanes<N>; 4] = std::array::from_fn(|i| Lanes([cmd[i]; N]));
    let run = LaneRun { consts: &c, variant: model.variant(), cmd: &cmd_l, dt: 1e-3, substeps: 10, max_rate: 1e4 };
    black_box((kernel::advance(isa, black_box(&run), &mut y), y));
}

criterion_group!(benches, bench_batch_step, bench_rk4);
criterion_main!(benches);
