"""The `RecoveryController` as a `Graph` program (the float32 counterpart of
`control/recovery.rs`, `recovery_memory.rs` and `detector.rs`): the healthy hover LQR with
integral action, the residual-torque detector and its identification, and the paper's cascade
for every flown lost set, the one identified selected (and started afresh at a switch).

Lost sets are four 0 / 1 flags here (propellers 1..4), not bits; the tables of the detector
(flown set, candidates, omega_n per set) are one-hot products. All ten cascades run every
step; only the flown one's action is used, and a switch restarts its memory as the core does.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._layout import OBS
from ..policies.recovery import detector
from .graph import Graph, Value
from .programs import _range, compensated_add, lqr_cascade

__all__ = ["recovery_program"]


def _flags(bits: int) -> list[float]:
    return [float(bits >> i & 1) for i in range(4)]


def _index(g: Graph, flags: Value) -> Value:
    """The bits of a flag vector as one number 0..15."""
    return g.sum(g.mul(flags, g.const([1.0, 2.0, 4.0, 8.0])))


def _one_hot(g: Graph, index: Value, values: list[int]) -> Value:
    """(index == v) for each v, as flags."""
    v = g.const([float(x) for x in values])
    return g.logical_and(g.ge(index, g.sub(v, 0.5)), g.le(index, g.add(v, 0.5)))


def _dot(g: Graph, a: Value, b: Value) -> Value:
    return g.sum(g.mul(a, b))


def _motor_step(g: Graph, kf: float, sigma: float, w0: Value, cmd: Value, interval: tuple[float, float, float]) -> tuple[Value, Value]:
    """detector.rs `motor_step`: (end speeds, mean thrust) of the nominal first-order motor."""
    wc = g.sqrt(g.div(g.max(cmd, 0.0), kf))
    if sigma <= 0.0:
        return wc, g.mul(g.mul(wc, wc), kf)
    a, c1, c2 = interval
    d = g.sub(w0, wc)
    mean = g.mul(g.add(g.add(g.mul(wc, wc), g.mul(g.mul(g.mul(wc, d), 2.0), c1)), g.mul(g.mul(d, d), c2)), kf)
    return g.add(wc, g.mul(d, a)), mean


def recovery_program(c: Any) -> Graph:
    """The whole decision of a `propfail.baselines.RecoveryController` (its settings as built)."""
    v = c.vehicle
    g = Graph(obs_size=26)
    obs = g.obs
    dt = float(c.dt)
    kf, sigma = float(v.kappa_f), float(v.sigma_mot)
    f_min, f_max = float(v.f_min), float(v.f_max)
    span = f_max - f_min
    ib = np.array(v.inertia_body, dtype=np.float64)
    it = np.array(v.inertia_total, dtype=np.float64)
    arm, kt = float(v.arm_length), float(v.kappa_tau)
    units = np.array([arm, arm, kt])
    m_delay, frac = int(c._delay_steps), float(c._delay_frac)
    from_obs = c.thrust_model == "obs"
    motor = [detector.motor_interval(sigma, d) for d in (dt, frac, dt - frac)]

    rates = g.take(obs, _range("rates"))
    thrust = g.take(obs, _range("thrust"))
    fresh = g.state("recovery_fresh", 1, 1.0)
    # -- the memory, and its first values at an episode's start (recovery.rs `step`)
    lo1, hi1 = g.min(g.slice(thrust, 0, 1), g.slice(thrust, 1, 2)), g.max(g.slice(thrust, 0, 1), g.slice(thrust, 1, 2))
    lo2, hi2 = g.min(g.slice(thrust, 2, 3), g.slice(thrust, 3, 4)), g.max(g.slice(thrust, 2, 3), g.slice(thrust, 3, 4))
    median = g.mul(g.add(g.max(lo1, lo2), g.min(hi1, hi2)), 0.5)  # the middle two of the sorted four
    model = g.where(g.lt(thrust, f_min), median, thrust)
    w_slot = g.state("recovery_w", 4, 0.0)
    w = g.where(fresh, g.sqrt(g.div(g.max(model, 0.0), kf)), w_slot)
    hist_slot = g.state("recovery_hist", 4 * (m_delay + 2), 0.0)
    hist = g.where(fresh, g.concat(*[model] * (m_delay + 2)), hist_slot)
    prev_rates_slot, prev_thrust_slot = g.state("recovery_prev_rates", 3, 0.0), g.state("recovery_prev_thrust", 4, 0.0)
    prev_rates = g.where(fresh, rates, prev_rates_slot)
    prev_thrust = g.where(fresh, thrust, prev_thrust_slot)
    lost_slot, recovering_slot = g.state("recovery_lost", 4, 0.0), g.state("recovery_recovering", 1, 0.0)
    flown_slot = g.state("recovery_flown", 4, 0.0)
    lost, recovering, flown = (g.where(fresh, 0.0, x) for x in (lost_slot, recovering_slot, flown_slot))
    quiet_slot = g.state("recovery_quiet", 1, 0.0)  # control steps until the detector is armed again
    quiet = g.where(fresh, 0.0, quiet_slot)
    run_slot, run_r_slot, run_f_slot = g.state("recovery_run", 1, 0.0), g.state("recovery_run_r", 3, 0.0), g.state("recovery_run_f", 4, 0.0)
    run, run_r, run_f = (g.where(fresh, 0.0, x) for x in (run_slot, run_r_slot, run_f_slot))
    bias_slot = g.state("recovery_bias", 3, 0.0)
    bias = g.where(fresh, 0.0, bias_slot)
    start = fresh

    # -- detect (recovery.rs `detect`)
    if from_obs:
        favg = g.mul(g.add(prev_thrust, thrust), 0.5)
        w0 = g.sqrt(g.div(g.max(prev_thrust, 0.0), kf))
        w1 = g.sqrt(g.div(g.max(thrust, 0.0), kf))
        w_next = w
    else:
        w0 = w
        entry = lambda k: g.slice(hist, 4 * k, 4 * k + 4)  # noqa: E731
        if frac > 0.0:
            wm, f_first = _motor_step(g, kf, sigma, w0, entry(m_delay + 1), motor[1])
            w1, f_second = _motor_step(g, kf, sigma, wm, entry(m_delay), motor[2])
            favg = g.div(g.add(g.mul(f_first, frac), g.mul(f_second, dt - frac)), dt)
        else:
            w1, favg = _motor_step(g, kf, sigma, w0, entry(m_delay), motor[0])
        w_next = g.where(start, w, w1)
    running = g.logical_not(lost)
    favg, w0, w1 = (g.mul(x, running) for x in (favg, w0, w1))
    spin = g.const(detector.SPIN)

    def omega_dot(om: Value, ws: Value) -> Value:
        f = [g.slice(favg, i, i + 1) for i in range(4)]
        tau = g.concat(g.mul(g.sub(f[1], f[3]), arm), g.mul(g.sub(f[2], f[0]), arm),
                       g.sub(g.mul(g.sub(g.add(g.sub(f[0], f[1]), f[2]), f[3]), kt), g.mul(g.slice(om, 2, 3), float(v.gamma))))
        o = [g.slice(om, i, i + 1) for i in range(3)]
        h = [g.mul(o[0], it[0]), g.mul(o[1], it[1]), g.add(g.mul(o[2], it[2]), g.mul(ws, float(v.prop_inertia[1])))]
        cross = g.concat(g.sub(g.mul(o[1], h[2]), g.mul(o[2], h[1])), g.sub(g.mul(o[2], h[0]), g.mul(o[0], h[2])),
                         g.sub(g.mul(o[0], h[1]), g.mul(o[1], h[0])))
        return g.div(g.sub(tau, cross), g.const(ib))

    a0 = omega_dot(prev_rates, _dot(g, w0, spin))
    a1 = omega_dot(rates, _dot(g, w1, spin))
    pred = g.mul(g.add(a0, a1), 0.5)
    to_force = g.const(ib / units)
    raw = g.where(start, 0.0, g.mul(g.sub(g.div(g.sub(rates, prev_rates), dt), pred), to_force))
    r = g.sub(raw, bias)
    mag = g.norm(r)
    scale = g.norm(g.mul(pred, to_force))
    thr = g.add(g.where(recovering, float(c.threshold_recovering), float(c.threshold)), g.mul(scale, float(c.relative_threshold)))
    n_lost = g.sum(lost)
    armed = g.logical_and(g.logical_and(g.logical_not(start), g.le(quiet, 0.0)), g.lt(n_lost, 2.5))
    alarm = g.logical_and(armed, g.gt(mag, thr))
    if float(c.bias_time) > 0.0:
        gain = min(dt / float(c.bias_time), 1.0)
        bias = g.where(g.logical_or(alarm, start), bias, g.add(bias, g.mul(g.sub(raw, bias), gain)))
    run = g.where(alarm, g.add(run, 1.0), 0.0)
    run_r = g.where(alarm, g.add(run_r, r), 0.0)
    run_f = g.where(alarm, g.add(run_f, favg), 0.0)
    # identification (detector.rs `identify`): the first best-fitting candidate, by its misfit
    persisted = g.ge(run, float(c.persist) - 0.5)
    sig_t = detector.SIGNATURES.T  # (3, 4)
    nr = _dot(g, run_r, run_r)
    best_err, best = g.const(np.inf), g.const([0.0] * 4)
    lost_index = _index(g, lost)
    none_lost = g.lt(lost_index, 0.5)
    for cand in detector.FLOWN_SETS:  # the order the core tries them (the singles first)
        cf = _flags(cand)
        s = g.neg(g.matvec(sig_t, g.mul(run_f, g.const(cf))))
        ns = _dot(g, s, s)
        alpha = g.clip(g.div(_dot(g, run_r, s), g.max(ns, 1e-30)), 0.0, 1.5)
        d = g.sub(run_r, g.mul(s, alpha))
        err = g.div(_dot(g, d, d), g.max(nr, 1e-12))
        if bin(cand).count("1") == 1:  # a single: a candidate unless lost, and while fewer than three are
            allowed = g.logical_and(g.logical_not(_dot(g, lost, g.const(cf))), g.lt(n_lost, 2.5))
        else:
            allowed = none_lost
        better = g.logical_and(g.logical_and(allowed, g.gt(ns, 0.0)), g.lt(err, g.sub(best_err, 1e-9)))
        best_err = g.where(better, err, best_err)
        best = g.where(better, g.const(cf), best)
    identified = g.le(g.sqrt(best_err), float(c.max_misfit))
    switch = g.logical_and(persisted, identified)
    run, run_r, run_f = (g.where(persisted, 0.0, x) for x in (run, run_r, run_f))
    new_lost = g.where(switch, g.max(lost, best), lost)
    index = _index(g, new_lost)
    hot16 = _one_hot(g, index, list(range(16)))
    flown_table = np.array([_flags(detector.flown_set(b)) if 0 < b < 15 else [0.0] * 4 for b in range(16)]).T  # (4, 16)
    new_flown = g.where(switch, g.matvec(flown_table, hot16), flown)
    recovering = g.logical_or(recovering, switch)
    quiet = g.where(switch, float(c.holdoff_steps), quiet)
    bias = g.where(switch, 0.0, bias)
    w_next = g.where(g.logical_and(switch, new_lost), 0.0, w_next)

    # -- the integral of the position error, shared by the healthy and the recovery loops
    flown_index = _index(g, new_flown)
    hot_flown = _one_hot(g, flown_index, list(detector.FLOWN_SETS))
    wn = {b: float(c._designs[b].options()["omega_n"]) for b in detector.FLOWN_SETS}
    cubed = g.sum(g.mul(hot_flown, g.const([wn[b] ** 3 for b in detector.FLOWN_SETS])))
    ki = g.where(recovering, g.mul(cubed, float(c.integral_gain)), float(c.healthy_integral_gain))
    e = g.take(obs, _range("pos"))
    inside = g.logical_and(g.lt(g.abs(e), float(c.integral_band)), g.logical_not(start))
    integral = compensated_add(g, "recovery_integral", 3, g.where(inside, g.mul(g.mul(e, ki), dt), 0.0),
                               -float(c.integral_limit), float(c.integral_limit), restart=start)

    # -- healthy: the hover LQR on four propellers (recovery.rs `healthy_forces`)
    wn_h, zeta = float(c.omega_n), float(c.zeta)
    acc = g.sub(g.sub(g.mul(g.take(obs, _range("vel")), -2.0 * zeta * wn_h), g.mul(e, wn_h * wn_h)), integral)
    ax, ay, az = g.slice(acc, 0, 1), g.slice(acc, 1, 2), g.slice(acc, 2, 3)
    gravity = float(v.gravity)
    h = g.sqrt(g.add(g.mul(ax, ax), g.mul(ay, ay)))
    h_max = g.mul(g.max(g.add(az, gravity), 0.1 * gravity), float(np.tan(c.max_tilt)))
    shrink = g.where(g.gt(h, h_max), g.div(h_max, g.max(h, 1e-12)), 1.0)
    td = g.concat(g.mul(ax, shrink), g.mul(ay, shrink), g.add(az, gravity))
    norm = g.max(g.norm(td), 1e-6)
    n_des = g.div(td, norm)
    rot = OBS["rot"].start
    nb = [_dot(g, g.take(obs, [rot + i, rot + 3 + i, rot + 6 + i]), n_des) for i in range(2)]
    base = g.mul(norm, float(v.mass) / 4.0)
    gain = np.asarray(c.healthy_gain, dtype=np.float64)
    x = g.concat(rates, nb[0], nb[1], g.sub(thrust, base))
    u = g.matvec(-gain, g.slice(x, 0, gain.shape[1]))
    healthy = g.sub(g.mul(g.sub(g.clip(g.add(base, u), f_min, f_max), f_min), 2.0 / span), 1.0)

    # -- recovering: the paper's cascade of the flown set, on the integral-shifted position
    action = healthy
    for j, b in enumerate(detector.FLOWN_SETS):
        d = c._designs[b].design_numbers()
        shifted = g.concat(g.add(e, g.div(integral, wn[b] * wn[b])), g.slice(obs, 3, 26))
        a_b = lqr_cascade(g, shifted, d, prefix=f"lqr{b:04b}", restart=switch)
        action = g.where(g.logical_and(recovering, g.slice(hot_flown, j, j + 1)), a_b, action)

    cmd = g.add(g.mul(g.add(g.clip(action, -1.0, 1.0), 1.0), 0.5 * span), f_min)
    for slot, value in ((w_slot, w_next), (hist_slot, g.concat(cmd, g.slice(hist, 0, 4 * (m_delay + 1)))),
                        (prev_rates_slot, rates), (prev_thrust_slot, thrust),
                        (lost_slot, new_lost), (recovering_slot, recovering), (flown_slot, new_flown),
                        (quiet_slot, g.max(g.sub(quiet, 1.0), 0.0)), (run_slot, run), (run_r_slot, run_r), (run_f_slot, run_f),
                        (bias_slot, bias), (fresh, 0.0)):
        g.set_state(slot, value)
    g.output(action)
    return g
