"""The shipped policies' decisions written as `Graph` programs, part by part, each the float32
counterpart of the core's code (named beside each part):

- `history_features`: `control/features.rs` (`HistoryFeatures`);
- `normalize`: `control/network.rs` (`Normalizer`, SB3's `VecNormalize`);
- `mlp`: `control/network.rs` (`Mlp`, SB3's `MlpPolicy` actor) and the clip to [-1, 1];
- `lqr_cascade`: `control/policy.rs` (the paper's cascade: outer loop, orbit filter, spin-up,
  inner LQR);
- `residual`: `control/network.rs` (`Residual`: LQR + scale x network, with the latched hand-over).

The core computes in f64 where numpy did; here every quantity is float32, with the care that
keeps the two within float32 rounding of each other: the mean of the normalisation is split in
two floats (the observation minus the mean is what is divided by a small deviation), clocks are
whole step counts, and the integrators sum with a compensation term.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from .._layout import OBS
from ..policies.handover import ARREST_VZ, FALL_VZ
from .graph import Graph, Value

__all__ = ["history_features", "normalize", "mlp", "lqr_cascade", "residual", "network_program", "lqr_program"]



def _range(key: str) -> list[int]:
    s = OBS[key]
    return list(range(s.start, s.stop))


def _split(x: Any) -> tuple[np.ndarray, np.ndarray]:
    """float64 numbers as float32 hi + lo (hi + lo equals x to about 2^-48 relative)."""
    x = np.asarray(x, dtype=np.float64)
    hi = x.astype(np.float32)
    lo = (x - hi.astype(np.float64)).astype(np.float32)
    return hi, lo


def _slot(g: Graph, name: str, size: int, init: Any, restart: Value | None) -> tuple[Value, Value]:
    """A state slot and its value for this call: the initial value where `restart` (a flag) is set."""
    slot = g.state(name, size, init)
    if restart is None:
        return slot, slot
    return slot, g.where(restart, g.const(np.broadcast_to(np.asarray(init, np.float32), (size,))), slot)


def compensated_add(g: Graph, name: str, size: int, increment: Value, lo: float, hi: float,
                    restart: Value | None = None) -> Value:
    """An integrator sum += increment clamped to [lo, hi], kept as two float32 (the sum and its
    rounding error, Kahan-Babuska) so that it follows an f64 integrator over long episodes."""
    s_slot, s = _slot(g, name, size, 0.0, restart)
    c_slot, c = _slot(g, name + "_error", size, 0.0, restart)
    y = g.add(increment, c)
    t = g.add(s, y)
    # the part of y that t lost (exact while |s| >= |y| or the other way: two-sum)
    bb = g.sub(t, s)
    err = g.add(g.sub(s, g.sub(t, bb)), g.sub(y, bb))
    total = g.add(t, err)
    clamped = g.clip(total, lo, hi)
    inside = g.logical_and(g.gt(total, lo), g.lt(total, hi))
    g.set_state(s_slot, g.where(inside, t, clamped))
    g.set_state(c_slot, g.where(inside, err, 0.0))
    return clamped


def history_features(g: Graph, obs: Value, settings: dict[str, Any], dt: float) -> Value:
    """`HistoryFeatures.step` of one env (features.rs `step_one`)."""
    history = int(settings["history"])
    band, limit = float(settings["integral_band"]), float(settings["integral_limit"])
    clock_max, fine_tau = float(settings["clock_max"]), float(settings["fine_tau"])
    now = g.take(obs, _range("rates") + _range("vel") + _range("thrust"))
    fresh = g.state("features_fresh", 1, 1.0)
    past_slots = [g.state(f"features_past{j}", 10, 0.0) for j in range(history)]
    past = [g.where(fresh, now, p) for p in past_slots]
    parts = [obs]
    inv_dt = 1.0 / dt  # the core divides by dt in f64: x / dt and x * (1 / dt) agree to rounding
    newer = now
    for p in past:
        parts.append(g.mul(g.sub(newer, p), inv_dt))
        newer = p
    g.set_state(past_slots[0], now)
    for j in range(1, history):
        g.set_state(past_slots[j], past[j - 1])
    e = g.take(obs, _range("pos"))
    add = g.where(g.lt(g.abs(e), band), e, 0.0)
    parts.append(compensated_add(g, "features_integral", 3, g.mul(add, dt), -limit, limit))
    if clock_max > 0.0:
        thrust = g.take(obs, _range("thrust"))
        count = g.state("features_clock_steps", 4, 0.0)
        cap = float(math.ceil(clock_max / dt) + 1)
        on = g.gt(thrust, float(np.float32(settings["clock_thrust"])))
        steps = g.where(on, 0.0, g.min(g.add(count, 1.0), cap))
        g.set_state(count, steps)
        parts.append(g.min(g.mul(steps, dt), clock_max))
    if settings.get("arrest_point"):
        v_z = g.take(obs, [OBS["vel"].start + 2])
        fell = g.state("features_fell", 1, 0.0)
        arrested = g.state("features_arrested", 1, 0.0)
        point = g.state("features_point", 3, 0.0)
        now_arrested = g.logical_and(g.logical_and(fell, g.logical_not(arrested)), g.gt(v_z, ARREST_VZ))
        new_point = g.where(now_arrested, e, point)
        new_arrested = g.logical_or(arrested, now_arrested)
        g.set_state(point, new_point)
        g.set_state(arrested, new_arrested)
        g.set_state(fell, g.logical_or(fell, g.lt(v_z, FALL_VZ)))
        parts.append(new_arrested)
        parts.append(g.where(new_arrested, g.sub(e, new_point), 0.0))
    if fine_tau > 0.0:
        fine = g.take(obs, _range("rates") + list(range(OBS["rot"].start + 6, OBS["rot"].start + 9)))
        mean_slot = g.state("features_mean", 6, 0.0)
        mean = g.where(fresh, fine, mean_slot)
        dev = g.sub(fine, mean)
        g.set_state(mean_slot, g.add(mean, g.mul(dev, 1.0 - math.exp(-dt / fine_tau))))
        parts.append(g.tanh(g.div(dev, g.const([3.0, 3.0, 3.0, 0.05, 0.05, 0.05]))))
        parts.append(g.tanh(g.take(obs, _range("vel"))))
    g.set_state(fresh, 0.0)
    return g.concat(*parts)


def normalize(g: Graph, x: Value, mean: np.ndarray, var: np.ndarray, clip: float, epsilon: float, enabled: bool) -> Value:
    """clip((x - mean) / sqrt(var + epsilon), +-clip) (network.rs `Normalizer`)."""
    if not enabled:
        return x
    hi, lo = _split(mean)
    scale = np.sqrt(np.asarray(var, dtype=np.float64) + epsilon)
    centred = g.sub(g.sub(x, g.const(hi)), g.const(lo))  # x - hi is exact where x is near the mean
    return g.clip(g.div(centred, g.const(scale)), -clip, clip)


def mlp(g: Graph, x: Value, layers: Sequence[tuple[np.ndarray, np.ndarray]], activation: str) -> Value:
    """The actor's dense layers, the activation after each but the last (network.rs `Mlp`)."""
    for k, (w, b) in enumerate(layers):
        x = g.add(g.matvec(w, x), g.const(b))
        if k + 1 < len(layers):
            x = g.tanh(x) if activation == "tanh" else g.max(x, 0.0)
    return x




