"""The searched spin-up schedule (`SpinUpPolicy` of a `SpinUpSchedule`) as a `Graph` program: the
float32 counterpart of `control/spinup/controller.rs`, `law.rs` and `readings.rs`.

Each env flies one row of the schedule: the regime its first yaw rate falls in, or, `ADAPT_S`
into the burst, the inertia band its reading falls in; the row is then shifted once by the
vehicle's thrust and inertia readings. The memory holds the row (its index as a one-hot, its
burst and coast end times, the shift of its weights), the readings, the hand-over latch and
the hold position; the paper's LQR for propeller 1 alone runs every step on the held position
and flies once the latch is set. A law with hidden units or knots has no export yet.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._layout import OBS
from ..policies.handover import ARREST_VZ, FALL_VZ
from ..policies.spinup.law import ADAPT_S, N_FEATURES, core_law, nominal_thrust_reading
from . import two_float as two
from .graph import Graph, Value
from .programs import _range, lqr_cascade

__all__ = ["spin_up_program", "UnsupportedLaw"]



class UnsupportedLaw(ValueError):
    """A law the export cannot write (hidden units, knots, a population)."""


def _delta(g: Graph, ratio: tuple[Value, Value]) -> Value:
    """readings.rs `delta` of a two-float ratio: (ratio - 1) / 0.1 clipped to +-3, 0 where not
    finite. The ratio minus 1 is formed before its one rounding: the readings' scale of 10 (and
    the shifts' gains after it) would otherwise turn float32 rounding into 1e-5 of an action."""
    hi, lo = ratio
    d = g.mul(g.add(g.sub(hi, 1.0), lo), 10.0)  # hi - 1 is exact near 1
    finite = g.ge(g.sub(d, d), 0.0)  # inf - inf and NaN - NaN are NaN: no comparison holds
    return g.where(finite, g.clip(d, -3.0, 3.0), 0.0)


