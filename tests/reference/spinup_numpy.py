"""Test-only reference: the numpy `SpinUpPolicy` as it was before the spin-up moved into the
Rust core (`propfail._core.control.SpinUpController`), with what it needs of
`propfail.policies.spinup.law` (features, readings, the per-env parameter rows, the weights in
time and the law's output). The equivalence tests fly it beside the core-backed policy; the
laws, schedules and the nominal readings are the package's own.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

import numpy as np

from propfail._layout import OBS
from propfail.policies.base import Policy
from propfail.policies.handover import ArrestPoint, LatchedHandover
from propfail.policies.lqr import LqrPolicy
from propfail.policies.observation import env_config, up_in_body
from propfail.policies.spinup.law import (ADAPT_S, HANDOVERS, HOLDS, L_UP, LOST, N_ADAPT, N_FEATURES, SHIFT_FIELDS, SpinUpLaw, SpinUpSchedule,
                                          nominal_inertia_reading)
from propfail import _arguments as arguments

def spin_up_features(obs: np.ndarray, vehicle: Any) -> np.ndarray:
    """(N, 26) observations -> (N, 13) features, O(1) in flight: body rates p/50, q/50, r/30
    (rad/s); the world's up direction in body axes (3); v_z/10 (m/s); the direction of the
    angular momentum (body axes, nominal inertia and propeller 1's momentum) (3) and its vertical
    component L_up; propeller 1's thrust / f_max; 1."""
    rates = obs[:, OBS["rates"]]
    p, q, r = rates[:, 0], rates[:, 1], rates[:, 2]
    up_body = up_in_body(obs)
    f1 = obs[:, OBS["thrust"]][:, 0]
    ixx, iyy, izz = vehicle.inertia_total
    # propeller 1 spins with omega_1 < 0 (the paper's sense for the three-lost solution)
    w1 = -np.sqrt(np.maximum(f1, 0.0) / vehicle.kappa_f)
    L = np.stack([ixx * p, iyy * q, izz * r + vehicle.prop_inertia[1] * w1], axis=1)
    L_dir = L / (np.linalg.norm(L, axis=1, keepdims=True) + 1e-9)
    L_up = (L_dir * up_body).sum(axis=1)
    v_z = obs[:, OBS["vel"]][:, 2]
    return np.column_stack([p / 50.0, q / 50.0, r / 30.0, up_body, v_z / 10.0, L_dir, L_up, f1 / vehicle.f_max,
                            np.ones_like(p)])


def vehicle_delta(hover_thrust: np.ndarray, burst_thrust: np.ndarray, vehicle: Any) -> np.ndarray:
    """The thrust-to-weight ratio of the flown vehicle against the nominal `vehicle`'s, as
    (ratio - 1) / 0.1, clipped to [-3, 3] (0 where unreadable), from propeller 1's thrust (N) at
    the first step, a hover (a quarter of the weight), and `ADAPT_S` into the full-thrust burst
    (its thrust limit, less what the first-order motor has not caught up: the nominal reading
    is taken through the nominal motor, so the nominal vehicle reads 0)."""
    kf, sigma = vehicle.kappa_f, vehicle.sigma_mot
    w_hover, w_max = math.sqrt(vehicle.weight / 4.0 / kf), math.sqrt(vehicle.f_max / kf)
    lag = math.exp(-ADAPT_S / sigma) if sigma > 0 else 0.0
    nominal = kf * (w_max + (w_hover - w_max) * lag) ** 2 / (vehicle.weight / 4.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.asarray(burst_thrust, dtype=np.float64) / np.asarray(hover_thrust, dtype=np.float64) / nominal
    return np.clip(np.nan_to_num((ratio - 1.0) / 0.1, nan=0.0, posinf=0.0, neginf=0.0), -3.0, 3.0)


def inertia_reading(rates_start: np.ndarray, rates_now: np.ndarray) -> np.ndarray:
    """|change of the tilt rates (p, q)| / change of the yaw rate r over the burst so far (both
    rad/s): with propeller 1 alone at full thrust it is l I_zz / (kappa_tau I_xx), nearly (the
    gyroscopic terms move it by under 1 %), whatever the thrust and the motor."""
    start, now = np.asarray(rates_start, dtype=np.float64), np.asarray(rates_now, dtype=np.float64)
    for name, r in (("rates_start", start), ("rates_now", now)):
        if r.ndim != 2 or r.shape[1] != 3 or r.shape != start.shape:
            raise ValueError(f"{name}: expected (N, 3) body rates (rad/s), both the same shape, got {r.shape}")
    d = now - start
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.linalg.norm(d[:, :2], axis=1) / d[:, 2]


def inertia_delta(reading: np.ndarray, nominal_reading: float) -> np.ndarray:
    """The flown vehicle's inertia ratio I_zz / I_xx against the nominal's, (ratio - 1) / 0.1,
    from `reading` (`inertia_reading`) and the nominal vehicle's; clipped to [-3, 3] (0 where
    unreadable). Over the spread (mass and each inertia scale x 0.9-1.1, f_max 7-8 N) it is
    within 0.25 of the truth (RESULTS.md section 6)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.asarray(reading, dtype=np.float64) / nominal_reading
    return np.clip(np.nan_to_num((ratio - 1.0) / 0.1, nan=0.0, posinf=0.0, neginf=0.0), -3.0, 3.0)



def stack_rows(laws: Sequence[SpinUpLaw], each: int) -> dict[str, np.ndarray]:
    """Per-env parameter arrays for laws[i] flown on envs [i * each, (i + 1) * each)."""
    if len({law.hidden for law in laws}) != 1:
        raise ValueError(f"laws: all must have the same hidden size, got {sorted({law.hidden for law in laws})}")
    rep = lambda xs: np.repeat(np.asarray(xs, dtype=np.float64), each, axis=0)  # noqa: E731
    # knots padded to the most any law has: a law's last row and knot repeat (it is then constant)
    K = max(law.n_knots for law in laws)
    pad = lambda v, n: np.concatenate([v, np.repeat(v[-1:], n, axis=0)])  # noqa: E731
    knots = [pad(np.asarray(law.knots_s or (0.0,)), K - law.n_knots) for law in laws]
    rows = [pad(law.weight_rows(), K - law.n_knots) for law in laws]
    return {
        "t_full": rep([l.full_thrust_s for l in laws]),
        "t_coast": rep([l.full_thrust_s + l.coast_s for l in laws]),
        "rate_err": rep([l.handover_rate_error for l in laws]),
        "up": rep([l.handover_up for l in laws]),
        "hold_s": rep([l.handover_hold_s for l in laws]),
        "w": rep(rows),
        "knots": rep(knots),
        "adapt": rep([l.adapt or (0.0,) * N_ADAPT for l in laws]),
        "adaptive": rep([bool(l.adapt) for l in laws]).astype(bool),
        "adapt_i": rep([l.adapt_inertia or (0.0,) * N_ADAPT for l in laws]),
        "adaptive_i": rep([l.reads_inertia for l in laws]).astype(bool),
        "adapt_il": rep([l.adapt_inertia_low or (0.0,) * N_ADAPT for l in laws]),
        "adaptive_il": rep([bool(l.adapt_inertia_low) for l in laws]).astype(bool),
    }


def weights_at(t: np.ndarray, knots: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Per env the weights at time t (s since the law's start): rows (N, K, W) at knots (N, K),
    piecewise linear, constant outside; (N, W). One knot: the row itself, bit for bit."""
    if rows.shape[1] == 1:
        return rows[:, 0]
    K, n = knots.shape[1], np.arange(len(t))
    j = np.clip((t[:, None] >= knots).sum(axis=1) - 1, 0, K - 1)  # the last knot <= t
    j1 = np.minimum(j + 1, K - 1)
    k0, k1 = knots[n, j], knots[n, j1]
    frac = np.where(k1 > k0, np.clip((t - k0) / np.where(k1 > k0, k1 - k0, 1.0), 0.0, 1.0), 0.0)
    return rows[n, j] * (1.0 - frac)[:, None] + rows[n, j1] * frac[:, None]


def _law_output(hidden: int, w: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """u(phi) per env with per-env weights w (N, n_weights)."""
    if hidden == 0:
        return np.einsum("nf,nf->n", phi, w)
    F, H = N_FEATURES, hidden
    W1 = w[:, : F * H].reshape(-1, F, H)
    b1 = w[:, F * H: F * H + H]
    w2 = w[:, F * H + H: F * H + 2 * H]
    b2 = w[:, F * H + 2 * H]
    skip = w[:, F * H + 2 * H + 1:]
    h = np.tanh(np.einsum("nf,nfh->nh", phi, W1) + b1)
    return np.einsum("nh,nh->n", h, w2) + b2 + np.einsum("nf,nf->n", phi, skip)



class NumpySpinUpPolicy(Policy):
    """A `SpinUpLaw` (or a `SpinUpSchedule` of them) handing over to the paper's LQR, with
    `LqrPolicy`'s `predict` call shape.

    `NumpySpinUpPolicy(law_or_schedule, vehicle, control_hz, **lqr_options)` flies on any batch size;
    `NumpySpinUpPolicy.population(laws, each, ...)` flies laws[i] on envs [i * each, (i + 1) * each)
    of one batch (policy search). `vehicle` is the nominal vehicle (features use its inertia
    and thrust limit). Memory per env (time since the failure, the phase, the readings, the hold
    position): pass `episode_start` to `predict`, or call `reset()`.
    """

    _KEYS = ("t_full", "t_coast", "rate_err", "up", "hold_s", "w", "knots", "adapt", "adaptive", "adapt_i", "adaptive_i", "adapt_il",
             "adaptive_il")

    def __init__(self, law: SpinUpLaw | SpinUpSchedule, vehicle: Any, control_hz: float, hold: str = "position",
                 handover: str = "orbit", **lqr_options: Any):
        if not isinstance(law, (SpinUpLaw, SpinUpSchedule)):
            raise TypeError(f"law: expected a SpinUpLaw or SpinUpSchedule, got {type(law).__name__}")
        schedule = law if isinstance(law, SpinUpSchedule) else SpinUpSchedule.single(law)
        self._init(schedule, None, vehicle, control_hz, hold, handover, lqr_options)

    @classmethod
    def population(cls, laws: Sequence[SpinUpLaw], each: int, vehicle: Any, control_hz: float, hold: str = "position",
                   handover: str = "orbit", **lqr_options: Any) -> "NumpySpinUpPolicy":
        if isinstance(each, (bool, np.bool_)) or not isinstance(each, (int, np.integer)):
            raise TypeError(f"each: expected an int >= 1 (envs per law), got {type(each).__name__} {each!r}")
        laws = list(laws)
        bad = [type(law).__name__ for law in laws if not isinstance(law, SpinUpLaw)]
        if bad:
            raise TypeError(f"laws: expected SpinUpLaw objects, got {bad[0]}")
        self = cls.__new__(cls)
        self._init(laws, int(each), vehicle, control_hz, hold, handover, lqr_options)
        return self

    @classmethod
    def for_env(cls, law: SpinUpLaw | SpinUpSchedule, env: Any, hold: str = "position", handover: str = "orbit",
                **lqr_options: Any) -> "NumpySpinUpPolicy":
        cfg = env_config(env)
        if tuple(sorted(cfg.lost)) != LOST:
            raise ValueError(f"lost: the spin-up law is for lost propellers {LOST}, the env has {tuple(cfg.lost)}")
        return cls(law, cfg.vehicle, cfg.control_hz, hold=hold, handover=handover, **lqr_options)

    def _init(self, laws: SpinUpSchedule | list[SpinUpLaw], each: int | None, vehicle: Any, control_hz: float,
              hold: str, handover: str, lqr_options: dict[str, Any]) -> None:
        Policy.__init__(self)
        if hold not in HOLDS:
            raise ValueError(f"hold: expected one of {HOLDS}, got {hold!r}")
        if handover not in HANDOVERS:
            raise ValueError(f"handover: expected one of {HANDOVERS}, got {handover!r}")
        self.handover = handover
        #: after the hand-over the LQR holds the position where it happened ("position"); with zero
        #: position error throughout only damps the velocity ("velocity"); or damps the velocity
        #: until the fall is arrested and then holds that point (`ArrestPoint`, "arrest"): with
        #: "velocity" and "arrest" what it does depends on observed quantities alone, e.g. for a
        #: student network to imitate (whose features can read the same arrest point)
        self.hold = hold
        self._arrest = ArrestPoint()
        control_hz = arguments.rate_hz("control_hz", control_hz)
        vehicle = arguments.vehicle(vehicle)
        if each is None:
            self.schedule: SpinUpSchedule | None = laws  # type: ignore[assignment]
            self.laws = laws.laws  # type: ignore[union-attr]
            self._bounds = np.array([b for b, _ in laws.regimes])  # type: ignore[union-attr]
            self._bands = np.array([b for b, _ in laws.inertia_bands])  # type: ignore[union-attr]
            # parameter rows indexed by law: the regimes' (one row each), then the bands'
            self._tables = stack_rows(self.laws, 1)
        else:
            if not laws or each < 1:
                raise ValueError("laws, each: need at least one law and each >= 1")
            self.schedule = None
            self.laws = list(laws)  # type: ignore[arg-type]
            self._fixed = stack_rows(self.laws, each)
            self.fixed_num_envs = len(self.laws) * each
        self.vehicle = vehicle
        self.dt = 1.0 / float(control_hz)
        self._lqr_options = dict(lqr_options)
        self.lqr = LqrPolicy(vehicle, LOST, control_hz, **lqr_options)
        self.omega_star = np.asarray(self.lqr.equilibrium[1], dtype=np.float64)
        self._hidden = self.laws[0].hidden
        self._latch = LatchedHandover()
        reads = any(l.reads_inertia for l in self.laws) or (self.schedule is not None and bool(self.schedule.inertia_bands))
        self._nominal_reading = nominal_inertia_reading(vehicle, control_hz) if reads else math.nan

    # memory per env: the law's parameters, steps since the failure, the hand-over latch, the
    # position the LQR holds, and (a schedule) which law it flies (a regime's, or past the
    # regimes' count an inertia band's)
    def _allocate(self, n: int) -> None:
        if self.schedule is None:
            self._p = {k: self._fixed[k].copy() for k in self._KEYS}  # (adaptive laws change their rows)
        else:
            self._p = {k: np.repeat(self._tables[k][:1], n, axis=0) for k in self._KEYS}
        self._step = np.zeros(n, dtype=np.int64)
        self._hover_thrust = np.zeros(n)
        self._rates0 = np.zeros((n, 3))
        self._hold = np.zeros((n, 3))
        self.regime = np.zeros(n, dtype=np.int64)
        self._latch.start(n)
        self._arrest.start(n)
        self.lqr.start(n)

    def _restart(self, mask: np.ndarray) -> None:
        if self.schedule is None:  # a schedule's rows are set again at the first step (`_assign`)
            for k in self._KEYS:
                self._p[k][mask] = self._fixed[k][mask]
        self.lqr.reset(mask)
        self._step[mask] = 0
        self._latch.reset(mask)
        self._arrest.reset(mask)

    def _assign(self, envs: np.ndarray, yaw_rate: np.ndarray) -> None:
        """Schedule: each starting env flies the law of its yaw rate at the first step."""
        if self.schedule is None or not envs.any():
            return
        idx = np.searchsorted(self._bounds, yaw_rate[envs], side="right")
        self.regime[envs] = idx
        for k in self._KEYS:
            self._p[k][envs] = self._tables[k][idx]

    def _adapt(self, f1: np.ndarray, rates: np.ndarray) -> None:
        """Adaptive laws, at ADAPT_S into the episode: phase lengths and weights for this
        vehicle's `vehicle_delta` and `inertia_delta` (fixed laws' parameters are left untouched,
        bit for bit, and so are those of a law without the inertia shifts)."""
        p = self._p
        at = self._step == int(round(ADAPT_S / self.dt))
        self._switch_band(at & (self.regime == 0), rates)
        now = (p["adaptive"] | p["adaptive_i"]) & at
        if not now.any():
            return
        # a law without one of the shifts has zero rows for it (`_stack`): it adds nothing
        shift = p["adapt"][now] * vehicle_delta(self._hover_thrust[now], f1[now], self.vehicle)[:, None]
        if p["adaptive_i"][now].any():
            d_i = self._inertia_delta(now, rates)
            shift = shift + p["adapt_i"][now] * d_i[:, None]
            if p["adaptive_il"][now].any():
                shift = shift + p["adapt_il"][now] * np.minimum(d_i, 0.0)[:, None]
        # the burst lasts at least until the vehicle is read; the coast keeps a length >= 0
        coast = np.maximum(p["t_coast"][now] - p["t_full"][now] + shift[:, 1], 0.0)
        p["t_full"][now] = np.maximum(p["t_full"][now] + shift[:, 0], ADAPT_S)
        p["t_coast"][now] = p["t_full"][now] + coast
        p["w"][now] = p["w"][now] + shift[:, None, 2:]

    def _switch_band(self, envs: np.ndarray, rates: np.ndarray) -> None:
        """Schedule with inertia bands: the first regime's envs read below a band's bound fly its law."""
        if self.schedule is None or not len(self._bands) or not envs.any():
            return
        band = np.searchsorted(self._bands, self._inertia_delta(envs, rates), side="right")  # the first bound above the reading
        move = band < len(self._bands)
        idx = np.flatnonzero(envs)[move]
        law = len(self.schedule.regimes) + band[move]
        self.regime[idx] = law
        for k in self._KEYS:
            self._p[k][idx] = self._tables[k][law]

    def _inertia_delta(self, envs: np.ndarray, rates: np.ndarray) -> np.ndarray:
        """`inertia_delta` of `envs` from their rates at the first step and now."""
        return inertia_delta(inertia_reading(self._rates0[envs], rates[envs]), self._nominal_reading)

    def without_bands(self) -> "NumpySpinUpPolicy":
        """This policy without its schedule's inertia bands (itself if it has none); fresh memory."""
        if self.schedule is None or not self.schedule.inertia_bands:
            return self
        return NumpySpinUpPolicy(SpinUpSchedule(self.schedule.regimes), self.vehicle, 1.0 / self.dt, hold=self.hold,
                            handover=self.handover, **self._lqr_options)

    def without_adaptation(self, inertia: bool = True) -> "NumpySpinUpPolicy":
        """This policy with every law's `adapt` dropped, and the inertia shifts too unless
        `inertia` is False (itself if nothing changes); fresh memory."""
        drop = {"adapt": ()} if inertia is False else {name: () for name in SHIFT_FIELDS}
        policy = self if inertia is False else self.without_bands()  # a band is chosen by the inertia reading
        if not any(getattr(law, k) for law in policy.laws for k in drop):
            return policy
        return policy._rebuilt([dataclasses.replace(law, **drop) for law in policy.laws], policy.hold, policy.handover,
                               policy._lqr_options)

    def with_hold(self, hold: str, handover: str | None = None, **lqr_options: Any) -> "NumpySpinUpPolicy":
        """This policy with `hold` (one of `HOLDS`), `handover` (one of `HANDOVERS`; None: its
        own) and `lqr_options` on top of its own; fresh memory (itself if nothing changes)."""
        handover = self.handover if handover is None else handover
        if hold == self.hold and handover == self.handover and not lqr_options:
            return self
        return self._rebuilt(self.laws, hold, handover, {**self._lqr_options, **lqr_options})

    def _rebuilt(self, laws: list[SpinUpLaw], hold: str, handover: str, lqr_options: dict[str, Any]) -> "NumpySpinUpPolicy":
        """A new policy of the same kind (schedule or population) with `laws` in place of its own."""
        control_hz = 1.0 / self.dt
        if self.schedule is None:
            return NumpySpinUpPolicy.population(laws, len(self._fixed["w"]) // len(laws), self.vehicle, control_hz,
                                           hold=hold, handover=handover, **lqr_options)
        return NumpySpinUpPolicy(self.schedule.with_laws(laws), self.vehicle, control_hz, hold=hold, handover=handover, **lqr_options)

    @property
    def lqr_options(self) -> dict[str, Any]:
        """The LQR options this policy was built with (beyond Section V's defaults)."""
        return dict(self._lqr_options)

    @property
    def handed_over(self) -> np.ndarray:
        """Which envs fly on the LQR now."""
        return self._latch.latched

    @property
    def hold_position(self) -> np.ndarray:
        """Per env, the position (relative to the setpoint, m) the LQR holds after the hand-over."""
        return self._hold.copy() if self.num_envs is not None else np.zeros((0, 3))

    def _check_obs(self, obs: np.ndarray) -> None:
        self.lqr._check_obs(obs)

    def _act(self, obs: np.ndarray, state: Any, starts: np.ndarray, deterministic: bool):
        # the memory this step changes, restored if the LQR below rejects what it is given
        saved = ({k: v.copy() for k, v in self._p.items()}, self._step.copy(), self._hold.copy(), self.regime.copy(),
                 self._latch._count.copy(), self._latch._latched.copy(), self._hover_thrust.copy(),
                 (self._arrest._fell.copy(), self._arrest._arrested.copy(), self._arrest._point.copy()),
                 self._rates0.copy())
        try:
            return self._act_step(obs, state)
        except BaseException:
            (self._p, self._step, self._hold, self.regime, self._latch._count, self._latch._latched,
             self._hover_thrust, (self._arrest._fell, self._arrest._arrested, self._arrest._point),
             self._rates0) = saved
            raise

    def _act_step(self, obs: np.ndarray, state: Any):
        x = obs.astype(np.float64)
        rates = x[:, OBS["rates"]]
        pos = x[:, OBS["pos"]]
        first = self._step == 0
        self._assign(first, rates[:, 2])
        p = self._p
        f1 = x[:, OBS["thrust"]][:, 0]
        self._hover_thrust = np.where(first, f1, self._hover_thrust)
        self._rates0 = np.where(first[:, None], rates, self._rates0)
        self._adapt(f1, rates)
        phi = spin_up_features(x, self.vehicle)
        t = self._step * self.dt
        w = weights_at(t - p["t_coast"], p["knots"], p["w"])
        a_law = np.tanh(0.5 * np.clip(_law_output(self._hidden, w, phi), -60.0, 60.0))
        a_law = np.where(t < p["t_full"], 1.0, np.where(t < p["t_coast"], -1.0, a_law))
        # hand over near the periodic solution, with the angular momentum pointing up
        near = (np.linalg.norm(rates - self.omega_star, axis=1) < p["rate_err"]) & (phi[:, L_UP] > p["up"])
        latched = self._latch.update(near, np.maximum(1, np.round(p["hold_s"] / self.dt)))
        if self.hold == "arrest" or self.handover == "arrest":
            arrested, point = self._arrest.update(pos, x[:, OBS["vel"]][:, 2])
            if self.handover == "arrest":
                latched = self._latch.force(arrested)
        # the LQR sees zero position error until it takes over, then holds where that happened
        if self.hold == "position":
            self._hold = np.where(latched[:, None], self._hold, pos)
        elif self.hold == "arrest":
            self._hold = np.where(arrested[:, None], point, pos)
        else:  # "velocity": no position error ever
            self._hold = pos
        o_lqr = obs.copy()
        o_lqr[:, OBS["pos"]] = (pos - self._hold).astype(np.float32)
        a_lqr, _ = self.lqr.predict(o_lqr)
        actions = np.full((len(obs), 4), -1.0, dtype=np.float32)
        actions[:, 0] = a_law
        actions = np.where(latched[:, None], np.asarray(a_lqr, dtype=np.float32), actions)
        self._step += 1
        return actions, state

    def __repr__(self) -> str:
        kind = (f"population={len(self.laws)}" if self.schedule is None else f"regimes={len(self.schedule.regimes)}"
                + (f", inertia_bands={len(self.schedule.inertia_bands)}" if self.schedule.inertia_bands else ""))
        return f"NumpySpinUpPolicy({kind}, hidden={self._hidden}, control_dt={self.dt})"
