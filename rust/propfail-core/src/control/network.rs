//! A trained policy network flown in the core: the observation normalisation of training
//! (SB3's `VecNormalize`), an optional feature map ([`HistoryFeatures`]), a dense network with
//! tanh or ReLU hidden layers (SB3's `MlpPolicy` actor: the deterministic action is the mean),
//! and the clip to the action space. float32 weights and arithmetic, as torch evaluates them; the
//! normalisation in f64, as numpy does, then cast.
//!
//! Batch-size independent bit for bit: each output is the same dot products in the same order
//! whatever the batch and the machine's vector width (see `dense`).

use super::features::HistoryFeatures;
use super::LqrController;
use crate::env::obs::{self, OBS_DIM};
use crate::ParamError;
use rayon::prelude::*;

/// The hidden layers' activation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Activation {
    Tanh,
    Relu,
}

impl Activation {
    pub fn from_name(name: &str) -> Result<Self, ParamError> {
        match name {
            "tanh" => Ok(Activation::Tanh),
            "relu" => Ok(Activation::Relu),
            other => Err(ParamError::new("activation", format!("expected 'tanh' or 'relu', got {other:?}"))),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Activation::Tanh => "tanh",
            Activation::Relu => "relu",
        }
    }

    fn apply(self, x: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F (checked just above).
            unsafe { apply_avx512(self, x) };
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            unsafe { apply_avx2(self, x) };
            return;
        }
        apply_generic(self, x);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2")]
unsafe fn apply_avx2(a: Activation, x: &mut [f32]) {
    apply_generic(a, x)
}

/// The same code on sixteen lanes (multiplications, additions, one division and selects, each
/// lane as the scalar code: the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,avx512f")]
unsafe fn apply_avx512(a: Activation, x: &mut [f32]) {
    apply_generic(a, x)
}

#[inline(always)]
fn apply_generic(a: Activation, x: &mut [f32]) {
    match a {
        Activation::Tanh => x.iter_mut().for_each(|v| *v = tanh(*v)),
        Activation::Relu => x.iter_mut().for_each(|v| *v = v.max(0.0)),
    }
}

/// tanh in float32 by the rational approximation Eigen uses (`generic_fast_tanh_float`): within
/// 4e-7 of the exact value everywhere (checked in the tests), multiplications, additions and one
/// division only, so that it vectorises (libm's `tanhf`, one call per element, cost more than the
/// layers' products) and gives the same bits on every vector width.
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    const CLAMP: f32 = 7.905_311;
    const A: [f32; 7] =
        [4.893_524_6e-3, 6.372_619_3e-4, 1.485_722_4e-5, 5.122_297e-8, -8.604_672e-11, 2.000_188e-13, -2.760_768_5e-16];
    const B: [f32; 4] = [4.893_525e-3, 2.268_434_6e-3, 1.185_347_1e-4, 1.198_258_4e-6];
    let c = x.clamp(-CLAMP, CLAMP);
    let x2 = c * c;
    let mut p = A[6];
    for a in A[..6].iter().rev() {
        p = x2 * p + a;
    }
    p *= c;
    let mut q = B[3];
    for b in B[..3].iter().rev() {
        q = x2 * q + b;
    }
    if x.abs() < 4e-4 {
        x
    } else {
        p / q
    }
}

/// One dense layer: y = W x + b, W of shape (outputs, inputs), row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Dense {
    pub weight: Vec<f32>,
    pub bias: Vec<f32>,
    pub inputs: usize,
    pub outputs: usize,
}

/// The largest layer width (a shipped network's is 256).
pub const MAX_WIDTH: usize = 1 << 14;
/// The most layers.
pub const MAX_LAYERS: usize = 64;

/// A dense network: every layer but the last followed by the activation.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    layers: Vec<Dense>,
    packed: Vec<Packed>,
    activation: Activation,
}

impl Mlp {
    /// Checks the shapes (each layer takes the previous one's outputs), the widths, and that
    /// every weight is finite.
    pub fn new(layers: Vec<Dense>, activation: Activation) -> Result<Self, ParamError> {
        if layers.is_empty() || layers.len() > MAX_LAYERS {
            return Err(ParamError::new("layers", format!("expected 1..={MAX_LAYERS} layers, got {}", layers.len())));
        }
        for (k, l) in layers.iter().enumerate() {
            if l.inputs == 0 || l.outputs == 0 || l.inputs > MAX_WIDTH || l.outputs > MAX_WIDTH {
                return Err(ParamError::new(
                    "layers",
                    format!("layer {k}: {} x {} is outside 1..={MAX_WIDTH}", l.outputs, l.inputs),
                ));
            }
            if l.weight.len() != l.inputs * l.outputs || l.bias.len() != l.outputs {
                return Err(ParamError::new("layers", format!("layer {k}: weight and bias do not fit its shape")));
            }
            if k > 0 && layers[k - 1].outputs != l.inputs {
                return Err(ParamError::new(
                    "layers",
                    format!("layer {k} takes {} inputs, layer {} gives {}", l.inputs, k - 1, layers[k - 1].outputs),
                ));
            }
            if !l.weight.iter().chain(&l.bias).all(|v| v.is_finite()) {
                return Err(ParamError::new("layers", format!("layer {k}: weights must be finite")));
            }
        }
        let packed = layers.iter().map(Packed::new).collect();
        Ok(Mlp { layers, packed, activation })
    }

