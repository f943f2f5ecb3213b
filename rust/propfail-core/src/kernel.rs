//! The right-hand side of Section II and the RK4 step, written once, generic over a lane type:
//! `f64` (one vehicle: the single env, a remainder, the general path) and [`Lanes`] (four or
//! eight vehicles of a batch side by side, structure of arrays).
//!
//! Both instantiations run the same IEEE operations in the same order: only correctly rounded
//! add, sub, mul, div and sqrt, no fused multiply-add and no reassociation (Rust never contracts
//! or reassociates float arithmetic on its own). Lane k of the 4-wide kernel is therefore bit for
//! bit the scalar kernel on vehicle k, on every instruction set. [`Lanes`] is a plain array whose
//! per-lane loops the compiler vectorises: SSE2 or NEON by default, AVX2 (4 lanes) or AVX-512
//! (8 lanes) through [`advance`]'s run-time dispatch, so the build stays portable (any x86-64,
//! aarch64) and no build for one machine is needed.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// What one lane needs of a number: IEEE arithmetic and a square root.
pub trait Lane:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    fn splat(v: f64) -> Self;
    fn sqrt(self) -> Self;
    /// `self / n` where `n > 0` and finite, else `self` (per lane): the quaternion renormalisation.
    fn div_if_norm(self, n: Self) -> Self;
}

impl Lane for f64 {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn div_if_norm(self, n: Self) -> Self {
        if n > 0.0 && n.is_finite() {
            self / n
        } else {
            self
        }
    }
}

/// `N` f64 lanes (one per vehicle), 64-byte aligned. Every operation is the scalar one per
/// lane, in a loop the compiler vectorises.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct Lanes<const N: usize>(pub [f64; N]);

/// Four lanes: AVX2 (or two SSE2 / NEON registers).
pub type F64x4 = Lanes<4>;
/// Eight lanes: AVX-512.
pub type F64x8 = Lanes<8>;

impl<const N: usize> Default for Lanes<N> {
    fn default() -> Self {
        Lanes([0.0; N])
    }
}

macro_rules! lanewise {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const N: usize> $tr for Lanes<N> {
            type Output = Lanes<N>;
            #[inline(always)]
            fn $f(mut self, o: Lanes<N>) -> Lanes<N> {
                for i in 0..N {
                    self.0[i] $op o.0[i];
                }
                self
            }
        }
    };
}
lanewise!(Add, add, +=);
lanewise!(Sub, sub, -=);
lanewise!(Mul, mul, *=);
lanewise!(Div, div, /=);

impl<const N: usize> Neg for Lanes<N> {
    type Output = Lanes<N>;
    #[inline(always)]
    fn neg(mut self) -> Lanes<N> {
        for i in 0..N {
            self.0[i] = -self.0[i];
        }
        self
    }
}

impl<const N: usize> Lane for Lanes<N> {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        Lanes([v; N])
    }
    #[inline(always)]
    fn sqrt(mut self) -> Self {
        for i in 0..N {
            self.0[i] = self.0[i].sqrt();
        }
        self
    }
    #[inline(always)]
    fn div_if_norm(mut self, n: Self) -> Self {
        for i in 0..N {
            self.0[i] = self.0[i].div_if_norm(n.0[i]);
        }
        self
    }
}

/// Which terms of the right-hand side are present: the same for every lane of one call.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct Variant {
    /// Thrust gains, centre-of-mass offset and wind ([`crate::dynamics::Perturbation`]).
    pub perturbed: bool,
    /// Thrust lost at high body rates (only with `perturbed`).
    pub thrust_loss: bool,
    /// [`crate::dynamics::RigidBody::Exact`]: the motors' accelerations react on the body.
    pub exact: bool,
    /// Ideal motors: the speeds are set to the command before each step.
    pub ideal: bool,
}

impl Variant {
    /// A small integer per variant (0..16), for grouping lanes.
    pub fn index(self) -> usize {
        self.perturbed as usize
            | (self.thrust_loss as usize) << 1
            | (self.exact as usize) << 2
            | (self.ideal as usize) << 3
    }
}