def lqr_cascade(g: Graph, obs: Value, d: dict[str, Any], prefix: str = "lqr", restart: Value | None = None) -> Value:
    """The paper's cascade for one env (policy.rs `control_one` and `act_one`): normalised actions.
    `restart`: a flag that starts the memory afresh on this call (a switch to this design)."""
    o = d["options"]
    dt = float(o["control_dt"])
    e, v = g.take(obs, _range("pos")), g.take(obs, _range("vel"))
    sample = g.concat(e, v)
    n = int(d["filter_len"])
    if n > 1:  # orbit filter: the mean of (e, v) over the last n samples (fewer at the start)
        window_slot, window = _slot(g, f"{prefix}_window", 6 * n, 0.0, restart)
        filled_slot, filled = _slot(g, f"{prefix}_filled", 1, 0.0, restart)
        new_window = g.concat(sample, g.slice(window, 0, 6 * (n - 1)))
        new_filled = g.min(g.add(filled, 1.0), float(n))
        g.set_state(window_slot, new_window)
        g.set_state(filled_slot, new_filled)
        filt = g.div(g.matvec(np.tile(np.eye(6), n), new_window), new_filled)
    else:
        filt = sample
    ef, vf = g.slice(filt, 0, 3), g.slice(filt, 3, 6)
    ki = float(o["integral_gain"])
    lim = float(o["integral_limit"])
    zeta, wn = float(o["zeta"]), float(o["omega_n"])
    gravity = float(d["gravity"])
    acc = g.sub(g.mul(vf, -2.0 * zeta * wn), g.mul(ef, wn * wn))
    if ki > 0.0:
        integral = compensated_add(g, f"{prefix}_integral", 3, g.mul(ef, dt), -lim, lim, restart)
        acc = g.sub(acc, g.mul(integral, ki))
    ax, ay, az = g.slice(acc, 0, 1), g.slice(acc, 1, 2), g.slice(acc, 2, 3)
    h = g.sqrt(g.add(g.mul(ax, ax), g.mul(ay, ay)))
    h_max = g.mul(g.max(g.add(az, gravity), 0.1 * gravity), math.tan(float(o["max_tilt"])))
    shrink = g.where(g.gt(h, h_max), g.div(h_max, g.max(h, 1e-30)), 1.0)
    thrust_dir = g.concat(g.mul(ax, shrink), g.mul(ay, shrink), g.add(az, gravity))
    norm = g.max(g.norm(thrust_dir), 1e-6)
    n_bar = [float(x) for x in d["n_bar"]]
    phase_slot, phase = _slot(g, f"{prefix}_phase", 1, 0.0, restart)  # control steps since the last outer-loop update
    update = g.lt(phase, 0.5)
    every = float(d["outer_every"])
    g.set_state(phase_slot, g.where(g.ge(g.add(phase, 1.0), every), 0.0, g.add(phase, 1.0)))
    n_des_slot, n_des_old = _slot(g, f"{prefix}_n_des", 3, [0.0, 0.0, 1.0], restart)
    f_sum_slot, f_sum_old = _slot(g, f"{prefix}_f_sum", 1, float(d["weight"]) / n_bar[2], restart)
    n_des = g.where(update, g.div(thrust_dir, norm), n_des_old)
    f_sum = g.where(update, g.mul(norm, float(d["mass"]) / n_bar[2]), f_sum_old)
    g.set_state(n_des_slot, n_des)
    g.set_state(f_sum_slot, f_sum)
    # n_des in body axes: R^T n_des, R row-major body-to-inertial
    rot = OBS["rot"].start
    nb = g.concat(*[g.sum(g.mul(g.take(obs, [rot + i, rot + 3 + i, rot + 6 + i]), n_des)) for i in range(3)])
    omega = g.take(obs, _range("rates"))
    thrust = g.take(obs, _range("thrust"))
    # inner loop: u = -K s_e, s_e = (p, q, n_x, n_y) deviations and the motor states L (f - f_bar)
    omega_bar, f_bar = np.asarray(d["omega_bar"]), np.asarray(d["f_bar"])
    s_e = g.concat(g.sub(g.slice(omega, 0, 2), g.const(omega_bar[:2])), g.sub(g.slice(nb, 0, 2), g.const(n_bar[:2])),
                   g.matvec(d["force_inverse"], g.sub(thrust, g.const(f_bar))))
    u = g.matvec(-np.asarray(d["gain"]), s_e)
    forces = g.add(g.add(g.const(d["base_constant"]), g.mul(f_sum, g.const(d["base_per_thrust"]))), g.matvec(d["input_matrix"], u))
    lost = [bool(x) for x in d["lost"]]
    rate = float(o["spin_up_rate"])
    if rate > 0.0:  # spin-up (policy.rs `spin_up_forces`) until |omega| exceeds the rate
        spin_slot, spin_old = _slot(g, f"{prefix}_spin_up", 1, 1.0, restart)
        spinning = g.logical_and(spin_old, g.logical_not(g.gt(g.norm(omega), rate)))
        g.set_state(spin_slot, spinning)
        base = [0.0 if lost[i] else float(d["f_min"]) for i in range(4)]
        pair = d["opposing_pair"]
        if pair is None:
            spin = g.const(base)
        else:
            a, b = pair
            axis, sign = d["torque_axis"]
            err = g.slice(nb, 0, 1) if axis == 1 else g.neg(g.slice(nb, 1, 2))
            w = g.slice(omega, 1, 2) if axis == 1 else g.slice(omega, 0, 1)
            wc = float(o["spin_up_bandwidth"])
            torque = g.mul(g.sub(g.mul(err, wc * wc), g.mul(w, 2.0 * 0.7 * wc)), float(d["inertia_body_xy"]))
            diff = g.div(torque, float(d["arm_length"]) * float(sign))
            total = g.min(g.div(g.mul(f_sum, n_bar[2]), g.max(g.slice(nb, 2, 3), 0.7)), float(o["spin_up_thrust_max"]))
            entries = []
            for i in range(4):
                if i == a:
                    entries.append(g.mul(g.sub(total, diff), 0.5))
                elif i == b:
                    entries.append(g.mul(g.add(total, diff), 0.5))
                else:
                    entries.append(g.const(base[i]))
            spin = g.concat(*entries)
        forces = g.where(spinning, spin, forces)
    f_min, f_max = float(d["f_min"]), float(d["f_max"])
    action = g.clip(g.sub(g.mul(g.sub(forces, f_min), 2.0 / (f_max - f_min)), 1.0), -1.0, 1.0)
    return g.where(g.const([1.0 if x else 0.0 for x in lost]), -1.0, action)