    pub fn inputs(&self) -> usize {
        self.layers[0].inputs
    }

    pub fn outputs(&self) -> usize {
        self.layers[self.layers.len() - 1].outputs
    }

    pub fn activation(&self) -> Activation {
        self.activation
    }

    pub fn layers(&self) -> &[Dense] {
        &self.layers
    }

    /// The widest layer's outputs.
    fn width(&self) -> usize {
        self.layers.iter().map(|l| l.outputs).max().unwrap_or(0)
    }

    /// `x` (n x inputs, row-major) -> `out` (n x outputs).
    pub fn forward(&self, x: &[f32], n: usize, out: &mut [f32]) {
        self.forward_with(x, n, out, &mut Scratch::default());
    }

    /// [`Self::forward`] with the hidden activations in `scratch`, kept between calls (fresh
    /// buffers of a large batch cost their page faults on every call).
    pub fn forward_with(&self, x: &[f32], n: usize, out: &mut [f32], scratch: &mut Scratch) {
        assert_eq!(x.len(), n * self.inputs(), "inputs");
        assert_eq!(out.len(), n * self.outputs(), "outputs");
        let w = self.width();
        let Scratch { a, b } = scratch;
        for v in [&mut *a, &mut *b] {
            if v.len() < n * w {
                v.resize(n * w, 0.0);
            }
        }
        let (a, b) = (&mut a[..n * w], &mut b[..n * w]);
        if n < PARALLEL_MIN_ENVS {
            self.rows(x, out, a, b);
            return;
        }
        // Rows are independent and each row's arithmetic is the same in any chunk (the kernels'
        // contract), so the split changes no bit. Chunks of whole register groups, small enough
        // that a chunk's activations stay in L2 (one chunk per thread at 1024 envs: 83 GMAC/s;
        // chunks of 32: 118).
        let rows = PARALLEL_CHUNK_ENVS;
        let (ni, no) = (self.inputs(), self.outputs());
        x.par_chunks(rows * ni)
            .zip(out.par_chunks_mut(rows * no))
            .zip(a.par_chunks_mut(rows * w).zip(b.par_chunks_mut(rows * w)))
            .for_each(|((x, out), (a, b))| self.rows(x, out, a, b));
    }

    /// The forward pass of the rows of `x`, hidden activations in `a` and `b` (room for as many
    /// rows of the widest layer).
    fn rows(&self, x: &[f32], out: &mut [f32], a: &mut [f32], b: &mut [f32]) {
        let n = x.len() / self.inputs();
        let (mut a, mut b) = (a, b);
        let last = self.layers.len() - 1;
        for (k, l) in self.packed.iter().enumerate() {
            let input: &[f32] = if k == 0 { x } else { &a[..n * l.inputs] };
            let y = if k == last { &mut *out } else { &mut b[..n * l.outputs] };
            dense(l, input, y);
            if k != last {
                self.activation.apply(y);
                std::mem::swap(&mut a, &mut b);
            }
        }
    }
}

/// From this batch on, [`Mlp::forward_with`] splits the envs across rayon's threads. Below it
/// the threads' hand-offs cost what they save (at 100 envs on two cores: no gain, measured; at
/// 1024: 0.67 against 1.07 us per env).
const PARALLEL_MIN_ENVS: usize = 512;
/// Envs per parallel chunk: a multiple of every kernel's env group.
const PARALLEL_CHUNK_ENVS: usize = 32;

/// Two buffers of hidden activations for [`Mlp::forward_with`] (grown on demand).
#[derive(Clone, Debug, Default)]
pub struct Scratch {
    a: Vec<f32>,
    b: Vec<f32>,
}

/// Envs one block of weights is loaded for at once (register blocking): four envs of two vectors
/// each on AVX2 (and scalar code), eight accumulators; eight envs on AVX-512, one vector per block
/// and `WIDE` blocks, sixteen accumulators. Which group an env falls in changes nothing in its
/// arithmetic.
const GROUP: usize = 4;
const GROUP_AVX512: usize = 8;
/// Outputs computed at once per env: two vectors of eight.
const BLOCK: usize = 16;

