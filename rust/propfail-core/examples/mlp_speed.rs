//! Times the core's dense network (a shipped network's shape: 49 -> 256 -> 256 -> 4, tanh) at a
//! few batch sizes, one thread, the best of seven timings each: `cargo run --release -p propfail-core --example mlp_speed`.
use propfail_core::control::{Activation, Dense, Mlp, Scratch};
use std::time::Instant;

fn main() {
    let mut k = 1u32;
    let mut next = move || {
        k = k.wrapping_mul(1_103_515_245).wrapping_add(12_345);
        (k >> 8) as f32 / (1u32 << 24) as f32 - 0.5
    };
    let mut layer = |i: usize, o: usize| Dense {
        weight: (0..i * o).map(|_| next() * 0.1).collect(),
        bias: (0..o).map(|_| next()).collect(),
        inputs: i,
        outputs: o,
    };
    let mlp = Mlp::new(vec![layer(49, 256), layer(256, 256), layer(256, 4)], Activation::Tanh).unwrap();
    let macs = (49 * 256 + 256 * 256 + 256 * 4) as f64;
    for n in std::env::args().skip(1).map(|a| a.parse::<usize>().unwrap()).chain(if std::env::args().len() > 1 {
        vec![]
    } else {
        vec![1usize, 4, 16, 100, 1024]
    }) {
        let x = vec![0.3f32; n * 49];
        let mut out = vec![0.0f32; n * 4];
        let reps = (20_000 / n).max(20);
        let mut scratch = Scratch::default();
        mlp.forward_with(&x, n, &mut out, &mut scratch);
        // the best of seven timings: a shared guest's neighbours only ever slow a run down
        let s = (0..7)
            .map(|_| {
                let t0 = Instant::now();
                for _ in 0..reps {
                    mlp.forward_with(&x, n, &mut out, &mut scratch);
                }
                t0.elapsed().as_secs_f64() / reps as f64
            })
            .fold(f64::INFINITY, f64::min);
        println!(
            "n = {n:5}: {:8.2} us per call, {:6.2} us per env, {:5.1} GMAC/s",
            s * 1e6,
            s * 1e6 / n as f64,
            macs * n as f64 / s / 1e9
        );
    }
}
