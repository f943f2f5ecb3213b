"""The numpy `RecoveryController` and its detector as they were before the controller moved into
the Rust core (`propfail._core.control.RecoveryController`): a test-only reference that the
equivalence test (tests/test_recovery_core.py) flies beside the core-backed controller. Copied
from `propfail/policies/recovery/controller.py` and `detector.py`; only the imports differ."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from propfail import _arguments as arguments
from propfail import analysis
from propfail._core import LqrController
from propfail._layout import OBS
from propfail.policies.base import Policy
from propfail.policies.lqr import OBS_LIMIT_OTHER, OBS_LIMITS
from propfail.policies.observation import env_config

__all__ = ["RecoveryController", "PrivilegedRecovery", "HEALTHY", "RECOVERING"]

# ---- the detector (propfail/policies/recovery/detector.py) ----------------------------------

#: Spin sense of propellers 1..4 (1 and 3 negative).
SPIN = np.array([-1.0, 1.0, -1.0, 1.0])
#: Torque signature per N of thrust of propellers 1..4, in force units (tau_x / l, tau_y / l,
#: tau_z / kappa_tau): propeller i lost with thrust f_i leaves the residual -f_i SIGNATURES[i].
SIGNATURES = np.array([[0.0, -1.0, 1.0], [1.0, 0.0, -1.0], [0.0, 1.0, 1.0], [-1.0, 0.0, -1.0]])
#: Number of propellers in each lost set 0..15 (bit i: propeller i + 1).
POPCOUNT = np.array([bin(b).count("1") for b in range(16)])


def propellers(bits: int) -> tuple[int, ...]:
    """The propeller numbers (1..4) of a lost set's bits."""
    return tuple(i + 1 for i in range(4) if bits >> i & 1)


def is_paper_case(bits: int) -> bool:
    """One lost, two opposing, or three lost."""
    n = bin(bits).count("1")
    return n in (1, 3) or bits in (0b0101, 0b1010)


def flown_set(bits: int) -> int:
    """The lost set the controller flies for the lost set `bits`: itself when it is a paper case;
    an adjacent pair is flown as three lost (the lower-numbered remaining propeller off too)."""
    if is_paper_case(bits):
        return bits
    remaining = [i for i in range(4) if not bits >> i & 1]
    return bits | (1 << remaining[0])


def candidates(lost_bits: int) -> list[int]:
    """New lost sets (bits of the newly lost propellers) the identification considers."""
    if lost_bits == 0:
        return [1 << i for i in range(4)] + [0b0101, 0b1010] + [0b1111 ^ (1 << i) for i in range(4)]
    n = bin(lost_bits).count("1")
    if n >= 3:
        return []
    return [1 << i for i in range(4) if not lost_bits >> i & 1]