/// A layer as the kernel reads it: W^T cut into blocks of `BLOCK` outputs (the last padded
/// with zeros), each block stored whole, inputs x `BLOCK`, so that the kernel streams one block's
/// weights from contiguous memory (the hardware prefetcher follows it), each input's 16 weights
/// one 64-byte-aligned cache line (where an allocation happens to start must not decide whether
/// every vector load straddles two lines: that made the same network's speed differ by ~1.5x
/// from process to process).
#[derive(Clone, Debug, PartialEq)]
struct Packed {
    wt: Vec<Line>,
    bias: Vec<f32>,
    inputs: usize,
    outputs: usize,
    padded: usize,
}

impl Packed {
    fn new(l: &Dense) -> Self {
        let padded = l.outputs.div_ceil(BLOCK) * BLOCK;
        let mut wt = vec![Line([0.0; BLOCK]); l.inputs * padded / BLOCK];
        for o in 0..l.outputs {
            let (ob, j) = (o / BLOCK * BLOCK, o % BLOCK);
            for i in 0..l.inputs {
                wt[line_index(l.inputs, ob, i)].0[j] = l.weight[o * l.inputs + i];
            }
        }
        Packed { wt, bias: l.bias.clone(), inputs: l.inputs, outputs: l.outputs, padded }
    }

    /// The weights of input `i` to outputs ob..ob + BLOCK (`ob` a multiple of `BLOCK`).
    #[inline(always)]
    fn line(&self, ob: usize, i: usize) -> &[f32; BLOCK] {
        &self.wt[line_index(self.inputs, ob, i)].0
    }

    /// The first weight of outputs ob..ob + BLOCK; input i's are `BLOCK * i` further on.
    #[inline(always)]
    fn block_ptr(&self, ob: usize) -> *const f32 {
        // from the whole buffer's pointer, so that the kernels may walk on over the block's lines
        // (`Line` is 64 bytes, unpadded: the buffer is `wt.len() * BLOCK` floats in a row)
        self.wt[line_index(self.inputs, ob, 0)..].as_ptr().cast::<f32>()
    }
}

/// Where input `i`'s weights to outputs ob..ob + BLOCK sit among a layer's lines (blocks one
/// after the other, each `inputs` lines long).
#[inline(always)]
fn line_index(inputs: usize, ob: usize, i: usize) -> usize {
    ob / BLOCK * inputs + i
}

/// One input's weights to one block of outputs: a cache line.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
struct Line([f32; BLOCK]);

/// y (n x outputs) = x (n x inputs) W^T + b. Every output of every env is the same arithmetic
/// in the same order: the products x_i w_oi summed over i in order (multiply, then add: no fused
/// multiply-add), then the bias; whatever the batch, the group an env falls in, how many blocks
/// one kernel call computes, and whether the machine runs it on AVX-512, AVX2 or scalar code.
fn dense(l: &Packed, x: &[f32], y: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU has AVX-512F (checked just above).
        unsafe { dense_avx512(l, x, y) };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        unsafe { dense_avx2(l, x, y) };
        return;
    }
    dense_with::<GROUP, 2>(l, x, y, 1, block_scalar::<GROUP>, block_scalar::<2>, block_scalar::<1>);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2")]
unsafe fn dense_avx2(l: &Packed, x: &[f32], y: &mut [f32]) {
    dense_with::<GROUP, 2>(
        l,
        x,
        y,
        1,
        |l, xs, ob, nb, out| block_avx2::<GROUP>(l, xs, ob, nb, out),
        |l, xs, ob, nb, out| block_avx2::<2>(l, xs, ob, nb, out),
        |l, xs, ob, nb, out| block_avx2::<1>(l, xs, ob, nb, out),
    );
}

/// Two blocks (32 outputs) per call for eight envs: sixteen accumulators, two weight loads and
/// eight broadcasts per input, so that the arithmetic, not the loads, bounds it (one block per
/// call: ~59 GMAC/s on the 49-256-256-4 shape; two: ~72; three, or twelve envs, no better).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,avx512f")]
unsafe fn dense_avx512(l: &Packed, x: &[f32], y: &mut [f32]) {
    dense_with::<GROUP_AVX512, GROUP>(
        l,
        x,
        y,
        WIDE,
        |l, xs, ob, nb, out| block_avx512::<GROUP_AVX512>(l, xs, ob, nb, out),
        |l, xs, ob, nb, out| block_avx512::<GROUP>(l, xs, ob, nb, out),
        |l, xs, ob, nb, out| block_avx512::<1>(l, xs, ob, nb, out),
    );
}

/// The most blocks one kernel call computes.
const WIDE: usize = 2;