/// The constants of the right-hand side of one vehicle (or one per lane).
#[derive(Clone, Copy, Debug, Default)]
pub struct Consts<L> {
    pub kappa_f: L,
    pub kappa_tau: L,
    pub arm_length: L,
    pub gamma: L,
    pub gravity: L,
    pub inv_mass: L,
    pub inv_sigma: L,
    pub izz_p: L,
    pub inertia_total: [L; 3],
    pub inv_inertia_lhs: [L; 3],
    pub linear_drag: L,
    pub rotational_damping: L,
    pub gain: [L; 4],
    pub com_offset: [L; 2],
    pub thrust_loss: L,
    pub wind: [L; 3],
}

impl<const N: usize> Consts<Lanes<N>> {
    /// `N` vehicles' constants side by side.
    pub fn gather(c: [&Consts<f64>; N]) -> Self {
        macro_rules! g {
            ($($f:tt)+) => {
                Lanes(std::array::from_fn(|j| c[j].$($f)+))
            };
        }
        Consts {
            kappa_f: g!(kappa_f),
            kappa_tau: g!(kappa_tau),
            arm_length: g!(arm_length),
            gamma: g!(gamma),
            gravity: g!(gravity),
            inv_mass: g!(inv_mass),
            inv_sigma: g!(inv_sigma),
            izz_p: g!(izz_p),
            inertia_total: [g!(inertia_total[0]), g!(inertia_total[1]), g!(inertia_total[2])],
            inv_inertia_lhs: [g!(inv_inertia_lhs[0]), g!(inv_inertia_lhs[1]), g!(inv_inertia_lhs[2])],
            linear_drag: g!(linear_drag),
            rotational_damping: g!(rotational_damping),
            gain: [g!(gain[0]), g!(gain[1]), g!(gain[2]), g!(gain[3])],
            com_offset: [g!(com_offset[0]), g!(com_offset[1])],
            thrust_loss: g!(thrust_loss),
            wind: [g!(wind[0]), g!(wind[1]), g!(wind[2])],
        }
    }
}

// Array builders as plain loops: `std::array::from_fn` may stay an out-of-line call, which
// would then run without the caller's instruction set (AVX2).
#[inline(always)]
fn map3<L: Lane>(f: impl Fn(usize) -> L) -> [L; 3] {
    [f(0), f(1), f(2)]
}

#[inline(always)]
fn map4<L: Lane>(f: impl Fn(usize) -> L) -> [L; 4] {
    [f(0), f(1), f(2), f(3)]
}

#[inline(always)]
fn map17<L: Lane>(f: impl Fn(usize) -> L) -> [L; 17] {
    [f(0), f(1), f(2), f(3), f(4), f(5), f(6), f(7), f(8), f(9), f(10), f(11), f(12), f(13), f(14), f(15), f(16)]
}

use crate::dynamics::{OMEGA, PROP, QUAT, VEL};

// The equations of Section II, one function each. The scalar path (`crate::dynamics`), the
// lane kernel and the analysis (`Model::omega_dot`) all call these, so there is one copy of
// each formula; writing one twice would let the copies drift apart by an ulp and break the
// bit-for-bit agreement of lanes and scalar code.

/// Thrust of one propeller, (10): kappa_f omega^2 (N), with `kappa_f` times a gain where the
/// model has one. Written `(kappa_f omega) omega`: the order the simulator has always rounded in.
#[inline(always)]
pub fn thrust<L: Lane>(kappa_f: L, omega: L) -> L {
    kappa_f * omega * omega
}

/// Thrusts of the four propellers from their signed speeds `w`, times the gains when perturbed.
#[inline(always)]
pub fn thrusts<L: Lane>(c: &Consts<L>, v: Variant, w: &[L; 4]) -> [L; 4] {
    if v.perturbed {
        map4(|i| thrust(c.kappa_f * c.gain[i], w[i]))
    } else {
        map4(|i| thrust(c.kappa_f, w[i]))
    }
}

/// The fraction of thrust left at body rate omega = (p, q, r): 1 / (1 + c |omega|^2) with a
/// thrust-loss model, else exactly 1.
#[inline(always)]
pub fn thrust_factor<L: Lane>(c: &Consts<L>, v: Variant, omega: &[L; 3]) -> L {
    let one = L::splat(1.0);
    let [p, q, r] = *omega;
    if v.perturbed && v.thrust_loss {
        one / (one + c.thrust_loss * (p * p + q * q + r * r))
    } else {
        one
    }
}

