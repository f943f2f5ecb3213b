"""The observation as policies read it: one (26,) or a batch (N, 26), its fields by name
(`propfail.OBS`), and the propfail env config behind a single, vector, wrapped or SB3 env."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import OBS
from .._core import OBS_DIM

__all__ = ["OBS", "as_obs_batch", "episode_mask", "env_config", "up_in_body"]


def as_obs_batch(observation: Any) -> tuple[np.ndarray, bool]:
    """One observation (26,) or a batch (N, 26) -> ((N, 26) float32, was it a single one)."""
    obs = np.asarray(observation, dtype=np.float32)
    single = obs.ndim == 1
    if single:
        obs = obs[None, :]
    if obs.ndim != 2 or obs.shape[1] != OBS_DIM:
        raise ValueError(f"observation: expected shape ({OBS_DIM},) or (N, {OBS_DIM}), got {np.shape(observation)}")
    return obs, single


def episode_mask(episode_start: Any, n: int, name: str = "episode_start") -> np.ndarray | None:
    """SB3's `episode_start` flags (or a reset mask) as a bool (n,) mask (None when not given)."""
    if episode_start is None:
        return None
    mask = np.asarray(episode_start)
    if mask.dtype != bool and not np.issubdtype(mask.dtype, np.number):
        raise TypeError(f"{name}: expected bool flags, got dtype {mask.dtype}")
    mask = mask.astype(bool).reshape(-1)
    if mask.shape != (n,):
        raise ValueError(f"{name}: expected {n} flags, got shape {np.shape(episode_start)}")
    return mask


def up_in_body(obs: np.ndarray) -> np.ndarray:
    """The inertial vertical in body axes, R^T e_z (the third row of R), shape (..., 3); its
    z component is the vertical component of the body z axis."""
    rot = obs[..., OBS["rot"]]
    return rot.reshape(rot.shape[:-1] + (3, 3))[..., 2, :]


def env_config(env: Any):
    """The resolved `EnvConfig` of a propfail env: single, vector, wrapped, or SB3 adapter."""
    for candidate in (env, getattr(env, "unwrapped", None), getattr(env, "venv", None)):
        cfg = getattr(candidate, "config", None)
        if cfg is not None and hasattr(cfg, "lost"):
            return cfg
    inner = getattr(env, "venv", None)
    if inner is not None and inner is not env:
        return env_config(inner)
    raise TypeError(f"env: expected a propfail environment (single, vector or SB3 adapter), got {type(env).__name__}")