/// A kernel: the sums over the inputs for outputs ob..ob + nb * BLOCK (nb <= WIDE) of G envs.
type Block<const G: usize> = fn(&Packed, [&[f32]; G], usize, usize, &mut [[f32; WIDE * BLOCK]; G]);

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn dense_with<const G: usize, const H: usize>(
    l: &Packed,
    x: &[f32],
    y: &mut [f32],
    wide: usize,
    group: Block<G>,
    half: Block<H>,
    one: Block<1>,
) {
    let (ni, no) = (l.inputs, l.outputs);
    let n = x.len() / ni;
    let mut e0 = 0;
    while e0 < n {
        let g = if n - e0 >= G {
            G
        } else if n - e0 >= H {
            H
        } else {
            1
        };
        let xs = |e: usize| &x[(e0 + e) * ni..(e0 + e + 1) * ni];
        let mut ob = 0;
        while ob < l.padded {
            let nb = if ob + wide * BLOCK <= l.padded { wide } else { 1 };
            let take = (nb * BLOCK).min(no - ob.min(no));
            let mut out = |e: usize, a: &[f32; WIDE * BLOCK]| {
                let row = (e0 + e) * no + ob;
                finish(&mut y[row..row + take], &a[..take], &l.bias[ob..ob + take]);
            };
            if g == G {
                let mut acc = [[0.0f32; WIDE * BLOCK]; G];
                group(l, std::array::from_fn(xs), ob, nb, &mut acc);
                acc.iter().enumerate().for_each(|(e, a)| out(e, a));
            } else if g == H {
                let mut acc = [[0.0f32; WIDE * BLOCK]; H];
                half(l, std::array::from_fn(xs), ob, nb, &mut acc);
                acc.iter().enumerate().for_each(|(e, a)| out(e, a));
            } else {
                let mut acc = [[0.0f32; WIDE * BLOCK]; 1];
                one(l, [xs(0)], ob, nb, &mut acc);
                out(0, &acc[0]);
            }
            ob += nb * BLOCK;
        }
        e0 += g;
    }
}

#[inline(always)]
fn finish(y: &mut [f32], acc: &[f32], bias: &[f32]) {
    for ((y, a), b) in y.iter_mut().zip(acc).zip(bias) {
        *y = a + b;
    }
}

/// The sums for `nb` blocks of `G` envs, in scalar code, one block after the other.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // the loops of `block_avx2`, lane for lane
fn block_scalar<const G: usize>(l: &Packed, xs: [&[f32]; G], ob: usize, nb: usize, acc: &mut [[f32; WIDE * BLOCK]; G]) {
    for b in 0..nb {
        let o = ob + b * BLOCK;
        for i in 0..l.inputs {
            let w = l.line(o, i);
            for e in 0..G {
                let xi = xs[e][i];
                for j in 0..BLOCK {
                    acc[e][b * BLOCK + j] += xi * w[j];
                }
            }
        }
    }
}