/// First-order motors: d(omega_i)/dt = (command - omega_i) / sigma_mot.
#[inline(always)]
pub fn motor_accel<L: Lane>(c: &Consts<L>, w: &[L; 4], cmd: &[L; 4]) -> [L; 4] {
    map4(|i| (cmd[i] - w[i]) * c.inv_sigma)
}

/// Rotation matrix body-to-inertial of the unit quaternion (w, x, y, z), row-major.
#[inline(always)]
pub fn rotation_matrix<L: Lane>(q: &[L; 4]) -> [L; 9] {
    let [w, a, b, c] = *q;
    let (one, two) = (L::splat(1.0), L::splat(2.0));
    [
        one - two * (b * b + c * c),
        two * (a * b - w * c),
        two * (a * c + w * b),
        two * (a * b + w * c),
        one - two * (a * a + c * c),
        two * (b * c - w * a),
        two * (a * c - w * b),
        two * (b * c + w * a),
        one - two * (a * a + b * b),
    ]
}

/// (1): acceleration (inertial) from the thrusts `f` along the body z axis `bz` (R's third
/// column), the linear drag (against the wind when perturbed) and gravity.
#[inline(always)]
pub fn translational_accel<L: Lane>(
    c: &Consts<L>,
    v: Variant,
    vel: &[L; 3],
    bz: &[L; 3],
    f: &[L; 4],
    eta: L,
) -> [L; 3] {
    let f_sum = f[0] + f[1] + f[2] + f[3];
    let zero = L::splat(0.0);
    let grav = [zero, zero, -c.gravity];
    let d = c.linear_drag * c.inv_mass;
    if v.perturbed {
        let s = f_sum * eta * c.inv_mass;
        map3(|i| bz[i] * s + (c.wind[i] - vel[i]) * d + grav[i])
    } else {
        let s = f_sum * c.inv_mass;
        map3(|i| bz[i] * s - vel[i] * d + grav[i])
    }
}

/// (8), (9), (11): body torque from the arm moments (thrust scaled by `eta`, arms shifted by
/// the centre-of-mass offset when perturbed), the reaction torques, yaw drag and rotational
/// damping.
#[inline(always)]
pub fn body_torque<L: Lane>(c: &Consts<L>, v: Variant, f: &[L; 4], eta: L, omega: &[L; 3]) -> [L; 3] {
    let [p, q, r] = *omega;
    let l = c.arm_length;
    // tau_i = (-1)^(i+1) kappa_tau f_i: propellers 1, 3 push yaw positive.
    let yaw = c.kappa_tau * (f[0] - f[1] + f[2] - f[3]);
    let cd = c.rotational_damping;
    if v.perturbed {
        let [cx, cy] = c.com_offset;
        let fs = (f[0] + f[1] + f[2] + f[3]) * eta;
        [(f[1] - f[3]) * l * eta - cy * fs - cd * p, (f[2] - f[0]) * l * eta + cx * fs - cd * q, yaw - c.gamma * r]
    } else {
        [(f[1] - f[3]) * l - cd * p, (f[2] - f[0]) * l - cd * q, yaw - c.gamma * r]
    }
}

/// (7): angular momentum in the body frame, H = I^T omega + (0, 0, I_zz^P omega_sum), of the
/// body and the propellers spinning at signed speeds `w`.
#[inline(always)]
pub fn angular_momentum<L: Lane>(c: &Consts<L>, omega: &[L; 3], w: &[L; 4]) -> [L; 3] {
    let [p, q, r] = *omega;
    let omega_sum = w[0] + w[1] + w[2] + w[3];
    let it = c.inertia_total;
    [it[0] * p, it[1] * q, it[2] * r + c.izz_p * omega_sum]
}

