"""The observation as policies read it: one (26,) or a batch (N, 26), its fields by name
(`propfail.OBS`), and the propfail env config behind a single, vector, wrapped or SB3 env."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._layout import OBS
from .._core import OBS_DIM

__all__ = ["OBS", "as_obs_batch", "episode_mask", "env_config", "up_in_body"]


def _numbers(name: str, x: Any) -> np.ndarray:
    """`x` as a numeric array (bool, int, float dtypes kept); TypeError for anything that is not
    an array of real numbers (strings, None, dicts, complex), ValueError for a ragged one."""
    if type(x) is np.ndarray and x.dtype.kind in "biuf":  # the common case, fast
        return x
    if x is None or isinstance(x, (str, bytes, dict)):
        raise TypeError(f"{name}: expected an array of numbers, got {type(x).__name__}")
    try:
        arr = np.asarray(x)
    except (ValueError, TypeError) as e:  # ragged nesting
        raise ValueError(f"{name}: expected a rectangular array of numbers ({e})") from None
    if arr.dtype.kind == "O":
        try:
            arr = arr.astype(np.float64)
        except (TypeError, ValueError):
            raise TypeError(f"{name}: expected an array of numbers, got elements that are not numbers") from None
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"{name}: expected real numbers, got dtype {arr.dtype}")
    return arr


def as_obs_batch(observation: Any) -> tuple[np.ndarray, bool]:
    """One observation (26,) or a batch (N, 26), N >= 1 -> ((N, 26) float32, was it a single
    one). TypeError for what is not an array of real numbers (bool included), ValueError for a
    wrong shape or non-finite values (also values that overflow float32)."""
    arr = _numbers("observation", observation)
    if arr.dtype.kind == "b":
        raise TypeError("observation: expected real numbers, got dtype bool")
    single = arr.ndim == 1
    if arr.ndim not in (1, 2) or arr.shape[-1] != OBS_DIM or (arr.ndim == 2 and arr.shape[0] == 0):
        raise ValueError(f"observation: expected shape ({OBS_DIM},) or (N, {OBS_DIM}) with N >= 1, got {arr.shape}")
    if arr.dtype == np.float32:
        obs = arr  # no copy: nothing here writes into it
    else:
        with np.errstate(over="ignore", invalid="ignore"):
            obs = arr.astype(np.float32)
    if single:
        obs = obs[None, :]
    if not np.isfinite(obs).all():
        raise ValueError("observation: must be finite (and within float32 range)")
    return obs, single


def episode_mask(episode_start: Any, n: int, name: str = "episode_start") -> np.ndarray | None:
    """SB3's `episode_start` flags (or a reset mask) as a bool (n,) mask (None when not given).

    Bool flags, or numbers that are exactly 0 or 1 (SB3 passes float arrays in places); shape
    (n,) (a single flag for n = 1 too). TypeError for what is not flags, ValueError for other
    numbers or another length."""
    if episode_start is None:
        return None
    arr = _numbers(name, episode_start)
    if arr.ndim > 1 or arr.size != n:
        raise ValueError(f"{name}: expected {n} flags, shape ({n},), got shape {arr.shape}")
    if arr.dtype.kind != "b":
        bad = ~((arr == 0) | (arr == 1))
        if bad.any():
            raise ValueError(f"{name}: expected bool flags (or 0 / 1), got {arr.reshape(-1)[bad.reshape(-1)][0]!r}")
    return arr.astype(bool).reshape(n)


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