/// The same sums on AVX-512 registers (one of sixteen lanes per env and block; up to `WIDE`
/// blocks at once): lane for lane the same multiplications and additions as `block_scalar`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,avx512f")]
#[inline]
unsafe fn block_avx512<const G: usize>(
    l: &Packed,
    xs: [&[f32]; G],
    ob: usize,
    nb: usize,
    acc: &mut [[f32; WIDE * BLOCK]; G],
) {
    match nb {
        2 => blocks_avx512::<G, 2>(l, xs, ob, acc),
        _ => blocks_avx512::<G, 1>(l, xs, ob, acc),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,avx512f")]
#[inline]
unsafe fn blocks_avx512<const G: usize, const NB: usize>(
    l: &Packed,
    xs: [&[f32]; G],
    ob: usize,
    acc: &mut [[f32; WIDE * BLOCK]; G],
) {
    use std::arch::x86_64::*;
    const { assert!(NB <= WIDE) };
    let mut a = [[_mm512_setzero_ps(); NB]; G];
    let p: [*const f32; NB] = std::array::from_fn(|b| l.block_ptr(ob + b * BLOCK));
    for i in 0..l.inputs {
        let w: [__m512; NB] = std::array::from_fn(|b| _mm512_loadu_ps(p[b].add(i * BLOCK)));
        for e in 0..G {
            let xi = _mm512_set1_ps(*xs[e].get_unchecked(i));
            for b in 0..NB {
                a[e][b] = _mm512_add_ps(a[e][b], _mm512_mul_ps(xi, w[b]));
            }
        }
    }
    for (out, ae) in acc.iter_mut().zip(&a) {
        for (b, v) in ae.iter().enumerate() {
            _mm512_storeu_ps(out.as_mut_ptr().add(b * BLOCK), *v);
        }
    }
}

/// The same sums on AVX2 registers (two of eight lanes per env; one block after the other):
/// lane for lane the same multiplications and additions as `block_scalar`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2")]
#[inline]
unsafe fn block_avx2<const G: usize>(
    l: &Packed,
    xs: [&[f32]; G],
    ob: usize,
    nb: usize,
    acc: &mut [[f32; WIDE * BLOCK]; G],
) {
    use std::arch::x86_64::*;
    for b in 0..nb {
        let mut lo = [_mm256_setzero_ps(); G];
        let mut hi = [_mm256_setzero_ps(); G];
        let p = l.block_ptr(ob + b * BLOCK);
        for i in 0..l.inputs {
            let w = p.add(i * BLOCK);
            let (w0, w1) = (_mm256_loadu_ps(w), _mm256_loadu_ps(w.add(8)));
            for e in 0..G {
                let xi = _mm256_set1_ps(*xs[e].get_unchecked(i));
                lo[e] = _mm256_add_ps(lo[e], _mm256_mul_ps(xi, w0));
                hi[e] = _mm256_add_ps(hi[e], _mm256_mul_ps(xi, w1));
            }
        }
        for e in 0..G {
            _mm256_storeu_ps(acc[e].as_mut_ptr().add(b * BLOCK), lo[e]);
            _mm256_storeu_ps(acc[e].as_mut_ptr().add(b * BLOCK + 8), hi[e]);
        }
    }
}

/// SB3 `VecNormalize`'s observation transform, clip((x - mean) / sqrt(var + eps), +-clip), in
/// f64 as numpy computes it.
#[derive(Clone, Debug, PartialEq)]
pub struct Normalizer {
    pub mean: Vec<f64>,
    /// sqrt(var + epsilon), per entry.
    scale: Vec<f64>,
    pub clip: f64,
    pub enabled: bool,
}

impl Normalizer {
    pub fn new(mean: Vec<f64>, var: Vec<f64>, clip: f64, epsilon: f64, enabled: bool) -> Result<Self, ParamError> {
        if mean.is_empty() || var.len() != mean.len() {
            return Err(ParamError::new(
                "obs_var",
                format!("expected {} values (mean's), got {}", mean.len(), var.len()),
            ));
        }
        if !mean.iter().all(|v| v.is_finite()) {
            return Err(ParamError::new("obs_mean", "must be finite"));
        }
        if !var.iter().all(|v| v.is_finite() && *v >= 0.0) {
            return Err(ParamError::new("obs_var", "must be finite and >= 0"));
        }
        if !(clip > 0.0) {
            return Err(ParamError::new("clip_obs", format!("must be > 0, got {clip}")));
        }
        if !(epsilon.is_finite() && epsilon >= 0.0) {
            return Err(ParamError::new("epsilon", format!("must be finite and >= 0, got {epsilon}")));
        }
        let scale: Vec<f64> = var.iter().map(|v| (v + epsilon).sqrt()).collect();
        if !scale.iter().all(|s| *s > 0.0) {
            return Err(ParamError::new("obs_var", "var + epsilon must be > 0"));
        }
        Ok(Normalizer { mean, scale, clip, enabled })
    }

    pub fn size(&self) -> usize {
        self.mean.len()
    }

    /// `x` (rows of `size`) normalised in place.
    pub fn apply(&self, x: &mut [f32]) {
        if !self.enabled {
            return;
        }
        for row in x.chunks_exact_mut(self.size()) {
            for ((v, m), s) in row.iter_mut().zip(&self.mean).zip(&self.scale) {
                *v = ((f64::from(*v) - m) / s).clamp(-self.clip, self.clip) as f32;
            }
        }
    }
}

/// The latched hand-over of a residual policy to its plain LQR (Python's `ResidualLqr`
/// `handover`): once an env has been in the LQR's basin for `hold_steps` steps in a row (body yaw
/// rate >= `min_yaw_rate` rad/s, vertical component of the body z axis >= `min_up`, speed <=
/// `max_speed` m/s; compared in float32, as numpy compares the observation), the correction is
/// off for the rest of the episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Handover {
    pub hold_steps: u64,
    pub min_yaw_rate: f32,
    pub min_up: f32,
    pub max_speed: f32,
}

/// A residual network's action map: clip(LQR action + `scale` x network action, -1, 1).
pub struct Residual {
    lqr: LqrController,
    scale: f32,
    handover: Option<Handover>,
    count: Vec<u64>,
    latched: Vec<bool>,
}

impl Residual {
    /// `lqr` laid out for the policy's batch; `scale` finite and >= 0.
    pub fn new(lqr: LqrController, scale: f32, handover: Option<Handover>) -> Result<Self, ParamError> {
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(ParamError::new("scale", format!("must be finite and >= 0, got {scale}")));
        }
        let n = lqr.num_envs();
        Ok(Residual { lqr, scale, handover, count: vec![0; n], latched: vec![false; n] })
    }

    fn reset(&mut self, mask: &[bool]) {
        self.lqr.reset(mask);
        for ((c, l), &m) in self.count.iter_mut().zip(self.latched.iter_mut()).zip(mask) {
            if m {
                *c = 0;
                *l = false;
            }
        }
    }

    /// Network actions (in [-1, 1]) -> env actions, in place.
    fn apply(&mut self, obs: &[f32], actions: &mut [f32]) {
        let mut base = vec![0.0f64; actions.len()];
        self.lqr.act(obs, &mut base);
        for (k, (o, a)) in obs.chunks_exact(OBS_DIM).zip(actions.chunks_exact_mut(4)).enumerate() {
            let off = match self.handover {
                Some(h) => {
                    let v = &o[obs::VEL];
                    let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                    let inside = o[obs::RATES.start + 2] >= h.min_yaw_rate
                        && o[obs::ROT.start + 8] >= h.min_up
                        && speed <= h.max_speed;
                    self.count[k] = if inside && !self.latched[k] { self.count[k] + 1 } else { 0 };
                    self.latched[k] |= self.count[k] >= h.hold_steps;
                    self.latched[k]
                }
                None => false,
            };
            for (ai, bi) in a.iter_mut().zip(&base[4 * k..4 * k + 4]) {
                let res = if off { 0.0 } else { self.scale * *ai };
                *ai = (*bi as f32 + res).clamp(-1.0, 1.0);
            }
        }
    }

    /// Per env: count, latched, then the LQR's memory.
    fn memory(&self, out: &mut Vec<f64>) {
        for ((c, l), st) in self.count.iter().zip(&self.latched).zip(self.lqr.states()) {
            out.push(*c as f64);
            out.push(f64::from(u8::from(*l)));
            out.extend(st.to_vec());
        }
    }

    fn memory_len(&self) -> usize {
        2 + self.lqr.states().first().map_or(0, |s| s.to_vec().len())
    }

    fn set_memory(&mut self, v: &[f64]) -> Result<(), ParamError> {
        let len = self.memory_len();
        let bad = |why: &str| ParamError::new("memory", format!("residual memory: {why}"));
        if v.len() != len * self.count.len() {
            return Err(bad("wrong length"));
        }
        let mut count = self.count.clone();
        let mut latched = self.latched.clone();
        let mut states = Vec::with_capacity(self.count.len());
        for (k, c) in v.chunks_exact(len).enumerate() {
            if !(c[0] >= 0.0 && c[0].fract() == 0.0 && c[0] < 2f64.powi(63)) || !(c[1] == 0.0 || c[1] == 1.0) {
                return Err(bad("count or latch out of range"));
            }
            count[k] = c[0] as u64;
            latched[k] = c[1] == 1.0;
            states.push(c[2..].to_vec());
        }
        self.lqr.set_states(&states)?;
        self.count = count;
        self.latched = latched;
        Ok(())
    }
}

