"""The paper's cascaded LQR controller (Section V) as a policy with SB3's `predict` call shape.

The controller runs in Rust over the whole batch (`propfail._core.LqrController`): the outer
translational loop (44)-(46) at 50 Hz, the inner reduced-attitude LQR with motor states
(47)-(49) at the env's control rate (discrete-time design at that rate by default), inputs mapped
to motor forces by (29)-(31) / (36), and the spin-up of Section V-D for one lost propeller.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._core import OBS_DIM, LqrController


def _env_config(env: Any):
    """The resolved `EnvConfig` of a propfail env: single, vector, wrapped, or SB3 adapter."""
    for candidate in (env, getattr(env, "unwrapped", None), getattr(env, "venv", None)):
        cfg = getattr(candidate, "config", None)
        if cfg is not None and hasattr(cfg, "lost"):
            return cfg
    inner = getattr(env, "venv", None)
    if inner is not None and inner is not env:
        return _env_config(inner)
    raise TypeError(f"env: expected a propfail environment (single, vector or SB3 adapter), got {type(env).__name__}")


def as_obs_batch(observation: Any) -> tuple[np.ndarray, bool]:
    """One observation (26,) or a batch (N, 26) -> ((N, 26) float32, was it a single one)."""
    obs = np.asarray(observation, dtype=np.float32)
    single = obs.ndim == 1
    if single:
        obs = obs[None, :]
    if obs.ndim != 2 or obs.shape[1] != OBS_DIM:
        raise ValueError(f"observation: expected shape ({OBS_DIM},) or (N, {OBS_DIM}), got {np.shape(observation)}")
    return obs, single


def episode_mask(episode_start: Any, n: int) -> np.ndarray | None:
    """SB3's `episode_start` flags as a bool (n,) mask (None when not given)."""
    if episode_start is None:
        return None
    mask = np.asarray(episode_start, dtype=bool).reshape(-1)
    if mask.shape != (n,):
        raise ValueError(f"episode_start: expected {n} flags, got shape {np.shape(episode_start)}")
    return mask


class LqrPolicy:
    """The paper's controller for one vehicle and lost set.

    `LqrPolicy.for_env(env)` reads the vehicle, the lost set and the control rate from a propfail
    env. `predict(obs, state=None, episode_start=None, deterministic=True) -> (actions, None)`
    takes one observation (26,) or a batch (N, 26); pass `episode_start` (bool (N,)) at episode
    starts, as SB3's `evaluate_policy` does, or call `reset()`, so that the spin-up and the outer
    loop's filter start afresh. Keyword `options` override Section V's settings (`omega_n`,
    `q_axis`, `r_input`, `discrete`, `spin_up_rate`, ...; see `options`).
    """

    def __init__(self, vehicle: Any, lost: tuple[int, ...], control_hz: float, **options: Any):
        if not lost:
            raise ValueError("lost: the LQR baseline needs a lost set; (4,), (2, 4), (2, 3, 4) or their symmetric images")
        self.vehicle = vehicle
        self.lost = tuple(lost)
        self.control_hz = float(control_hz)
        self._options = dict(options)
        self._controller: LqrController | None = None
        self._make(1)

    @classmethod
    def for_env(cls, env: Any, **options: Any) -> "LqrPolicy":
        cfg = _env_config(env)
        return cls(cfg.vehicle, cfg.lost, cfg.control_hz, **options)

    def _make(self, n: int) -> LqrController:
        if self._controller is None or self._controller.num_envs != n:
            self._controller = LqrController(self.vehicle, list(self.lost), 1.0 / self.control_hz, n, **self._options)
        return self._controller

    @property
    def options(self) -> dict[str, Any]:
        return self._make(1).options()

    @property
    def gain(self) -> np.ndarray:
        """The LQR gain K (u = -K s_e)."""
        return self._make(1).gain

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Forgets the controller memory of all envs (or those in `mask`)."""
        if self._controller is not None:
            self._controller.reset(None if mask is None else np.asarray(mask, dtype=bool))

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True):
        obs, single = as_obs_batch(observation)
        n = obs.shape[0]
        fresh = self._controller is None or self._controller.num_envs != n
        ctrl = self._make(n)
        mask = episode_mask(episode_start, n)
        if mask is not None and mask.any() and not fresh:
            ctrl.reset(mask)
        actions = ctrl.act(np.ascontiguousarray(obs))
        return (actions[0] if single else actions), None
