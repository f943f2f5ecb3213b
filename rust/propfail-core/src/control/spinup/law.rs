//! One spin-up law's numbers as flown: the open-loop phases, the hand-over bounds, the weights of
//! u(phi) at each knot, and the shifts an adaptive law reads in its burst.
//!
//! The arithmetic follows the Python package's numpy implementation operation for operation
//! (the same sums in the same order), so that the core gives its actions bit for bit.

use crate::error::ParamError;

/// Length of the feature vector phi.
pub const N_FEATURES: usize = 13;
/// Index of L_up (the vertical component of the angular momentum's direction) in phi.
pub const L_UP: usize = 10;
/// Length of a shift field: the shifts of the burst and coast (s) and of the 13 weights.
pub const N_ADAPT: usize = 2 + N_FEATURES;
/// When an adaptive law reads the vehicle (s into the burst).
pub const ADAPT_S: f64 = 0.1;

/// Length of one knot's weights: 13 (linear), else W1 (13 x H), b1 (H), w2 (H), b2, skip (13).
pub fn n_weights(hidden: usize) -> usize {
    if hidden == 0 {
        N_FEATURES
    } else {
        N_FEATURES * hidden + 2 * hidden + 1 + N_FEATURES
    }
}

/// One law, as the Python `SpinUpLaw` holds it (s, rad/s, weights of u(phi)).
#[derive(Clone, Debug, PartialEq)]
pub struct SpinUpLaw {
    pub full_thrust_s: f64,
    pub coast_s: f64,
    /// K rows of `n_weights(hidden)` (K = 1 without knots).
    pub weights: Vec<f64>,
    pub hidden: usize,
    pub handover_rate_error: f64,
    pub handover_up: f64,
    pub handover_hold_s: f64,
    /// Empty, or `N_ADAPT` shifts per unit of the thrust-to-weight reading.
    pub adapt: Vec<f64>,
    /// Empty, or `N_ADAPT` shifts per unit of the inertia reading.
    pub adapt_inertia: Vec<f64>,
    /// Empty, or `N_ADAPT` shifts per unit of the inertia reading's negative part.
    pub adapt_inertia_low: Vec<f64>,
    /// Empty (weights constant in time) or K >= 2 increasing times from 0 (s after the coast).
    pub knots_s: Vec<f64>,
}

impl SpinUpLaw {
    fn n_knots(&self) -> usize {
        self.knots_s.len().max(1)
    }