/// (4): the rigid body with the propellers' angular momentum H ([`angular_momentum`]):
/// d(omega)/dt = I_lhs^-1 (tau - omega x H), with the motors' reaction
/// -I_zz^P sum(d omega_i / dt) on z for the exact rigid body (`w_dot`, unused otherwise).
#[inline(always)]
pub fn rotational_accel<L: Lane>(
    c: &Consts<L>,
    v: Variant,
    omega: &[L; 3],
    w: &[L; 4],
    w_dot: &[L; 4],
    torque: &[L; 3],
) -> [L; 3] {
    let [p, q, r] = *omega;
    let h = angular_momentum(c, omega, w);
    let cross = [q * h[2] - r * h[1], r * h[0] - p * h[2], p * h[1] - q * h[0]];
    let mut rhs = [torque[0] - cross[0], torque[1] - cross[1], torque[2] - cross[2]];
    if v.exact {
        rhs[2] = rhs[2] - c.izz_p * (w_dot[0] + w_dot[1] + w_dot[2] + w_dot[3]);
    }
    let inv = c.inv_inertia_lhs;
    [rhs[0] * inv[0], rhs[1] * inv[1], rhs[2] * inv[2]]
}

/// The attitude kinematics q' = 1/2 q (x) (0, omega).
#[inline(always)]
pub fn quaternion_rate<L: Lane>(quat: &[L; 4], omega: &[L; 3]) -> [L; 4] {
    let [qw, qx, qy, qz] = *quat;
    let [p, q, r] = *omega;
    let half = L::splat(0.5);
    [
        half * (-qx * p - qy * q - qz * r),
        half * (qw * p + qy * r - qz * q),
        half * (qw * q + qz * p - qx * r),
        half * (qw * r + qx * q - qy * p),
    ]
}

/// The quaternion scaled to unit norm (RK4 does not keep the norm, and a drifting norm would
/// scale the thrust direction); one that is zero or not finite is left as it is.
#[inline(always)]
pub fn normalized<L: Lane>(q: &[L; 4]) -> [L; 4] {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    map4(|i| q[i].div_if_norm(n))
}

/// The full right-hand side: (1), (4)-(11) and the first-order motors. `cmd` are the signed
/// commanded propeller speeds. Multiplications by exactly 1 and additions of exactly 0 of the
/// nominal model are kept where the scalar code always had them, so the bits are unchanged.
#[inline(always)]
pub fn derivative<L: Lane>(c: &Consts<L>, v: Variant, x: &[L; 17], cmd: &[L; 4]) -> [L; 17] {
    let vel = [x[VEL], x[VEL + 1], x[VEL + 2]];
    let quat = [x[QUAT], x[QUAT + 1], x[QUAT + 2], x[QUAT + 3]];
    let omega = [x[OMEGA], x[OMEGA + 1], x[OMEGA + 2]];
    let w = [x[PROP], x[PROP + 1], x[PROP + 2], x[PROP + 3]];
    let w_dot = motor_accel(c, &w, cmd);
    let f = thrusts(c, v, &w);
    let eta = thrust_factor(c, v, &omega);
    // Only R's third column (the body z axis) enters (1); the rest is optimised away.
    let rot = rotation_matrix(&quat);
    let acc = translational_accel(c, v, &vel, &[rot[2], rot[5], rot[8]], &f, eta);
    let torque = body_torque(c, v, &f, eta, &omega);
    let omega_dot = rotational_accel(c, v, &omega, &w, &w_dot, &torque);
    let quat_dot = quaternion_rate(&quat, &omega);
    [
        vel[0],
        vel[1],
        vel[2],
        acc[0],
        acc[1],
        acc[2],
        quat_dot[0],
        quat_dot[1],
        quat_dot[2],
        quat_dot[3],
        omega_dot[0],
        omega_dot[1],
        omega_dot[2],
        w_dot[0],
        w_dot[1],
        w_dot[2],
        w_dot[3],
    ]
}

/// One classical RK4 step of length `dt` with the command held, then the quaternion
/// renormalised (RK4 does not keep the unit norm).
#[inline(always)]
pub fn rk4<L: Lane>(c: &Consts<L>, v: Variant, x: &[L; 17], cmd: &[L; 4], dt: f64) -> [L; 17] {
    let mut x0 = *x;
    if v.ideal {
        x0[PROP..PROP + 4].copy_from_slice(cmd);
    }
    let h = L::splat(0.5 * dt);
    let full = L::splat(dt);
    let k1 = derivative(c, v, &x0, cmd);
    let k2 = derivative(c, v, &map17(|i| x0[i] + k1[i] * h), cmd);
    let k3 = derivative(c, v, &map17(|i| x0[i] + k2[i] * h), cmd);
    let k4 = derivative(c, v, &map17(|i| x0[i] + k3[i] * full), cmd);
    let two = L::splat(2.0);
    let sixth = L::splat(dt / 6.0);
    let mut out = map17(|i| x0[i] + (k1[i] + (k2[i] + k3[i]) * two + k4[i]) * sixth);
    normalize_quaternion(&mut out);
    out
}

