"""The memory a feed-forward network flies with on the in-flight tasks: a feature map from the
raw observations of a batch of envs to the network's input.

A failure on the `MidFlight*` ids shows only in how the vehicle moves (no mask, the reported
thrusts those of intact motors), so besides the observation the map gives recent changes, an
integral, and optionally clocks, an arrest point and fine-scale copies (`HistoryFeatures`). Not
the previous action: with it, imitation learns to repeat the last action. The same class serves
training (`propfail.training.imitation`) and `LearnedPolicy`, so both compute exactly the same
input; it runs in the core (`propfail._core.control.HistoryFeatures`, the same map that
`NetworkPolicy` flies). Why each feature is there: docs/learned-recovery.md.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._core import control as _control
from .._layout import OBS
from .. import _arguments as arguments
from .base import EnvMemory
from .observation import as_obs_batch, episode_mask

__all__ = ["HistoryFeatures", "FEATURE_DEFAULTS"]

#: The feature map's settings and their defaults (steps, m, m s).
FEATURE_DEFAULTS: dict[str, Any] = {"history": 2, "integral_band": 3.0, "integral_limit": 3.0, "clock_max": 0.0, "clock_thrust": 0.3,
                                     "arrest_point": False, "fine_tau": 0.0}

# What changes are differenced: rates (3), velocity (3), thrusts (4).
_DIFF = np.r_[np.arange(OBS["rates"].start, OBS["rates"].stop), np.arange(OBS["vel"].start, OBS["vel"].stop),
              np.arange(OBS["thrust"].start, OBS["thrust"].stop)]


class HistoryFeatures(EnvMemory):
    """obs (N, 26) -> features (N, `size`): [obs, the per-step changes of rates / velocity /
    thrusts over the last `history` steps (each / dt), the position-error integral, with
    `clock_max` > 0 the four propellers' clocks (s), with `arrest_point` the arrest flag and the
    position relative to the arrest point (m), with `fine_tau` > 0 the nine fine-scale copies].

    - changes: of the body rates, the velocity and the reported thrusts over each of the last
      `history` control steps, divided by the control period (rad/s^2, m/s^2, N/s);
    - integral of the position error (m s): per axis only while |error| < `integral_band` m,
      clamped to +-`integral_limit` m s;
    - clocks: per propeller the time (s) since its reported thrust was last above `clock_thrust`
      N, clipped to `clock_max` (a propeller the network switched off starts its clock);
    - arrest point: `propfail.policies.handover.ArrestPoint`'s flag and the position relative
      to it (zeros before);
    - fine-scale copies: the body rates' and the up direction's (body axes) deviations from
      their exponential means over `fine_tau`, and the velocity, each through tanh at 3 rad/s,
      0.05 and 1 m/s.

    Memory per env restarts at `episode_start`."""

    def __init__(self, control_hz: float, history: int = 2, integral_band: float = 3.0, integral_limit: float = 3.0,
                 clock_max: float = 0.0, clock_thrust: float = 0.3, arrest_point: bool = False,
                 fine_tau: float = 0.0):
        super().__init__()
        self.control_hz = arguments.rate_hz("control_hz", control_hz)
        self.dt = 1.0 / self.control_hz
        if isinstance(history, (bool, np.bool_)) or not isinstance(history, (int, np.integer)):
            raise TypeError(f"history: expected an int in 1..16, got {type(history).__name__} {history!r}")
        if not 1 <= history <= 16:
            raise ValueError(f"history: expected an int in 1..16, got {history!r}")
        self.history = int(history)
        self.integral_band = arguments.real_number("integral_band", integral_band)
        self.integral_limit = arguments.real_number("integral_limit", integral_limit)
        for name, v in (("integral_band", self.integral_band), ("integral_limit", self.integral_limit)):
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name}: must be finite and > 0 (m, m s), got {v!r}")
        self.clock_max = arguments.real_number("clock_max", clock_max)
        self.clock_thrust = arguments.real_number("clock_thrust", clock_thrust)
        if not (math.isfinite(self.clock_max) and 0.0 <= self.clock_max <= 60.0):
            raise ValueError(f"clock_max: must be in [0, 60] s (0: no clocks), got {clock_max!r}")
        if not (math.isfinite(self.clock_thrust) and self.clock_thrust > 0.0):
            raise ValueError(f"clock_thrust: must be finite and > 0 (N), got {clock_thrust!r}")
        if not isinstance(arrest_point, (bool, np.bool_)):
            raise TypeError(f"arrest_point: expected a bool, got {type(arrest_point).__name__} {arrest_point!r}")
        self.arrest_point = bool(arrest_point)
        self.fine_tau = arguments.real_number("fine_tau", fine_tau)
        if not (math.isfinite(self.fine_tau) and 0.0 <= self.fine_tau <= 60.0):
            raise ValueError(f"fine_tau: must be in [0, 60] s (0: no fine-scale copies), got {fine_tau!r}")
        self.size = (26 + self.history * len(_DIFF) + 3 + (4 if self.clock_max > 0.0 else 0) + (4 if self.arrest_point else 0)
                     + (9 if self.fine_tau > 0.0 else 0))
        self._core: Any = None

    def typical_scale(self) -> np.ndarray:
        """A physical scale per feature (m, m/s, -, rad/s, N; per second for the changes; m s):
        the least spread a normalisation should assume, so that states a clumsy policy reaches,
        beyond what an expert's data shows, are not clipped away."""
        obs = np.ones(26)
        obs[OBS["pos"]], obs[OBS["vel"]], obs[OBS["rot"]], obs[OBS["rates"]], obs[OBS["thrust"]] = 0.5, 0.5, 0.2, 1.0, 0.5
        diff = np.r_[np.full(3, 20.0), np.full(3, 2.0), np.full(4, 20.0)]
        return np.r_[obs, np.tile(diff, self.history), np.full(3, 0.2), np.full(4 if self.clock_max > 0.0 else 0, 0.5),
                     np.full(4 if self.arrest_point else 0, 0.5), np.full(9 if self.fine_tau > 0.0 else 0, 0.5)]

    def settings(self) -> dict[str, Any]:
        """The constructor's settings (for a policy's `config.yml`)."""
        out = {"history": self.history, "integral_band": self.integral_band, "integral_limit": self.integral_limit}
        if self.clock_max > 0.0:  # (a file without clocks reads as before)
            out.update(clock_max=self.clock_max, clock_thrust=self.clock_thrust)
        if self.arrest_point:
            out["arrest_point"] = True
        if self.fine_tau > 0.0:
            out["fine_tau"] = self.fine_tau
        return out

    def settings_all(self) -> dict[str, Any]:
        """Every setting (the core's keywords)."""
        return {"history": self.history, "integral_band": self.integral_band, "integral_limit": self.integral_limit,
                "clock_max": self.clock_max, "clock_thrust": self.clock_thrust, "arrest_point": self.arrest_point,
                "fine_tau": self.fine_tau}

    def _allocate(self, n: int) -> None:
        self._core = _control.HistoryFeatures(self.dt, n, **self.settings_all())

    def _restart(self, mask: np.ndarray) -> None:
        self._core.reset(np.ascontiguousarray(mask, dtype=bool))  # the history fills with the episode's first observation

    def __call__(self, obs: Any, episode_start: Any = None) -> np.ndarray:
        """The features of `obs` (raw, (N, 26)) as float32 (N, size); advances the memory."""
        with self._busy():
            obs, _ = as_obs_batch(obs)
            episode_mask(episode_start, len(obs))
            self.begin(len(obs), episode_start)
            return self._core.step(np.ascontiguousarray(obs, dtype=np.float32))

    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        core = state.pop("_core", None)  # a core object: rebuilt on load with its memory
        state["_core_memory"] = None if core is None else np.array(core.memory(), dtype=np.float64)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        memory = state.pop("_core_memory", None)
        super().__setstate__(state)
        self._core = None
        if memory is not None and self._n is not None:
            self._allocate(self._n)
            self._core.set_memory(memory.tolist())
