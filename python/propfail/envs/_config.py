"""The environment keyword arguments -> `propfail._core.EnvConfig`, which converts, resolves and
validates them in the core (every default lives there; see the README's keyword table). This
module adds only the Gymnasium spaces."""

from __future__ import annotations

from types import MappingProxyType
from typing import Any

import numpy as np
from gymnasium import spaces

from .._core import OBS_DIM, EnvConfig
from .._layout import OBS

#: The reward weights' defaults (per second), a read-only view of the core's.
DEFAULT_REWARD: "MappingProxyType[str, float]" = MappingProxyType(EnvConfig.default_reward())


def build_config(**kwargs: Any) -> EnvConfig:
    """Validates the environment keyword arguments (see `QuadrocopterEnv`) and resolves them."""
    return EnvConfig(**kwargs)


def observation_space(config: EnvConfig) -> spaces.Box:
    """`Box(26,)` float32 with the bounds the core guarantees: rotation entries in [-1, 1],
    thrusts in [0, f_max], the lost mask in [0, 1]."""
    low = np.full(OBS_DIM, -np.inf, dtype=np.float32)
    high = np.full(OBS_DIM, np.inf, dtype=np.float32)
    low[OBS["rot"]], high[OBS["rot"]] = -1.0, 1.0
    low[OBS["thrust"]], high[OBS["thrust"]] = 0.0, config.vehicle.f_max
    low[OBS["lost"]], high[OBS["lost"]] = 0.0, 1.0
    return spaces.Box(low, high, dtype=np.float32)


def action_space() -> spaces.Box:
    """Per-propeller normalised thrust command in [-1, 1]."""
    return spaces.Box(-1.0, 1.0, (4,), dtype=np.float32)