/// Renormalises the quaternion of a state in place ([`normalized`]).
#[inline(always)]
pub fn normalize_quaternion<L: Lane>(x: &mut [L; 17]) {
    let q = normalized(&[x[QUAT], x[QUAT + 1], x[QUAT + 2], x[QUAT + 3]]);
    x[QUAT..QUAT + 4].copy_from_slice(&q);
}

/// Whether a state may be kept after a substep and the next one run without a per-vehicle
/// decision: finite, body rate within `max_rate`, above the ground (z > 0). For every lane.
#[inline(always)]
fn clear<const N: usize>(x: &[Lanes<N>; 17], max_rate2: f64) -> bool {
    let mut ok = true;
    for j in 0..N {
        let mut finite = true;
        for v in x {
            finite &= v.0[j].is_finite();
        }
        let (p, q, r) = (x[OMEGA].0[j], x[OMEGA + 1].0[j], x[OMEGA + 2].0[j]);
        ok &= finite & (p * p + q * q + r * r <= max_rate2) & (x[2].0[j] > 0.0);
    }
    ok
}

/// The arguments of one lane run.
pub struct LaneRun<'a, const N: usize> {
    pub consts: &'a Consts<Lanes<N>>,
    pub variant: Variant,
    pub cmd: &'a [Lanes<N>; 4],
    pub dt: f64,
    pub substeps: u32,
    pub max_rate: f64,
}

/// A lane state to copy out after one substep of a run: (substep, where to).
pub type Keep<'a, const N: usize> = Option<(u32, &'a mut [Lanes<N>; 17])>;

/// Copies `next`, the state after substep `k`, out if `keep` asks for that substep.
#[inline(always)]
fn keep_if<const N: usize>(keep: &mut Keep<'_, N>, k: u32, next: &[Lanes<N>; 17]) {
    if let Some((at, out)) = keep.as_mut() {
        if *at == k {
            **out = *next;
        }
    }
}

#[inline(always)]
fn advance_body<const N: usize>(r: &LaneRun<'_, N>, x: &mut [Lanes<N>; 17], mut keep: Keep<'_, N>) -> u32 {
    let max_rate2 = r.max_rate * r.max_rate;
    for k in 0..r.substeps {
        let next = rk4(r.consts, r.variant, x, r.cmd, r.dt);
        if !clear(&next, max_rate2) {
            return k;
        }
        *x = next;
        keep_if(&mut keep, k, &next);
    }
    r.substeps
}

/// The arguments of a lane run whose command changes from substep to substep (the action
/// delay); `cmd.len()` substeps at most.
pub struct PlanRun<'a, const N: usize> {
    pub consts: &'a Consts<Lanes<N>>,
    pub variant: Variant,
    /// Speed commands of each substep.
    pub cmd: &'a [[Lanes<N>; 4]],
    pub dt: f64,
    pub max_rate: f64,
}