def spin_up_program(policy: Any) -> Graph:
    schedule = policy.schedule
    if schedule is None:
        raise UnsupportedLaw("a population of laws (a policy search) has no export; export its best law as a schedule")
    laws = [core_law(law) for law in policy.laws]
    if any(l["hidden"] != 0 or l["knots_s"] for l in laws):
        raise UnsupportedLaw("a spin-up law with hidden units or knots has no export yet (the shipped ones are linear)")
    yaw_bounds = [float(b) for b, _ in schedule.regimes]
    inertia_bounds = [float(b) for b, _ in schedule.inertia_bands]
    rows = len(laws)
    dt = float(policy.dt)
    v = policy.vehicle
    inertia, izz, kf, f_max = np.array(v.inertia_total), float(v.prop_inertia[1]), float(v.kappa_f), float(v.f_max)
    omega_star = np.asarray(policy.omega_star, dtype=np.float64)
    adapt_step = float(round(ADAPT_S / dt))
    nominal_thrust = float(nominal_thrust_reading(v))
    nominal_inertia = float(policy._nominal_reading)

    def column(key: str) -> np.ndarray:
        return np.array([float(l[key]) for l in laws])

    def shifts(key: str) -> np.ndarray:
        return np.array([list(l[key]) if len(l[key]) else [0.0] * (2 + N_FEATURES) for l in laws])  # (rows, 15)

    t_full0 = column("full_thrust_s")
    t_coast0 = t_full0 + column("coast_s")
    weights = np.array([list(l["weights"]) for l in laws])  # (rows, 13)
    adapt, adapt_i, adapt_low = shifts("adapt"), shifts("adapt_inertia"), shifts("adapt_inertia_low")
    shifted_rows = np.array([1.0 if (len(l["adapt"]) or len(l["adapt_inertia"]) or len(l["adapt_inertia_low"])) else 0.0
                             for l in laws])
    reads_inertia = np.array([1.0 if (len(l["adapt_inertia"]) or len(l["adapt_inertia_low"])) else 0.0 for l in laws])
    low = np.array([1.0 if len(l["adapt_inertia_low"]) else 0.0 for l in laws])
    hold_steps = np.maximum(np.round(column("handover_hold_s") / dt), 1.0)  # numpy rounds half to even, as the core

    g = Graph(obs_size=26)
    obs = g.obs
    rates = g.take(obs, _range("rates"))
    r_yaw = g.slice(rates, 2, 3)
    f1 = g.take(obs, [OBS["thrust"].start])
    pos = g.take(obs, _range("pos"))
    steps_slot = g.state("spin_up_steps", 1, 0.0)
    first = g.lt(steps_slot, 0.5)
    # -- the row: at the first step the regime of the yaw rate (controller.rs `law_now`)
    regime0 = g.sum(g.le(g.const(yaw_bounds), r_yaw))
    index_slot = g.state("spin_up_row", 1, 0.0)
    index = g.where(first, regime0, index_slot)
    hover_slot, rates0_slot = g.state("spin_up_hover_thrust", 1, 0.0), g.state("spin_up_rates0", 3, 0.0)
    hover = g.where(first, f1, hover_slot)
    rates0 = g.where(first, rates, rates0_slot)

    def hot(ix: Value) -> Value:
        k = g.const(np.arange(rows, dtype=np.float64))
        return g.logical_and(g.ge(ix, g.sub(k, 0.5)), g.le(ix, g.add(k, 0.5)))

    def pick(table: np.ndarray, h: Value) -> Value:
        """The row `h` (one-hot) of a (rows, k) table, or of a (rows,) column."""
        t = np.asarray(table, dtype=np.float64)
        return g.matvec(t.T if t.ndim == 2 else t[None, :], h)

    # ADAPT_S into the burst: the inertia band (regime 0 only), then the shift of the row
    at_adapt = g.logical_and(g.ge(steps_slot, adapt_step - 0.5), g.le(steps_slot, adapt_step + 0.5))
    d = g.sub(rates, rates0)
    d0, d1, d2 = g.slice(d, 0, 1), g.slice(d, 1, 2), g.slice(d, 2, 3)
    if np.isfinite(nominal_inertia):
        tilt = two.sqrt(g, two.add(g, two.prod(g, d0, d0), two.prod(g, d1, d1)))
        d_i = _delta(g, two.div(g, two.div(g, tilt, (d2, g.const(0.0))), two.const(g, nominal_inertia)))
    else:
        d_i = g.const(0.0)
    if inertia_bounds:
        band = g.sum(g.le(g.const(inertia_bounds), d_i))
        to_band = g.logical_and(g.logical_and(at_adapt, g.lt(index, 0.5)), g.lt(band, len(inertia_bounds) - 0.5))
        index = g.where(to_band, g.add(band, float(len(yaw_bounds))), index)
    h = hot(index)
    vd = _delta(g, two.div(g, two.div(g, (f1, g.const(0.0)), (hover, g.const(0.0))), two.const(g, nominal_thrust)))
    s = g.add(g.mul(pick(adapt, h), vd), g.mul(g.mul(pick(adapt_i, h), d_i), pick(reads_inertia, h)))
    s = g.add(s, g.mul(g.mul(pick(adapt_low, h), g.min(d_i, 0.0)), pick(low, h)))
    base_full, base_coast = pick(t_full0, h), pick(t_coast0, h)
    coast = g.max(g.add(g.sub(base_coast, base_full), g.slice(s, 1, 2)), 0.0)
    raw_full = g.add(base_full, g.slice(s, 0, 1))
    # clamped to ADAPT_S: the burst ends exactly at the reading's step, t = steps * dt there
    clamp_full = float(np.float32(adapt_step) * np.float32(dt))
    new_full = g.where(g.le(raw_full, ADAPT_S), clamp_full, raw_full)
    shift_now = g.logical_and(at_adapt, pick(shifted_rows, h))
    full_slot, coast_slot = g.state("spin_up_t_full", 1, 0.0), g.state("spin_up_t_coast", 1, 0.0)
    offset_slot = g.state("spin_up_weight_shift", N_FEATURES, 0.0)
    # the row's own times until the reading (a new band's from then), shifted there if it adapts
    fresh_row = g.logical_or(first, at_adapt)
    t_full = g.where(shift_now, new_full, g.where(fresh_row, base_full, full_slot))
    t_coast = g.where(shift_now, g.add(new_full, coast), g.where(fresh_row, base_coast, coast_slot))
    offset = g.where(shift_now, g.slice(s, 2, 2 + N_FEATURES), g.where(fresh_row, 0.0, offset_slot))

    # -- the law: full thrust, coast, then tanh(0.5 clip(phi . w, +-60)) (readings.rs `features`)
    p, q, r = (g.slice(rates, i, i + 1) for i in range(3))
    up = g.take(obs, [OBS["rot"].start + 6, OBS["rot"].start + 7, OBS["rot"].start + 8])
    w1 = g.neg(g.sqrt(g.div(g.max(f1, 0.0), kf)))
    l_vec = g.concat(g.mul(p, inertia[0]), g.mul(q, inertia[1]), g.add(g.mul(r, inertia[2]), g.mul(w1, izz)))
    n = g.add(g.norm(l_vec), 1e-9)
    dirn = g.div(l_vec, n)
    l_up = g.sum(g.mul(dirn, up))
    v_z = g.take(obs, [OBS["vel"].start + 2])
    phi = g.concat(g.div(p, 50.0), g.div(q, 50.0), g.div(r, 30.0), up, g.div(v_z, 10.0), dirn, l_up, g.div(f1, f_max), 1.0)
    # phi . w in two-float arithmetic, the weights split in two floats: a law's weights reach
    # tens, and a float32 dot of them is off by 1e-5 where the core's f64 one is not
    w_hi = weights.astype(np.float32).astype(np.float64)
    dot = two.dot(g, phi, g.add(pick(w_hi, h), offset), pick(weights - w_hi, h))
    law = g.tanh(g.mul(g.clip(dot, -60.0, 60.0), 0.5))
    t = g.mul(steps_slot, float(np.float32(dt)))
    a_law = g.where(g.lt(t, t_full), 1.0, g.where(g.lt(t, t_coast), -1.0, law))

    # -- the hand-over to the LQR, latched
    err = g.norm(g.sub(rates, g.const(omega_star)))
    near = g.logical_and(g.lt(err, pick(column("handover_rate_error"), h)), g.gt(l_up, pick(column("handover_up"), h)))
    count_slot, latched_slot = g.state("spin_up_count", 1, 0.0), g.state("spin_up_latched", 1, 0.0)
    count = g.where(first, 0.0, count_slot)
    latched = g.where(first, 0.0, latched_slot)
    count = g.where(g.logical_and(near, g.logical_not(latched)), g.add(count, 1.0), 0.0)
    latched = g.logical_or(latched, g.ge(count, pick(hold_steps, h)))
    point = None
    if policy.hold == "arrest" or policy.handover == "arrest":
        fell_slot, arrested_slot, point_slot = g.state("spin_up_fell", 1, 0.0), g.state("spin_up_arrested", 1, 0.0), g.state("spin_up_point", 3, 0.0)
        fell, arrested, point = (g.where(first, 0.0, x) for x in (fell_slot, arrested_slot, point_slot))
        now = g.logical_and(g.logical_and(fell, g.logical_not(arrested)), g.gt(v_z, ARREST_VZ))
        point = g.where(now, pos, point)
        arrested = g.logical_or(arrested, now)
        g.set_state(fell_slot, g.logical_or(fell, g.lt(v_z, FALL_VZ)))
        g.set_state(arrested_slot, arrested)
        g.set_state(point_slot, point)
        if policy.handover == "arrest":
            latched = g.logical_or(latched, arrested)
    hold_slot = g.state("spin_up_hold", 3, 0.0)
    if policy.hold == "position":
        hold = g.where(latched, g.where(first, 0.0, hold_slot), pos)  # (a fresh memory holds the origin)
    elif policy.hold == "arrest":
        hold = g.where(arrested, point, pos)
    else:
        hold = pos
    # the LQR sees zero position error until it takes over, then the error to the hold
    o_lqr = g.concat(g.sub(pos, hold), g.slice(obs, 3, 26))
    a_lqr = lqr_cascade(g, o_lqr, policy.lqr._new(1).design_numbers(), prefix="lqr")
    action = g.where(latched, a_lqr, g.concat(a_law, -1.0, -1.0, -1.0))
    for slot, value in ((steps_slot, g.add(steps_slot, 1.0)), (index_slot, index), (hover_slot, hover), (rates0_slot, rates0),
                        (full_slot, t_full), (coast_slot, t_coast), (offset_slot, offset), (count_slot, count),
                        (latched_slot, latched), (hold_slot, hold)):
        g.set_state(slot, value)
    g.output(action)
    return g