/// The whole decision of a shipped network policy over a batch: observation (num_envs x 26) ->
/// features (or the observation) -> normalised -> network -> actions clipped to [-1, 1] -> with a
/// residual, added to the LQR's (and clipped again).
pub struct NetworkPolicy {
    mlp: Mlp,
    normalizer: Normalizer,
    features: Option<HistoryFeatures>,
    residual: Option<Residual>,
    num_envs: usize,
    scratch: Scratch,
}

impl NetworkPolicy {
    pub fn new(
        mlp: Mlp,
        normalizer: Normalizer,
        features: Option<HistoryFeatures>,
        num_envs: usize,
    ) -> Result<Self, ParamError> {
        let size = features.as_ref().map_or(OBS_DIM, |f| f.size());
        if let Some(f) = &features {
            if f.num_envs() != num_envs {
                return Err(ParamError::new("features", "laid out for another batch size"));
            }
        }
        if mlp.inputs() != size {
            return Err(ParamError::new(
                "layers",
                format!("the network takes {} inputs, its input has {size}", mlp.inputs()),
            ));
        }
        if normalizer.size() != size {
            return Err(ParamError::new(
                "obs_mean",
                format!("statistics of {} entries, the network takes {size}", normalizer.size()),
            ));
        }
        if mlp.outputs() != 4 {
            return Err(ParamError::new("layers", format!("the network gives {} outputs, expected 4", mlp.outputs())));
        }
        Ok(NetworkPolicy { mlp, normalizer, features, residual: None, num_envs, scratch: Scratch::default() })
    }