#[inline(always)]
fn advance_planned_body<const N: usize>(r: &PlanRun<'_, N>, x: &mut [Lanes<N>; 17], mut keep: Keep<'_, N>) -> u32 {
    let max_rate2 = r.max_rate * r.max_rate;
    for (k, cmd) in r.cmd.iter().enumerate() {
        let next = rk4(r.consts, r.variant, x, cmd, r.dt);
        if !clear(&next, max_rate2) {
            return k as u32;
        }
        *x = next;
        keep_if(&mut keep, k as u32, &next);
    }
    r.cmd.len() as u32
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2")]
fn advance_planned_avx2<const N: usize>(r: &PlanRun<'_, N>, x: &mut [Lanes<N>; 17], keep: Keep<'_, N>) -> u32 {
    advance_planned_body(r, x, keep)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,avx512f,avx512dq")]
fn advance_planned_avx512<const N: usize>(r: &PlanRun<'_, N>, x: &mut [Lanes<N>; 17], keep: Keep<'_, N>) -> u32 {
    advance_planned_body(r, x, keep)
}

fn advance_planned_portable<const N: usize>(r: &PlanRun<'_, N>, x: &mut [Lanes<N>; 17], keep: Keep<'_, N>) -> u32 {
    advance_planned_body(r, x, keep)
}

/// [`advance`] with a command per substep ([`PlanRun`]); `keep = Some((k, out))` copies the
/// state after substep k, if taken, to `out` (for the observation delay line). Same bits as the
/// scalar kernel per lane, on every instruction set.
#[inline]
pub fn advance_planned<const N: usize>(isa: Isa, r: &PlanRun<'_, N>, x: &mut [Lanes<N>; 17], keep: Keep<'_, N>) -> u32 {
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 if Isa::Avx512.available() => {
            // SAFETY: the CPU has these features (checked just above).
            unsafe { advance_planned_avx512(r, x, keep) }
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 if Isa::Avx2.available() => {
            // SAFETY: as above.
            unsafe { advance_planned_avx2(r, x, keep) }
        }
        _ => advance_planned_portable(r, x, keep),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2")]
fn advance_avx2<const N: usize>(r: &LaneRun<'_, N>, x: &mut [Lanes<N>; 17], keep: Keep<'_, N>) -> u32 {
    advance_body(r, x, keep)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,avx512f,avx512dq")]
fn advance_avx512<const N: usize>(r: &LaneRun<'_, N>, x: &mut [Lanes<N>; 17], keep: Keep<'_, N>) -> u32 {
    advance_body(r, x, keep)
}

fn advance_portable<const N: usize>(r: &LaneRun<'_, N>, x: &mut [Lanes<N>; 17], keep: Keep<'_, N>) -> u32 {
    advance_body(r, x, keep)
}

/// Instruction set of the lane kernel: chosen at run time, overridable for tests and benchmarks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// Whatever the build's baseline gives (SSE2 on x86-64, NEON on aarch64); 2 lanes, the
    /// width of those 128-bit vectors (4 lanes of them ran slower than the scalar kernel).
    Portable,
    /// AVX2, 4 lanes (x86-64 with the feature, detected at run time).
    Avx2,
    /// AVX-512F, 8 lanes (x86-64 with the feature, detected at run time).
    Avx512,
}

impl Isa {
    /// Vehicles per lane group.
    pub fn lanes(self) -> usize {
        match self {
            Isa::Avx512 => 8,
            Isa::Avx2 => 4,
            Isa::Portable => 2,
        }
    }

    /// Whether this CPU can run it.
    pub fn available(self) -> bool {
        match self {
            Isa::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => std::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => {
                std::is_x86_feature_detected!("avx2")
                    && std::is_x86_feature_detected!("avx512f")
                    && std::is_x86_feature_detected!("avx512dq")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }
}

/// The best instruction set this CPU has for the lane kernel.
pub fn best_isa() -> Isa {
    [Isa::Avx512, Isa::Avx2].into_iter().find(|i| i.available()).unwrap_or(Isa::Portable)
}

/// Up to `r.substeps` RK4 substeps of `N` vehicles side by side, stopping before the first
/// substep after which any lane is not clear (non-finite, too fast a body rate, or at the
/// ground): the caller then finishes those substeps per vehicle with the scalar kernel, which
/// gives the same bits. Returns the number of substeps taken; `x` holds the state after them.
/// An instruction set this CPU lacks runs the portable code (the same bits).
#[inline]
pub fn advance<const N: usize>(isa: Isa, r: &LaneRun<'_, N>, x: &mut [Lanes<N>; 17]) -> u32 {
    advance_keeping(isa, r, x, None)
}

/// [`advance`], copying the state after substep k of the run to `out` if taken, with
/// `keep = Some((k, out))` (for the observation delay line).
#[inline]
pub fn advance_keeping<const N: usize>(isa: Isa, r: &LaneRun<'_, N>, x: &mut [Lanes<N>; 17], keep: Keep<'_, N>) -> u32 {
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 if Isa::Avx512.available() => {
            // SAFETY: the CPU has these features (checked just above; std caches the detection).
            unsafe { advance_avx512(r, x, keep) }
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 if Isa::Avx2.available() => {
            // SAFETY: as above.
            unsafe { advance_avx2(r, x, keep) }
        }
        _ => advance_portable(r, x, keep),
    }
}