def motor_step(kf: float, sigma: float, w0: np.ndarray, cmd: np.ndarray, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """The nominal first-order motor (time constant `sigma` s, thrust `kf` w^2) from speeds w0
    under the constant force command `cmd` for `duration` s: (end speeds, mean thrust), exact."""
    wc = np.sqrt(np.maximum(cmd, 0.0) / kf)
    if sigma <= 0:
        return wc, kf * wc * wc
    a = np.exp(-duration / sigma)
    c1 = sigma / duration * (1 - a)
    c2 = sigma / (2 * duration) * (1 - a * a)
    d = w0 - wc
    return wc + d * a, kf * (wc * wc + 2 * wc * d * c1 + d * d * c2)


def identify(summed_residual: np.ndarray, summed_thrust: np.ndarray, lost_bits: int, max_misfit: float) -> int | None:
    """The newly lost set whose signature, scaled by the best alpha in [0, 1.5], best fits the
    residual summed over an alarm (force units, (3,)), given each propeller's summed predicted
    thrust (4,): its bits, or None where no candidate fits within the relative misfit `max_misfit`."""
    big_r = summed_residual
    nr = float(big_r @ big_r)
    best, best_err = None, np.inf
    for cand in candidates(lost_bits):
        idx = [i for i in range(4) if cand >> i & 1]
        s = -(summed_thrust[idx, None] * SIGNATURES[idx]).sum(0)
        ns = float(s @ s)
        if ns <= 0:
            continue
        alpha = min(max(float(big_r @ s) / ns, 0.0), 1.5)
        err = float(np.sum((big_r - alpha * s) ** 2)) / max(nr, 1e-12)
        if err < best_err - 1e-9:
            best, best_err = cand, err
    if best is None or np.sqrt(best_err) > max_misfit:
        return None
    return best


# ---- the controller (propfail/policies/recovery/controller.py) ------------------------------

HEALTHY = 0
RECOVERING = 1
_MODE_NAMES = {HEALTHY: "healthy", RECOVERING: "recovering"}

#: Options of the recovery `LqrController` per number of lost propellers (overridable with
#: `case_options`; `lqr_options` wins over both). One lost: the spin-up hands over to the LQR at
#: 15 rad/s instead of V-D's 10, which catches a heavier vehicle closer to the setpoint. Two
#: lost: axis weights (20, 20), where the paper's (1000, 2) leave some vehicles with mass and
#: inertia +-10 % metres off (a growing nutation). Three lost: the core's. The measurements behind
#: both: RESULTS.md section 5.
DEFAULT_CASE_OPTIONS: dict[int, dict[str, Any]] = {1: {"spin_up_rate": 15.0}, 2: {"q_axis": [20.0, 20.0]}}


#: The largest value of a numeric setting (beyond it the arithmetic would overflow).
_SETTING_MAX = 1e6
#: The range of the healthy LQR's positive weights `q_axis` and `r_input`: R = r_input I is
#: inverted in the design, so a tiny one overflows it (and a tiny q_axis leaves the DARE no
#: stabilising solution); checked up front, so an error names the weight, not the control rate.
_WEIGHT_RANGE = (1e-6, 1e6)


def _setting(name: str, x: Any, strict: bool) -> float:
    """A numeric setting: a real number (TypeError otherwise), finite, > 0 (`strict`) or >= 0, and
    at most `_SETTING_MAX` (ValueError otherwise)."""
    v = arguments.real_number(name, x)
    if not (math.isfinite(v) and (v > 0 if strict else v >= 0) and v <= _SETTING_MAX):
        rel = "> 0" if strict else ">= 0"
        raise ValueError(f"{name}: must be finite, {rel} and <= {_SETTING_MAX:g}, got {x!r}")
    return v


class RecoveryController(Policy):
    """Healthy hover, failure detection and identification, and the paper's controller for the
    identified lost set (module docstring). `RecoveryController.for_env(env)` reads the vehicle
    (with the env's f_max) and the control rate; `predict` as `LqrPolicy`'s.

    Detection settings (defaults tuned for no false alarm in healthy hovers under "mocap" noise
    and a detection within about 20-30 ms of a full loss): `threshold` 0.4 N (|r| while healthy),
    `threshold_recovering` 0.8 N, `relative_threshold` 0.15, `bias_time` 0.2 s (0: no bias
    removal), `persist` 2 steps, `holdoff` 1.5 s after a switch, `max_misfit` 0.5,
    `thrust_model` "command", `delay` 0 s (the loop's latency, observation plus actuation, that
    the motor model delays the commands by; `for_env` reads the env's `obs_delay` +
    `action_delay`).
    Outer loop: `omega_n` 3 rad/s and `zeta` 0.7 for the healthy flight (the recovery controllers
    use the core's per-case values: 1 rad/s, 0.5 for three lost), `healthy_integral_gain` 2 1/s^3,
    `integral_gain` 0.25 1/s^3 while recovering (times omega_n^3; 0: the paper's PD), `integral_limit` 2 m/s^2
    (0.2 g), `integral_band` 3 m, `max_tilt` 0.5 rad (healthy; the core's likewise).
    Healthy LQR (`healthy_gain`, `healthy_model`): `q_rates` 1, `q_yaw_rate` 1 (each in [0, 1e6]),
    `q_axis` 100, `r_input` 1 (each in [1e-6, 1e6]).
    `lqr_options`: extra options of every recovery `LqrController` (e.g. `{"spin_up_rate": 10.0}`
    for V-D's value); `case_options`: per number lost (default `DEFAULT_CASE_OPTIONS`: one lost
    spins up to 15 rad/s, two lost weighs the axis (20, 20)).
    """

    def __init__(
        self,
        vehicle: Any,
        control_hz: float,
        *,
        threshold: float = 0.4,
        threshold_recovering: float = 0.8,
        relative_threshold: float = 0.15,
        bias_time: float = 0.2,
        persist: int = 2,
        holdoff: float = 1.5,
        max_misfit: float = 0.5,
        thrust_model: str = "command",
        delay: float = 0.0,
        integral_gain: float = 0.25,
        healthy_integral_gain: float = 2.0,
        integral_limit: float = 2.0,
        integral_band: float = 3.0,
        omega_n: float = 3.0,
        zeta: float = 0.7,
        max_tilt: float = 0.5,
        q_rates: float = 1.0,
        q_yaw_rate: float = 1.0,
        q_axis: float = 100.0,
        r_input: float = 1.0,
        lqr_options: dict[str, Any] | None = None,
        case_options: dict[int, dict[str, Any]] | None = None,
    ):
        super().__init__()
        self.vehicle = arguments.vehicle(vehicle)
        self.control_hz = arguments.rate_hz("control_hz", control_hz)
        self.dt = 1.0 / self.control_hz
        if not isinstance(thrust_model, str):
            raise TypeError(f"thrust_model: expected 'command' or 'obs', got {type(thrust_model).__name__} {thrust_model!r}")
        if thrust_model not in ("command", "obs"):
            raise ValueError(f"thrust_model: expected 'command' or 'obs', got {thrust_model!r}")
        positive = {"threshold": threshold, "threshold_recovering": threshold_recovering, "max_misfit": max_misfit,
                    "omega_n": omega_n, "zeta": zeta, "integral_limit": integral_limit, "integral_band": integral_band,
                    "q_axis": q_axis, "r_input": r_input}
        non_negative = {"relative_threshold": relative_threshold, "bias_time": bias_time, "holdoff": holdoff,
                        "integral_gain": integral_gain, "healthy_integral_gain": healthy_integral_gain, "q_rates": q_rates,
                        "q_yaw_rate": q_yaw_rate}
        vals = {k: _setting(k, x, strict=True) for k, x in positive.items()}
        vals.update({k: _setting(k, x, strict=False) for k, x in non_negative.items()})
        lo, hi = _WEIGHT_RANGE
        for k in ("q_axis", "r_input"):
            if not lo <= vals[k] <= hi:
                raise ValueError(f"{k}: the healthy LQR's weight must be in [{lo:g}, {hi:g}], got {positive[k]!r}")
        d = _setting("delay", delay, strict=False)
        if d > 1.0:
            raise ValueError(f"delay: at most 1 s, got {delay!r}")
        self.delay = d
        self._delay_steps = int(np.floor(d / self.dt + 1e-9))
        self._delay_frac = max(d - self._delay_steps * self.dt, 0.0)
        if self._delay_frac < 1e-12:
            self._delay_frac = 0.0
        tilt = _setting("max_tilt", max_tilt, strict=True)
        if not tilt < 1.5:
            raise ValueError(f"max_tilt: must be in (0, 1.5) rad, got {max_tilt!r}")
        if isinstance(persist, (bool, np.bool_)) or not isinstance(persist, (int, np.integer)):
            raise TypeError(f"persist: expected an int >= 1, got {type(persist).__name__} {persist!r}")
        if not 1 <= persist <= 1000:
            raise ValueError(f"persist: expected an int in 1..1000, got {persist!r}")
        self.threshold = vals["threshold"]
        self.threshold_recovering = vals["threshold_recovering"]
        self.relative_threshold = vals["relative_threshold"]
        self.bias_time = vals["bias_time"]
        self.persist = int(persist)
        self.holdoff_steps = int(round(min(vals["holdoff"] / self.dt, 2.0**53)))  # min first: a huge rate makes it inf
        self.max_misfit = vals["max_misfit"]
        self.thrust_model = thrust_model
        self.integral_gain = vals["integral_gain"]
        self.healthy_integral_gain = vals["healthy_integral_gain"]
        self.integral_limit = vals["integral_limit"]
        self.integral_band = vals["integral_band"]
        self.omega_n = vals["omega_n"]
        self.zeta = vals["zeta"]
        self.max_tilt = tilt
        q_rates, q_yaw_rate, q_axis, r_input = vals["q_rates"], vals["q_yaw_rate"], vals["q_axis"], vals["r_input"]
        if lqr_options is not None and not isinstance(lqr_options, dict):
            raise TypeError(f"lqr_options: expected a dict of LqrController options, got {type(lqr_options).__name__}")
        if case_options is not None and not isinstance(case_options, dict):
            raise TypeError(f"case_options: expected a dict {{number lost: options}}, got {type(case_options).__name__}")
        for k, o in (case_options or {}).items():
            if isinstance(k, (bool, np.bool_)) or not isinstance(k, (int, np.integer)) or not isinstance(o, dict):
                raise TypeError(f"case_options: expected {{1 | 2 | 3: dict of options}}, got {k!r}: {type(o).__name__}")
            if k not in (1, 2, 3):
                raise ValueError(f"case_options: keys are the number lost, 1, 2 or 3, got {k!r}")
        for opts in [lqr_options or {}, *(case_options or {}).values()]:
            if "integral_gain" in opts or "integral_limit" in opts:
                raise ValueError("lqr_options / case_options: the integral action is the RecoveryController's own "
                                 "(integral_gain, integral_limit; it carries over the switch), not the core LqrController's")
        self.lqr_options = dict(lqr_options or {})
        self.case_options = {int(k): dict(o) for k, o in (DEFAULT_CASE_OPTIONS if case_options is None else case_options).items()}
        v = self.vehicle
        self._m = v.mass
        self._g = v.gravity
        self._l = v.arm_length
        self._kt = v.kappa_tau
        self._kf = v.kappa_f
        self._gamma = v.gamma
        self._sigma = v.sigma_mot
        self._ib = np.array(v.inertia_body)
        self._it = np.array(v.inertia_total)
        self._ipz = v.prop_inertia[1]
        self._fmin, self._fmax = v.f_min, v.f_max
        # One core controller design per flown lost set, made on first use (checks the options).
        self._designs: dict[int, LqrController] = {}
        self._controllers: dict[int, LqrController] = {}
        self._wn: dict[int, float] = {}
        for bits in (0b1000, 0b1010, 0b1110):  # one design per case now: bad options fail here, first
            self._design(bits)
        try:
            self.healthy_gain = self._design_healthy(q_rates, q_yaw_rate, q_axis, r_input)
        except ValueError as e:  # each in range, but not this combination at this control rate: name them all
            raise ValueError(f"q_rates, q_yaw_rate, q_axis, r_input, control_hz: the healthy hover LQR cannot be designed "
                             f"with q_rates={q_rates:g}, q_yaw_rate={q_yaw_rate:g}, q_axis={q_axis:g}, r_input={r_input:g} "
                             f"at {self.control_hz:g} Hz ({e})") from None
        # omega_n of the outer loop flown for each lost set 0..15 (the same for every set of a
        # case, whose options are per number lost; 1 for the healthy entry, never used)
        case_bits = {1: 0b1000, 2: 0b1010, 3: 0b1110}
        self._wn_table = np.array([1.0] + [self._wn[case_bits.get(int(POPCOUNT[b]), 0b1010)] for b in range(1, 16)])

    @classmethod
    def for_env(cls, env: Any, **kwargs: Any) -> "RecoveryController":
        """For a propfail env: its vehicle (with its f_max), control rate and loop delay
        (`obs_delay` + `action_delay`, where the core has them) unless `delay` is given."""
        cfg = env_config(env)
        if "delay" not in kwargs:
            known = cfg.kwargs()
            kwargs["delay"] = float(known.get("obs_delay", 0.0) or 0.0) + float(known.get("action_delay", 0.0) or 0.0)
        return cls(cfg.vehicle, cfg.control_hz, **kwargs)

    # ---- design ----------------------------------------------------------------------------

    def _design_healthy(self, q_rates: float, q_yaw_rate: float, q_axis: float, r_input: float) -> np.ndarray:
        l, kt, ib = self._l, self._kt, self._ib
        a = np.zeros((9, 9))
        b = np.zeros((9, 4))
        m = np.array([[0.0, l, 0.0, -l], [-l, 0.0, l, 0.0], [kt, -kt, kt, -kt]])
        a[0, 5:] = m[0] / ib[0]
        a[1, 5:] = m[1] / ib[1]
        a[2, 5:] = m[2] / ib[2]
        a[2, 2] = -self._gamma / ib[2]
        a[3, 1] = -1.0
        a[4, 0] = 1.0
        if self._sigma > 0:
            a[5:, 5:] = -np.eye(4) / self._sigma
            b[5:, :] = np.eye(4) / self._sigma
        else:  # ideal motors: the inputs act directly
            a = a[:5, :5].copy()
            b = np.zeros((5, 4))
            b[0:3] = m / ib[:, None]
        q = np.zeros((len(a), len(a)))
        q[np.arange(5), np.arange(5)] = [q_rates, q_rates, q_yaw_rate, q_axis, q_axis]
        #: The healthy hover model (A, B) the gain is designed on (continuous time; module docstring).
        self.healthy_model = (a, b)
        k = np.asarray(analysis.lqr(a, b, q, r_input * np.eye(4), dt=self.dt).K)
        if not np.isfinite(k).all():
            raise ValueError(f"healthy LQR: no finite gain for q_rates={q_rates}, q_yaw_rate={q_yaw_rate}, q_axis={q_axis}, r_input={r_input}")
        return k

    def _design(self, bits: int) -> LqrController:
        if bits not in self._designs:
            c = LqrController(self.vehicle, list(propellers(bits)), self.dt, 1, **self._options_for(bits))
            self._designs[bits] = c
            self._wn[bits] = float(c.options()["omega_n"])
        return self._designs[bits]

    def _options_for(self, bits: int) -> dict[str, Any]:
        """The recovery controller's options for a lost set: the case's defaults
        (`case_options`, by the number lost), then `lqr_options`."""
        return {**self.case_options.get(bin(bits).count("1"), {}), **self.lqr_options}

    def _controller(self, bits: int) -> LqrController:
        c = self._controllers.get(bits)
        if c is None:
            self._design(bits)
            c = LqrController(self.vehicle, list(propellers(bits)), self.dt, self._n, **self._options_for(bits))
            self._controllers[bits] = c
        return c

    # ---- memory ----------------------------------------------------------------------------

    def _allocate(self, n: int) -> None:
        self._n = n
        self._controllers = {}
        self._mode = np.zeros(n, dtype=np.int8)
        self._lost = np.zeros(n, dtype=np.int64)  # identified lost set (bits)
        self._flown = np.zeros(n, dtype=np.int64)  # lost set the controller flies (bits)
        self._detected_at = np.full(n, -1, dtype=np.int64)
        self._detections: list[list[tuple[int, tuple[int, ...]]]] = [[] for _ in range(n)]
        self._steps = np.zeros(n, dtype=np.int64)
        self._quiet_until = np.zeros(n, dtype=np.int64)
        self._prev_rates = np.zeros((n, 3))
        self._prev_thrust = np.zeros((n, 4))
        self._w = np.zeros((n, 4))  # motor model speeds |omega_i| (rad/s)
        # the commanded forces (N), latest first, as many as the loop's delay needs
        self._hist = np.zeros((n, self._delay_steps + 2, 4))
        self._run = np.zeros(n, dtype=np.int64)
        self._run_r = np.zeros((n, 3))
        self._run_f = np.zeros((n, 4))
        self._integral = np.zeros((n, 3))
        self.last_residual = np.zeros((n, 3))
        self.last_scale = np.zeros(n)
        self._bias = np.zeros((n, 3))
        self._fresh = np.ones(n, dtype=bool)  # restarted, no observation of the episode yet

    def _restart(self, mask: np.ndarray) -> None:
        self._mode[mask] = HEALTHY
        self._lost[mask] = 0
        self._flown[mask] = 0
        self._detected_at[mask] = -1
        for k in np.flatnonzero(mask):
            self._detections[k] = []
        self._steps[mask] = 0
        self._quiet_until[mask] = 0
        self._run[mask] = 0
        self._run_r[mask] = 0.0
        self._run_f[mask] = 0.0
        self._integral[mask] = 0.0
        self._bias[mask] = 0.0
        self.last_residual[mask] = 0.0
        self._fresh[mask] = True

    # ---- accessors -------------------------------------------------------------------------

    @property
    def mode(self) -> np.ndarray:
        """Per env: "healthy" or "recovering"."""
        if self.num_envs is None:
            return np.zeros(0, dtype=object)
        return np.array([_MODE_NAMES[int(m)] for m in self._mode], dtype=object)

    @property
    def detected_at(self) -> np.ndarray:
        """Per env: the control step (of the episode, the first observation is step 0) at which
        the latest failure was detected, -1 if none."""
        if self.num_envs is None:
            return np.zeros(0, dtype=np.int64)
        return self._detected_at.copy()

    @property
    def identified(self) -> list[tuple[int, ...]]:
        """Per env: the propellers identified as lost (empty while healthy)."""
        if self.num_envs is None:
            return []
        return [propellers(int(b)) for b in self._lost]

    @property
    def controlled_lost(self) -> list[tuple[int, ...]]:
        """Per env: the lost set the active controller flies (an adjacent pair is flown as three)."""
        if self.num_envs is None:
            return []
        return [propellers(int(b)) for b in self._flown]

    @property
    def detections(self) -> list[list[tuple[int, tuple[int, ...]]]]:
        """Per env: every detection of the episode, (control step, identified lost propellers)."""
        if self.num_envs is None:
            return []
        return [list(d) for d in self._detections]

    # ---- the step --------------------------------------------------------------------------

    def _check_obs(self, obs: np.ndarray) -> None:
        """The ranges the core's `LqrController.act` accepts, checked before the memory changes
        (as `LqrPolicy` does)."""
        check = getattr(self._designs[0b1000], "check_obs", None)
        if check is not None:
            check(np.ascontiguousarray(obs))
            return
        for name, sl in OBS.items():
            lim = OBS_LIMITS.get(name, OBS_LIMIT_OTHER)
            part = np.abs(obs[:, sl].astype(np.float64))
            if (part > lim).any():
                k, j = np.argwhere(part > lim)[0]
                raise ValueError(f"observation: '{name}' of env {k} is {obs[k, sl][j]}, outside the controller's range |x| <= {lim:e}")

    def _predicted_thrust(self, obs: np.ndarray, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Mean thrust over the last step, and the propellers' signed speed sum at its start and
        end, for an intact vehicle (zero for the identified-lost propellers)."""
        kf, dt = self._kf, self.dt
        lostmask = (self._lost[:, None] >> np.arange(4)) & 1 == 1
        if self.thrust_model == "obs":
            f1 = obs[:, OBS["thrust"]].astype(np.float64)
            f0 = self._prev_thrust
            favg = 0.5 * (f0 + f1)
            w0, w1 = np.sqrt(np.maximum(f0, 0) / kf), np.sqrt(np.maximum(f1, 0) / kf)
        else:
            # The command applied over the measured interval: with the loop's delay D = m dt +
            # delta (observation plus actuation latency), c_{k-2-m} for delta, then c_{k-1-m}.
            m, delta = self._delay_steps, self._delay_frac
            w0 = self._w
            if delta > 0:
                wm, f_first = motor_step(self._kf, self._sigma, w0, self._hist[:, m + 1], delta)
                w1, f_second = motor_step(self._kf, self._sigma, wm, self._hist[:, m], dt - delta)
                favg = (delta * f_first + (dt - delta) * f_second) / dt
            else:
                w1, favg = motor_step(self._kf, self._sigma, w0, self._hist[:, m], dt)
            self._w = np.where(starts[:, None], self._w, w1)
        favg = np.where(lostmask, 0.0, favg)
        w0 = np.where(lostmask, 0.0, w0)
        w1 = np.where(lostmask, 0.0, w1)
        return favg, (w0 * SPIN).sum(1), (w1 * SPIN).sum(1)

    def _omega_dot(self, om: np.ndarray, f: np.ndarray, wsum: np.ndarray) -> np.ndarray:
        l, kt = self._l, self._kt
        tau = np.stack([(f[:, 1] - f[:, 3]) * l, (f[:, 2] - f[:, 0]) * l,
                        kt * (f[:, 0] - f[:, 1] + f[:, 2] - f[:, 3]) - self._gamma * om[:, 2]], axis=1)
        h = om * self._it
        h[:, 2] += self._ipz * wsum
        return (tau - np.cross(om, h)) / self._ib

    def _detect(self, obs: np.ndarray, starts: np.ndarray) -> None:
        rates = obs[:, OBS["rates"]].astype(np.float64)
        favg, ws0, ws1 = self._predicted_thrust(obs, starts)
        # Mean predicted angular acceleration over the step (trapezoid of the rigid-body model).
        pred = 0.5 * (self._omega_dot(self._prev_rates, favg, ws0) + self._omega_dot(rates, favg, ws1))
        meas = (rates - self._prev_rates) / self.dt
        tau = (meas - pred) * self._ib
        units = np.array([self._l, self._l, self._kt])
        raw = tau / units
        raw[starts] = 0.0
        # Slow model errors (inertia in the gyroscopic terms of a spinning vehicle, a centre-of-
        # mass offset) are a bias of the residual in the body frame: tracked by a low-pass of time
        # constant `bias_time` (frozen during an alarm) and removed; a loss is a step.
        r = raw - self._bias
        self.last_residual = r
        mag = np.linalg.norm(r, axis=1)
        # The model's errors (inertia, motor lag) grow with what it predicts: the threshold too.
        scale = np.linalg.norm(pred * self._ib / units, axis=1)
        self.last_scale = scale
        thr = np.where(self._mode == HEALTHY, self.threshold, self.threshold_recovering) + self.relative_threshold * scale
        armed = (~starts) & (self._steps >= self._quiet_until) & (POPCOUNT[self._lost] < 3)
        alarm = armed & (mag > thr)
        if self.bias_time > 0:
            track = ~alarm & ~starts
            self._bias = np.where(track[:, None], self._bias + min(self.dt / self.bias_time, 1.0) * (raw - self._bias), self._bias)
        self._run = np.where(alarm, self._run + 1, 0)
        self._run_r = np.where(alarm[:, None], self._run_r + r, 0.0)
        self._run_f = np.where(alarm[:, None], self._run_f + favg, 0.0)
        for k in np.flatnonzero(self._run >= self.persist):
            new = self._identify(k)
            if new is None:
                self._run[k] = 0
                self._run_r[k] = 0.0
                self._run_f[k] = 0.0
                continue
            self._switch(k, int(self._lost[k]) | new)
        self._prev_rates = rates
        self._prev_thrust = obs[:, OBS["thrust"]].astype(np.float64)

    def _identify(self, k: int) -> int | None:
        return identify(self._run_r[k], self._run_f[k], int(self._lost[k]), self.max_misfit)

    def _switch(self, k: int, bits: int) -> None:
        flown = flown_set(bits)
        self._lost[k] = bits
        self._flown[k] = flown
        self._mode[k] = RECOVERING
        self._detected_at[k] = self._steps[k]
        self._detections[k].append((int(self._steps[k]), propellers(bits)))
        self._quiet_until[k] = self._steps[k] + self.holdoff_steps
        self._run[k] = 0
        self._run_r[k] = 0.0
        self._run_f[k] = 0.0
        self._bias[k] = 0.0
        mask = np.zeros(self._n, dtype=bool)
        mask[k] = True
        self._controller(flown).reset(mask)
        # The motor model: the newly lost propellers have stopped.
        for i in range(4):
            if bits >> i & 1:
                self._w[k, i] = 0.0

    def _update_integral(self, e: np.ndarray, starts: np.ndarray) -> None:
        """The integral term a_I = k_i int(e) dt (m/s^2), with the gain of the env's mode."""
        # Recovering: integral_gain at omega_n = 1 rad/s, scaled by omega_n^3 of the case flown, so
        # that s^3 + 2 zeta omega_n s^2 + omega_n^2 s + k_i keeps its shape (stable for k_i <
        # 2 zeta omega_n^3: the unscaled 0.25 would be unstable at three lost's 0.5 rad/s).
        wn = self._wn_table[self._flown]
        k = np.where(self._mode == HEALTHY, self.healthy_integral_gain, self.integral_gain * wn**3)[:, None]
        inside = (np.abs(e) < self.integral_band) & ~starts[:, None]
        self._integral = np.where(inside, self._integral + k * e * self.dt, self._integral)
        np.clip(self._integral, -self.integral_limit, self.integral_limit, out=self._integral)

    def _healthy_forces(self, obs: np.ndarray, idx: np.ndarray) -> np.ndarray:
        o = obs[idx].astype(np.float64)
        e, v = o[:, OBS["pos"]], o[:, OBS["vel"]]
        rot = o[:, OBS["rot"]].reshape(-1, 3, 3)
        om = o[:, OBS["rates"]]
        f_meas = o[:, OBS["thrust"]]
        wn, z = self.omega_n, self.zeta
        acc = -2 * z * wn * v - wn * wn * e - self._integral[idx]
        h = np.hypot(acc[:, 0], acc[:, 1])
        h_max = np.maximum(acc[:, 2] + self._g, 0.1 * self._g) * np.tan(self.max_tilt)
        scale = np.where(h > h_max, h_max / np.maximum(h, 1e-12), 1.0)
        acc[:, 0] *= scale
        acc[:, 1] *= scale
        td = acc + np.array([0.0, 0.0, self._g])
        norm = np.maximum(np.linalg.norm(td, axis=1), 1e-6)
        n_des = td / norm[:, None]
        f_sum = self._m * norm
        nb = np.einsum("nji,nj->ni", rot, n_des)  # R^T n_des
        base = f_sum / 4.0
        s = np.concatenate([om, nb[:, :2], f_meas - base[:, None]], axis=1)[:, : self.healthy_gain.shape[1]]
        u = -s @ self.healthy_gain.T
        return base[:, None] + u

    def _act(self, obs: np.ndarray, state: Any, starts: np.ndarray, deterministic: bool):
        n = len(obs)
        # An env restarted by reset(mask) starts its episode at this observation, flagged or not.
        starts = starts | self._fresh
        self._fresh[:] = False
        if starts.any():
            th = obs[starts][:, OBS["thrust"]].astype(np.float64)
            # The intact-motor model starts at the reported thrust; a running motor never reports
            # less than f_min, so a reading below it (a propeller already lost at the start, with
            # observe_failure="mask") starts at the median of the four instead.
            model = np.where(th < self._fmin, np.median(th, axis=1, keepdims=True), th)
            self._w[starts] = np.sqrt(np.maximum(model, 0.0) / self._kf)
            self._hist[starts] = model[:, None, :]  # before the episode: holding that thrust
            self._prev_rates[starts] = obs[starts][:, OBS["rates"]]
            self._prev_thrust[starts] = th
        self._detect(obs, starts)
        e = obs[:, OBS["pos"]].astype(np.float64)
        self._update_integral(e, starts)
        forces = np.zeros((n, 4))
        healthy = np.flatnonzero(self._mode == HEALTHY)
        if len(healthy):
            forces[healthy] = self._healthy_forces(obs, healthy)
        actions = np.zeros((n, 4), dtype=np.float32)
        span = self._fmax - self._fmin
        forces = np.clip(forces, self._fmin, self._fmax)
        if len(healthy):
            actions[healthy] = (2.0 * (forces[healthy] - self._fmin) / span - 1.0).astype(np.float32)
        for bits in np.unique(self._flown[self._mode == RECOVERING]):
            bits = int(bits)
            rows = self._flown == bits
            rows &= self._mode == RECOVERING
            shifted = np.array(obs, dtype=np.float32, copy=True)
            shifted[:, OBS["pos"]] += (self._integral / self._wn[bits] ** 2).astype(np.float32)
            a = np.asarray(self._controller(bits).act(np.ascontiguousarray(shifted)), dtype=np.float32)
            actions[rows] = a[rows]
        # The forces commanded (what the motor model follows), from the actions as the env maps them.
        cmd = self._fmin + 0.5 * (np.clip(actions.astype(np.float64), -1, 1) + 1.0) * span
        self._hist = np.roll(self._hist, 1, axis=1)
        self._hist[:, 0] = cmd
        self._steps += 1
        return actions, state



class PrivilegedRecovery(RecoveryController):
    """`RecoveryController` told the truth (as `propfail.training.imitation.PrivilegedRecovery`
    was over the numpy controller)."""

    def __init__(self, *args: Any, **kwargs: Any):
        super().__init__(*args, **{**kwargs, "threshold": 1e6, "threshold_recovering": 1e6})

    def switch_to(self, lost_bits: np.ndarray) -> None:
        if self.num_envs is None or len(lost_bits) != self.num_envs:
            return
        for k in np.flatnonzero((lost_bits != self._lost) & (lost_bits != 0)):
            self._switch(int(k), int(lost_bits[k]))