    /// The same with a residual action map (its LQR laid out for this batch).
    pub fn with_residual(mut self, residual: Residual) -> Result<Self, ParamError> {
        if residual.lqr.num_envs() != self.num_envs {
            return Err(ParamError::new("residual", "the LQR is laid out for another batch size"));
        }
        self.residual = Some(residual);
        Ok(self)
    }

    pub fn num_envs(&self) -> usize {
        self.num_envs
    }

    pub fn input_size(&self) -> usize {
        self.mlp.inputs()
    }

    /// Restarts the feature memory of the envs in `mask`.
    pub fn reset(&mut self, mask: &[bool]) {
        if let Some(f) = &mut self.features {
            f.reset(mask);
        }
        if let Some(r) = &mut self.residual {
            r.reset(mask);
        }
    }

    /// The memory as numbers, for pickling: the feature map's ([`HistoryFeatures::memory`]), then
    /// the residual's (per env: hand-over count, latch, the LQR's memory); empty with neither.
    pub fn memory(&self) -> Vec<f64> {
        let mut v = self.features.as_ref().map_or_else(Vec::new, |f| f.memory());
        if let Some(r) = &self.residual {
            r.memory(&mut v);
        }
        v
    }

    /// Restores [`Self::memory`]; checked, unchanged on error.
    pub fn set_memory(&mut self, v: &[f64]) -> Result<(), ParamError> {
        let nf = self.features.as_ref().map_or(0, |f| f.memory_len() * self.num_envs);
        if v.len() < nf {
            return Err(ParamError::new("memory", format!("expected at least {nf} numbers, got {}", v.len())));
        }
        let mut features = self.features.clone();
        if let Some(f) = &mut features {
            f.set_memory(&v[..nf])?;
        }
        match &mut self.residual {
            Some(r) => r.set_memory(&v[nf..])?,
            None if v.len() == nf => {}
            None => return Err(ParamError::new("memory", format!("expected {nf} numbers, got {}", v.len()))),
        }
        self.features = features;
        Ok(())
    }

    /// Observations (num_envs x 26, finite) -> the network's normalised inputs (num_envs x
    /// `input_size`), advancing the feature memory: what [`Self::act`] feeds the network.
    pub fn inputs(&mut self, obs: &[f32]) -> Vec<f32> {
        let mut x = match &mut self.features {
            Some(f) => {
                let mut x = vec![0.0f32; self.num_envs * f.size()];
                f.step(obs, &mut x);
                x
            }
            None => obs.to_vec(),
        };
        self.normalizer.apply(&mut x);
        x
    }

    /// Observations (num_envs x 26, finite) -> actions (num_envs x 4) in [-1, 1].
    pub fn act(&mut self, obs: &[f32], out: &mut [f32]) {
        let x = self.inputs(obs);
        self.mlp.forward_with(&x, self.num_envs, out, &mut self.scratch);
        self.finish(obs, out);
    }

