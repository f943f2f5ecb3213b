"""The three-lost spin-up, started by a detection: `DetectedSpinUp` flies a
`RecoveryController` until it has three propellers down for an env (identified, or flown as
three after an adjacent pair), then hands that env to the searched spin-up schedule
(`propfail.policies.spinup.law.SpinUpPolicy`, the shipped one by default) with the
schedule's memory restarted, so the schedule's clock (full thrust, coast, law, LQR) starts at the
detection instead of at the episode start it was searched for.

The schedule is defined for propellers (2, 3, 4) lost (propeller 1 at +x left). Any other
remaining propeller is mapped there by the vehicle's symmetry (docs/conventions.md: propeller i
at +x, +y, -x, -y for i = 1..4, spins -, +, -, +):

- propeller 3 left: a half turn of the body frame about z (B = diag(-1, -1, 1));
- propeller 2 or 4 left: a mirror (B swaps x and y, or x and -y, in body and world alike), which
  also reverses every spin, so the remaining propeller turns the way propeller 1 does.

The observation is mapped into that frame (world vectors x' = W x, body rates w' = det(B) B w as a
pseudo-vector, R' = W R B^T, thrusts and mask permuted) and the schedule's actions back
(permuted). Envs not handed over fly the `RecoveryController`; the schedule also flies them (its
output is unused) and restarts at the hand-over.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ... import _arguments as arguments
from ..._layout import OBS
from ..base import Policy
from ..observation import env_config
from ..recovery import RecoveryController
from . import folder
from .law import SpinUpPolicy

__all__ = ["DetectedSpinUp", "symmetry_map", "to_canonical", "from_canonical"]


def _maps() -> dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per remaining propeller j (1..4): (B body map, W world map, perm) with canonical
    propeller c (0-based) = real propeller perm[c] (0-based)."""
    eye = np.eye(3)
    half = np.diag([-1.0, -1.0, 1.0])
    swap = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    swap_neg = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    return {
        1: (eye, eye, np.array([0, 1, 2, 3])),
        2: (swap, swap, np.array([1, 0, 3, 2])),
        3: (half, eye, np.array([2, 3, 0, 1])),
        4: (swap_neg, swap_neg, np.array([3, 2, 1, 0])),
    }


_MAPS = _maps()


