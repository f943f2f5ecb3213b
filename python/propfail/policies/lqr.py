"""The paper's cascaded LQR controller (Section V) as a policy with SB3's `predict` call shape.

The controller runs in Rust over the whole batch (`propfail._core.LqrController`): the outer
translational loop (44)-(46) at 50 Hz, the inner reduced-attitude LQR with motor states
(47)-(49) at the env's control rate (discrete-time design at that rate by default), inputs mapped
to motor forces by (29)-(31) / (36), and the spin-up of Section V-D for one lost propeller.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._layout import OBS
from .._core import OBS_DIM, LqrController
from .. import _arguments as arguments
from .base import Policy
from .observation import env_config

# The ranges the core's `LqrController.act` accepts (it checks them too, but only as part of
# acting): checked here before the policy's memory changes, until the core offers the check
# on its own (`LqrController.check_obs`, used when present).
OBS_LIMITS = {"rot": 1.0 + 1e-6, "lost": 1.0 + 1e-6, "thrust": 1e7}
OBS_LIMIT_OTHER = 1e9
_LIMITS: np.ndarray | None = None


def _limits() -> np.ndarray:
    """The limits above per observation entry, (26,) float64."""
    global _LIMITS
    if _LIMITS is None:
        lim = np.full(OBS_DIM, OBS_LIMIT_OTHER)
        for name, sl in OBS.items():
            lim[sl] = OBS_LIMITS.get(name, OBS_LIMIT_OTHER)
        _LIMITS = lim
    return _LIMITS

__all__ = ["LqrPolicy"]


class LqrPolicy(Policy):
    """The paper's controller for one vehicle and lost set.

    `LqrPolicy.for_env(env)` reads the vehicle, the lost set and the control rate from a propfail
    env. `predict(obs, state=None, episode_start=None, deterministic=True) -> (actions, state)`
    takes one observation (26,) or a batch (N, 26); pass `episode_start` (bool (N,)) at episode
    starts, as SB3's `evaluate_policy` does, or call `reset()`, so that the spin-up and the outer
    loop's filter start afresh. Keyword `options` override Section V's settings (`omega_n`,
    `q_axis`, `r_input`, `discrete`, `spin_up_rate`, ...; see `options`).
    """

    def __init__(self, vehicle: Any, lost: tuple[int, ...], control_hz: float, **options: Any):
        super().__init__()
        self.vehicle = arguments.vehicle(vehicle)
        self.lost = arguments.lost_set(lost)
        self.control_hz = arguments.rate_hz("control_hz", control_hz)
        self._options = dict(options)
        # The design (gain, equilibrium, resolved options) is the same for every batch size:
        # made here, so bad options fail at construction; each batch gets its own controller.
        self._controller = self._new(1)

    @classmethod
    def for_env(cls, env: Any, **options: Any) -> "LqrPolicy":
        cfg = env_config(env)
        return cls(cfg.vehicle, cfg.lost, cfg.control_hz, **options)

    def _new(self, n: int) -> LqrController:
        return LqrController(self.vehicle, list(self.lost), 1.0 / self.control_hz, n, **self._options)

    @property
    def options(self) -> dict[str, Any]:
        """Section V's settings as resolved (defaults filled in)."""
        return self._controller.options()

    @property
    def gain(self) -> np.ndarray:
        """The LQR gain K (u = -K s_e)."""
        return self._controller.gain

    @property
    def equilibrium(self) -> tuple[list[float], list[float], list[float]]:
        """The hover solution the design linearises about: forces f_bar (N), body rates
        omega_bar (rad/s) and the primary axis n_bar (body axes)."""
        return self._controller.equilibrium()

    @property
    def spinning_up(self) -> np.ndarray:
        """Which envs of the current batch are still in the spin-up of Section V-D."""
        if self.num_envs is None:
            return np.zeros(0, dtype=bool)
        return np.asarray(self._controller.spinning_up(), dtype=bool)

    def _allocate(self, n: int) -> None:
        self._controller = self._new(n)

    def _restart(self, mask: np.ndarray) -> None:
        self._controller.reset(mask)

    def _check_obs(self, obs: np.ndarray) -> None:
        check = getattr(self._controller, "check_obs", None)
        if check is not None:
            check(np.ascontiguousarray(obs))
            return
        bad = np.abs(obs) > _limits()  # float32 against float64: compared in float64, as the core does
        if bad.any():
            k, j = np.argwhere(bad)[0]
            name = next(nm for nm, sl in OBS.items() if sl.start <= j < sl.stop)
            raise ValueError(f"observation: '{name}' of env {k} is {obs[k, j]}, outside the controller's range "
                             f"|x| <= {_limits()[j]:e}")

    def _act(self, obs: np.ndarray, state: Any, starts: np.ndarray, deterministic: bool):
        return self._controller.act(np.ascontiguousarray(obs)), state