    /// Network actions (num_envs x 4) -> env actions, in place: clipped to [-1, 1], then with a
    /// residual added to the LQR's (advancing its memory). What [`Self::act`] does after the network.
    pub fn finish(&mut self, obs: &[f32], actions: &mut [f32]) {
        for v in actions.iter_mut() {
            *v = v.clamp(-1.0, 1.0);
        }
        if let Some(r) = &mut self.residual {
            r.apply(obs, actions);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mlp() -> Mlp {
        let mut k = 0u32;
        let mut next = || {
            k = k.wrapping_mul(1_103_515_245).wrapping_add(12_345);
            (k >> 8) as f32 / (1u32 << 24) as f32 - 0.5
        };
        let mut layer = |i: usize, o: usize| Dense {
            weight: (0..i * o).map(|_| next()).collect(),
            bias: (0..o).map(|_| next()).collect(),
            inputs: i,
            outputs: o,
        };
        let layers = vec![layer(26, 37), layer(37, 19), layer(19, 4)];
        Mlp::new(layers, Activation::Tanh).unwrap()
    }

    fn naive(m: &Mlp, x: &[f32]) -> Vec<f32> {
        let mut v: Vec<f32> = x.to_vec();
        for (k, l) in m.layers().iter().enumerate() {
            let mut y: Vec<f32> = (0..l.outputs)
                .map(|o| {
                    let dot: f64 = (0..l.inputs).map(|i| f64::from(l.weight[o * l.inputs + i]) * f64::from(v[i])).sum();
                    (dot + f64::from(l.bias[o])) as f32
                })
                .collect();
            if k + 1 < m.layers().len() {
                m.activation().apply(&mut y);
            }
            v = y;
        }
        v
    }

    #[test]
    fn forward_is_the_dense_network_and_batch_independent() {
        // 37: one thread; 600: split across threads, with a short last chunk
        for n in [37, 600] {
            forward_matches(n);
        }
    }

    fn forward_matches(n: usize) {
        let m = mlp();
        let x: Vec<f32> = (0..n * 26).map(|i| ((i * 7919) % 1000) as f32 / 500.0 - 1.0).collect();
        let mut out = vec![0.0f32; n * 4];
        m.forward(&x, n, &mut out);
        for e in 0..n {
            let want = naive(&m, &x[e * 26..(e + 1) * 26]);
            for (a, b) in out[e * 4..(e + 1) * 4].iter().zip(&want) {
                assert!((a - b).abs() < 1e-5, "{a} vs {b}");
            }
            let mut one = vec![0.0f32; 4];
            m.forward(&x[e * 26..(e + 1) * 26], 1, &mut one);
            assert_eq!(one, out[e * 4..(e + 1) * 4], "env {e}: batch 1 and batch {n} differ");
        }
    }

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        let m = mlp();
        let n = 23;
        let x: Vec<f32> = (0..n * 26).map(|i| ((i * 104_729) % 2000) as f32 / 700.0 - 1.4).collect();
        for l in &m.packed {
            let input: Vec<f32> = (0..n * l.inputs).map(|i| x[i % x.len()]).collect();
            let mut want = vec![0.0f32; n * l.outputs];
            dense_with::<GROUP, 2>(
                l,
                &input,
                &mut want,
                1,
                block_scalar::<GROUP>,
                block_scalar::<2>,
                block_scalar::<1>,
            );
            let mut wide = vec![0.0f32; n * l.outputs];
            dense_with::<GROUP, 2>(
                l,
                &input,
                &mut wide,
                WIDE,
                block_scalar::<GROUP>,
                block_scalar::<2>,
                block_scalar::<1>,
            );
            assert_eq!(wide, want, "two blocks per call");
            #[cfg(target_arch = "x86_64")]
            {
                let mut got = vec![0.0f32; n * l.outputs];
                if std::is_x86_feature_detected!("avx2") {
                    unsafe { dense_avx2(l, &input, &mut got) };
                    assert_eq!(got, want, "AVX2");
                }
                if std::is_x86_feature_detected!("avx512f") {
                    unsafe { dense_avx512(l, &input, &mut got) };
                    assert_eq!(got, want, "AVX-512");
                }
            }
        }
        // long enough for every vector width's main loop, and a remainder
        let mut t: Vec<f32> =
            (0..1001).map(|i| (i as f32 - 500.0) * 0.017 + 1e-5).chain([0.3, -2.0, 7.0, 1e-5]).collect();
        let want: Vec<f32> = t.iter().map(|v| tanh(*v)).collect();
        let mut each = [t.clone(), t.clone()];
        Activation::Tanh.apply(&mut t);
        assert_eq!(t, want);
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                unsafe { apply_avx2(Activation::Tanh, &mut each[0]) };
                assert_eq!(each[0], want, "AVX2 tanh");
            }
            if std::is_x86_feature_detected!("avx512f") {
                unsafe { apply_avx512(Activation::Tanh, &mut each[1]) };
                assert_eq!(each[1], want, "AVX-512 tanh");
            }
        }
    }

    #[test]
    fn shapes_and_weights_are_checked() {
        let bad = Dense { weight: vec![0.0; 6], bias: vec![0.0; 3], inputs: 2, outputs: 2 };
        assert_eq!(Mlp::new(vec![bad], Activation::Relu).unwrap_err().field, "layers");
        let nan = Dense { weight: vec![f32::NAN; 4], bias: vec![0.0; 2], inputs: 2, outputs: 2 };
        assert!(Mlp::new(vec![nan], Activation::Relu).unwrap_err().message.contains("finite"));
        assert_eq!(Activation::from_name("gelu").unwrap_err().field, "activation");
    }

    #[test]
    fn tanh_is_within_5e_7() {
        let mut worst = 0.0f64;
        for k in -1_200_000..=1_200_000 {
            let x = k as f32 * 1e-5;
            worst = worst.max((f64::from(tanh(x)) - f64::from(x).tanh()).abs());
        }
        for x in [-1e30f32, -50.0, 50.0, 1e30] {
            assert_eq!(tanh(x).abs(), 1.0);
        }
        assert!(worst < 5e-7, "{worst}");
    }

    #[test]
    fn normalizer_clips() {
        let n = Normalizer::new(vec![1.0, 0.0], vec![4.0, 1.0], 2.0, 0.0, true).unwrap();
        let mut x = [3.0f32, 10.0];
        n.apply(&mut x);
        assert_eq!(x, [1.0, 2.0]);
    }
}