def residual(g: Graph, obs: Value, net: Value, base: Value, scale: float, handover: tuple[int, float, float, float] | None) -> Value:
    """clip(LQR + scale x network, +-1), the network's part off once the hand-over has latched
    (network.rs `Residual::apply`)."""
    res = g.mul(net, scale)
    if handover is not None:
        hold, min_yaw, min_up, max_speed = handover
        count = g.state("handover_count", 1, 0.0)
        latched = g.state("handover_latched", 1, 0.0)
        speed = g.norm(g.take(obs, _range("vel")))
        inside = g.logical_and(g.logical_and(g.ge(g.take(obs, [OBS["rates"].start + 2]), float(np.float32(min_yaw))),
                                             g.ge(g.take(obs, [OBS["rot"].start + 8]), float(np.float32(min_up)))),
                               g.le(speed, float(np.float32(max_speed))))
        new_count = g.where(g.logical_and(inside, g.logical_not(latched)), g.add(count, 1.0), 0.0)
        new_latched = g.logical_or(latched, g.ge(new_count, float(hold)))
        g.set_state(count, new_count)
        g.set_state(latched, new_latched)
        res = g.where(new_latched, 0.0, res)
    return g.clip(g.add(base, res), -1.0, 1.0)


def network_program(policy: Any) -> Graph:
    """The whole decision of a `LearnedPolicy` that flies from `network.npz`."""
    g = Graph(obs_size=26)
    x = g.obs
    if policy.features is not None:
        x = history_features(g, x, policy.features.settings_all(), policy._control_dt)
    nm = policy.normalizer
    x = normalize(g, x, nm.mean, nm.var, float(nm.clip_obs), float(nm.epsilon), bool(nm.enabled))
    net = g.clip(mlp(g, x, policy.network.core_layers(), policy.network.activation), -1.0, 1.0)
    if policy.residual is not None:
        r = policy.residual
        base = lqr_cascade(g, g.obs, r.lqr._new(1).design_numbers())
        net = residual(g, g.obs, net, base, float(r.scale), r.handover_settings())
    g.output(net)
    return g


def lqr_program(policy: Any) -> Graph:
    """An `LqrPolicy`'s cascade."""
    g = Graph(obs_size=26)
    g.output(lqr_cascade(g, g.obs, policy._new(1).design_numbers()))
    return g