    /// The checks of the Python `SpinUpLaw`, each naming its field.
    pub fn validate(&self) -> Result<(), ParamError> {
        let k = &self.knots_s;
        if !k.is_empty()
            && (k.len() < 2 || k[0] != 0.0 || k.iter().any(|t| !t.is_finite()) || k.windows(2).any(|p| p[0] >= p[1]))
        {
            return Err(ParamError::new(
                "knots_s",
                format!("expected () or >= 2 finite, increasing times (s) starting at 0, got {k:?}"),
            ));
        }
        let want = self.n_knots() * n_weights(self.hidden);
        if self.weights.len() != want {
            return Err(ParamError::new(
                "weights",
                format!(
                    "expected {want} numbers for hidden={} and {} knot(s), got {}",
                    self.hidden,
                    self.n_knots(),
                    self.weights.len()
                ),
            ));
        }
        if !self.weights.iter().all(|w| w.is_finite()) {
            return Err(ParamError::new("weights", "must all be finite"));
        }
        for (name, v) in [
            ("full_thrust_s", self.full_thrust_s),
            ("coast_s", self.coast_s),
            ("handover_rate_error", self.handover_rate_error),
            ("handover_hold_s", self.handover_hold_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ParamError::new(name, format!("must be finite and >= 0, got {v}")));
            }
        }
        if !(-1.0..=1.0).contains(&self.handover_up) {
            return Err(ParamError::new("handover_up", format!("must be in [-1, 1], got {}", self.handover_up)));
        }
        for (name, s) in [
            ("adapt", &self.adapt),
            ("adapt_inertia", &self.adapt_inertia),
            ("adapt_inertia_low", &self.adapt_inertia_low),
        ] {
            if s.is_empty() {
                continue;
            }
            if self.hidden != 0 || s.len() != N_ADAPT {
                return Err(ParamError::new(
                    name,
                    format!(
                        "expected () or {N_ADAPT} numbers for a linear law (hidden=0), got {} with hidden={}",
                        s.len(),
                        self.hidden
                    ),
                ));
            }
            if !s.iter().all(|a| a.is_finite()) {
                return Err(ParamError::new(name, "must all be finite"));
            }
            if self.full_thrust_s < ADAPT_S {
                return Err(ParamError::new(
                    name,
                    format!(
                        "an adaptive law reads the vehicle in its burst: full_thrust_s must be >= {ADAPT_S} s, got {}",
                        self.full_thrust_s
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// A law as one env flies it: its phases as times since the failure, its weights per knot,
/// and its shifts (zeros where the law has none).
#[derive(Clone, Debug, PartialEq)]
pub struct LawRow {
    /// End of the full-thrust burst (s).
    pub t_full: f64,
    /// End of the coast (s): the law's clock starts here.
    pub t_coast: f64,
    pub rate_error: f64,
    pub up: f64,
    pub hold_s: f64,
    /// K >= 1 knots (s after `t_coast`); one knot: the weights are constant.
    pub knots: Vec<f64>,
    /// K rows of `n_weights(hidden)`.
    pub weights: Vec<f64>,
    pub adapt: [f64; N_ADAPT],
    pub adapt_inertia: [f64; N_ADAPT],
    pub adapt_inertia_low: [f64; N_ADAPT],
    /// The law has `adapt`.
    pub adaptive: bool,
    /// The law has `adapt_inertia` or `adapt_inertia_low`.
    pub reads_inertia: bool,
    /// The law has `adapt_inertia_low`.
    pub adaptive_low: bool,
}

fn shifts(v: &[f64]) -> [f64; N_ADAPT] {
    let mut out = [0.0; N_ADAPT];
    if v.len() == N_ADAPT {
        out.copy_from_slice(v);
    }
    out
}

impl From<&SpinUpLaw> for LawRow {
    fn from(l: &SpinUpLaw) -> Self {
        LawRow {
            t_full: l.full_thrust_s,
            t_coast: l.full_thrust_s + l.coast_s,
            rate_error: l.handover_rate_error,
            up: l.handover_up,
            hold_s: l.handover_hold_s,
            knots: if l.knots_s.is_empty() { vec![0.0] } else { l.knots_s.clone() },
            weights: l.weights.clone(),
            adapt: shifts(&l.adapt),
            adapt_inertia: shifts(&l.adapt_inertia),
            adapt_inertia_low: shifts(&l.adapt_inertia_low),
            adaptive: !l.adapt.is_empty(),
            reads_inertia: !(l.adapt_inertia.is_empty() && l.adapt_inertia_low.is_empty()),
            adaptive_low: !l.adapt_inertia_low.is_empty(),
        }
    }
}

impl LawRow {
    /// Weights per knot.
    pub fn row_len(&self) -> usize {
        self.weights.len() / self.knots.len()
    }

    /// The weights at `t` (s since the law's start) into `out`: piecewise linear between the
    /// knots, constant outside; one knot gives its row bit for bit. (A row padded with repeats
    /// of its last knot, as numpy pads a batch, gives the same bits: frac is 0 there.)
    pub fn weights_at(&self, t: f64, out: &mut [f64]) {
        let k = self.knots.len();
        let w = self.row_len();
        if k == 1 {
            out[..w].copy_from_slice(&self.weights[..w]);
            return;
        }
        let below = self.knots.iter().filter(|&&kn| t >= kn).count() as i64;
        let j = (below - 1).clamp(0, k as i64 - 1) as usize;
        let j1 = (j + 1).min(k - 1);
        let (k0, k1) = (self.knots[j], self.knots[j1]);
        let frac = if k1 > k0 { ((t - k0) / (k1 - k0)).clamp(0.0, 1.0) } else { 0.0 };
        let (r0, r1) = (&self.weights[j * w..(j + 1) * w], &self.weights[j1 * w..(j1 + 1) * w]);
        for i in 0..w {
            out[i] = r0[i] * (1.0 - frac) + r1[i] * frac;
        }
    }

    /// The row as numbers: t_full, t_coast, rate_error, up, hold_s, the three flags, K, the
    /// knots, the weights, then the three shift fields.
    pub fn to_vec(&self) -> Vec<f64> {
        let b = |x: bool| f64::from(u8::from(x));
        let mut v = vec![self.t_full, self.t_coast, self.rate_error, self.up, self.hold_s];
        v.extend_from_slice(&[b(self.adaptive), b(self.reads_inertia), b(self.adaptive_low), self.knots.len() as f64]);
        v.extend_from_slice(&self.knots);
        v.extend_from_slice(&self.weights);
        v.extend_from_slice(&self.adapt);
        v.extend_from_slice(&self.adapt_inertia);
        v.extend_from_slice(&self.adapt_inertia_low);
        v
    }

    /// The inverse of [`Self::to_vec`] for rows of `w` weights per knot; checked.
    pub fn from_vec(v: &[f64], w: usize) -> Result<Self, ParamError> {
        let bad = |why: &str| ParamError::new("state", format!("law row: {why}"));
        if v.len() < 9 || !v.iter().all(|x| x.is_finite()) {
            return Err(bad("expected finite numbers"));
        }
        let k = v[8];
        if !(k >= 1.0 && k.fract() == 0.0 && k <= 1e6) || v.len() != 9 + (k as usize) * (1 + w) + 3 * N_ADAPT {
            return Err(bad("wrong length for its knots"));
        }
        let k = k as usize;
        let (knots, rest) = v[9..].split_at(k);
        let (weights, rest) = rest.split_at(k * w);
        let arr = |s: &[f64]| -> [f64; N_ADAPT] { std::array::from_fn(|i| s[i]) };
        Ok(LawRow {
            t_full: v[0],
            t_coast: v[1],
            rate_error: v[2],
            up: v[3],
            hold_s: v[4],
            adaptive: v[5] != 0.0,
            reads_inertia: v[6] != 0.0,
            adaptive_low: v[7] != 0.0,
            knots: knots.to_vec(),
            weights: weights.to_vec(),
            adapt: arr(&rest[..N_ADAPT]),
            adapt_inertia: arr(&rest[N_ADAPT..2 * N_ADAPT]),
            adapt_inertia_low: arr(&rest[2 * N_ADAPT..]),
        })
    }

    /// Applies an adaptive law's shifts (`N_ADAPT` numbers): the burst lasts at least until the
    /// vehicle is read (`ADAPT_S`), the coast keeps a length >= 0, every knot's weights move alike.
    pub fn shift(&mut self, s: &[f64; N_ADAPT]) {
        let coast = (self.t_coast - self.t_full + s[1]).max(0.0);
        self.t_full = (self.t_full + s[0]).max(ADAPT_S);
        self.t_coast = self.t_full + coast;
        let w = self.row_len();
        for row in self.weights.chunks_exact_mut(w) {
            for (x, d) in row.iter_mut().zip(&s[2..]) {
                *x += d;
            }
        }
    }
}

/// u(phi) for one knot's weights `w`.
pub fn law_output(hidden: usize, w: &[f64], phi: &[f64; N_FEATURES]) -> f64 {
    if hidden == 0 {
        return dot13(phi, w);
    }
    let (f, h) = (N_FEATURES, hidden);
    let (w1, rest) = w.split_at(f * h);
    let (b1, rest) = rest.split_at(h);
    let (w2, rest) = rest.split_at(h);
    let (b2, skip) = (rest[0], &rest[1..]);
    let mut out = 0.0;
    for j in 0..h {
        let mut a = 0.0;
        for i in 0..f {
            a += phi[i] * w1[i * h + j];
        }
        out += (a + b1[j]).tanh() * w2[j];
    }
    out + b2 + dot13(phi, skip)
}

/// phi . w in the order of numpy's einsum on its SSE2 baseline ("nf,nf->n"): two lanes (even
/// and odd entries), the first eight taken four pairs at a time from the highest down, then the
/// rest pair by pair, the lanes added last.
fn dot13(phi: &[f64; N_FEATURES], w: &[f64]) -> f64 {
    let x: [f64; N_FEATURES] = std::array::from_fn(|i| phi[i] * w[i]);
    let mut lane = [0.0f64; 2];
    for (l, acc) in lane.iter_mut().enumerate() {
        *acc = x[l] + (x[2 + l] + (x[4 + l] + (x[6 + l] + 0.0)));
    }
    // (a + b is b + a in IEEE arithmetic: the order of the sums is what matters)
    lane[0] += x[8];
    lane[1] += x[9];
    lane[0] += x[10];
    lane[1] += x[11];
    lane[0] += x[12];
    lane[1] += 0.0;
    0.0 + (lane[0] + lane[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law(knots: Vec<f64>) -> LawRow {
        let k = knots.len().max(1);
        LawRow::from(&SpinUpLaw {
            full_thrust_s: 0.3,
            coast_s: 0.1,
            weights: (0..k * N_FEATURES).map(|i| i as f64).collect(),
            hidden: 0,
            handover_rate_error: 6.0,
            handover_up: 0.97,
            handover_hold_s: 0.3,
            adapt: vec![],
            adapt_inertia: vec![],
            adapt_inertia_low: vec![],
            knots_s: knots,
        })
    }

    #[test]
    fn weights_interpolate_between_knots_and_hold_outside() {
        let row = law(vec![0.0, 1.0]);
        let mut w = [0.0; N_FEATURES];
        row.weights_at(-1.0, &mut w);
        assert_eq!(w[0], 0.0);
        row.weights_at(0.5, &mut w);
        assert_eq!(w[0], 6.5);
        row.weights_at(3.0, &mut w);
        assert_eq!(w[0], 13.0);
        let one = law(vec![]);
        one.weights_at(5.0, &mut w);
        assert_eq!(w[3], 3.0);
    }

    #[test]
    fn the_checks_name_their_field() {
        let mut l = SpinUpLaw {
            full_thrust_s: 0.05,
            coast_s: 0.0,
            weights: vec![0.0; N_FEATURES],
            hidden: 0,
            handover_rate_error: 6.0,
            handover_up: 0.97,
            handover_hold_s: 0.3,
            adapt: vec![0.0; N_ADAPT],
            adapt_inertia: vec![],
            adapt_inertia_low: vec![],
            knots_s: vec![],
        };
        assert_eq!(l.validate().unwrap_err().field, "adapt");
        l.adapt.clear();
        l.handover_up = 2.0;
        assert_eq!(l.validate().unwrap_err().field, "handover_up");
    }

    #[test]
    fn the_dot_product_is_the_sum() {
        let phi: [f64; N_FEATURES] = std::array::from_fn(|i| i as f64);
        assert_eq!(dot13(&phi, &[1.0; N_FEATURES]), 78.0);
    }
}