def symmetry_map(remaining: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(B, W, perm) of the map that puts propeller `remaining` (1..4) where propeller 1 is."""
    if remaining not in _MAPS:
        raise ValueError(f"remaining: expected a propeller 1..4, got {remaining!r}")
    return _MAPS[remaining]


def to_canonical(obs: np.ndarray, remaining: np.ndarray) -> np.ndarray:
    """(N, 26) observations in the frame where each env's `remaining` propeller (N,) is
    propeller 1."""
    out = np.array(obs, dtype=np.float64, copy=True)
    for j in (2, 3, 4):
        rows = remaining == j
        if not rows.any():
            continue
        b, w, perm = _MAPS[j]
        o = np.asarray(obs, dtype=np.float64)[rows]
        det = np.linalg.det(b)
        rot = o[:, OBS["rot"]].reshape(-1, 3, 3)
        out[np.ix_(rows, range(0, 3))] = o[:, OBS["pos"]] @ w.T
        out[np.ix_(rows, range(3, 6))] = o[:, OBS["vel"]] @ w.T
        out[np.ix_(rows, range(6, 15))] = np.einsum("ij,njk,lk->nil", w, rot, b).reshape(-1, 9)
        out[np.ix_(rows, range(15, 18))] = det * (o[:, OBS["rates"]] @ b.T)
        out[np.ix_(rows, range(18, 22))] = o[:, OBS["thrust"]][:, perm]
        out[np.ix_(rows, range(22, 26))] = o[:, OBS["lost"]][:, perm]
    return out.astype(np.float32)


def from_canonical(actions: np.ndarray, remaining: np.ndarray) -> np.ndarray:
    """(N, 4) actions of the canonical frame back to the real propellers."""
    out = np.array(actions, dtype=np.float32, copy=True)
    for j in (2, 3, 4):
        rows = remaining == j
        if rows.any():
            perm = _MAPS[j][2]
            real = np.empty_like(out[rows])
            real[:, perm] = out[rows]
            out[rows] = real
    return out


class DetectedSpinUp(Policy):
    """`RecoveryController` until three are down, then the spin-up schedule (module doc).

    `DetectedSpinUp(recovery, spin_up)`; `DetectedSpinUp.for_env(env)` builds both (the shipped
    LoseThree-v0 schedule, which needs the env's vehicle to be the 7.6 N one it was searched on).
    Per env: `handed_over` (bool), `handover_step` (control step, -1 if none), `remaining`
    (the propeller the spin-up flies, 0 if none); `detections`, `detected_at`, `identified`,
    `mode` are the recovery controller's (the detections are its alone).

    A vehicle-adaptive schedule flies without its thrust-to-weight shift here (`SpinUpLaw.adapt`
    reads the hover thrust at the schedule's first step, which at a detection in flight is not a
    hover) and with its inertia shift (`SpinUpLaw.adapt_inertia` reads the rates' response to the
    burst, which a detection does not disturb).

    `after_pair=False`: an env whose controller flew an opposing pair before its third loss
    (successive failures: the vehicle already spins at the pair's ~30 rad/s) stays with the
    RecoveryController, whose three-lost LQR takes the spinning vehicle as the Successive-v0
    baseline does (it holds more of those episodes than the schedule's yawing regimes: RESULTS.md
    section 7)."""

    def __init__(self, recovery: RecoveryController, spin_up: Any, after_pair: bool = True):
        super().__init__()
        self.after_pair = arguments.flag("after_pair", after_pair)
        if not isinstance(recovery, RecoveryController):
            raise TypeError(f"recovery: expected a RecoveryController, got {type(recovery).__name__}")
        if not hasattr(spin_up, "predict"):
            raise TypeError(f"spin_up: expected a policy with predict, got {type(spin_up).__name__}")
        if isinstance(spin_up, SpinUpPolicy):
            spin_up = spin_up.without_adaptation(inertia=False)
        self.recovery = recovery
        self.spin_up = spin_up

    @classmethod
    def for_env(cls, env: Any, spin_up: Any = None, after_pair: bool = True, **recovery_options: Any) -> "DetectedSpinUp":
        """The RecoveryController for `env` and `spin_up` (default: the schedule that ships in
        the package, `POLICY_ROOT/LoseThree-v0`, whatever `$PROPFAIL_POLICIES` says: a fixed
        baseline); the env's nominal f_max must be the schedule's (7.6 N)."""
        if spin_up is None:
            spin_up = folder.shipped()
        f_env, f_law = env_config(env).vehicle.f_max, getattr(getattr(spin_up, "vehicle", None), "f_max", None)
        if f_law is not None and abs(f_env - f_law) > 1e-9:
            raise ValueError(f"env: the spin-up schedule was searched with f_max {f_law} N, the env has {f_env} N")
        dt_env, dt_law = env_config(env).control_dt, getattr(spin_up, "dt", None)
        if dt_law is not None and abs(dt_env - dt_law) > 1e-12:
            raise ValueError(f"env: the spin-up schedule flies at a control period of {dt_law} s, the env at {dt_env} s")
        return cls(RecoveryController.for_env(env, **recovery_options), spin_up, after_pair=after_pair)

    def _allocate(self, n: int) -> None:
        self._remaining = np.zeros(n, dtype=np.int64)
        self._handover_step = np.full(n, -1, dtype=np.int64)
        self._steps = np.zeros(n, dtype=np.int64)
        self._flew_pair = np.zeros(n, dtype=bool)

    def _restart(self, mask: np.ndarray) -> None:
        self._remaining[mask] = 0
        self._handover_step[mask] = -1
        self._steps[mask] = 0
        self._flew_pair[mask] = False

    @property
    def handed_over(self) -> np.ndarray:
        return self._remaining > 0 if self.num_envs is not None else np.zeros(0, dtype=bool)

    @property
    def handover_step(self) -> np.ndarray:
        return self._handover_step.copy() if self.num_envs is not None else np.zeros(0, dtype=np.int64)

    @property
    def remaining(self) -> np.ndarray:
        return self._remaining.copy() if self.num_envs is not None else np.zeros(0, dtype=np.int64)

    @property
    def detections(self):
        return self.recovery.detections

    @property
    def detected_at(self):
        return self.recovery.detected_at

    @property
    def identified(self):
        return self.recovery.identified

    @property
    def mode(self):
        return self.recovery.mode

    def _act(self, obs: np.ndarray, state: Any, starts: np.ndarray, deterministic: bool):
        n = len(obs)
        a_rec, _ = self.recovery.predict(obs, episode_start=starts)
        flown = self.recovery.controlled_lost
        new = np.zeros(n, dtype=bool)
        for k in np.flatnonzero(self._remaining == 0):
            if len(flown[k]) == 2:  # a flown pair is an opposing one (an adjacent pair is flown as three)
                self._flew_pair[k] = True
            if len(flown[k]) == 3 and (self.after_pair or not self._flew_pair[k]):
                self._remaining[k] = ({1, 2, 3, 4} - set(flown[k])).pop()
                self._handover_step[k] = self._steps[k]
                new[k] = True
        canonical = to_canonical(obs, self._remaining)
        a_spin, _ = self.spin_up.predict(canonical, episode_start=starts | new)
        a_spin = from_canonical(np.asarray(a_spin, dtype=np.float32), self._remaining)
        actions = np.where((self._remaining > 0)[:, None], a_spin, np.asarray(a_rec, dtype=np.float32))
        self._steps += 1
        return actions.astype(np.float32), state
