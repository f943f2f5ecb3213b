"""Keyword arguments of the environments -> the core task config. One place for defaults and
validation, used by the single and the vector env alike."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
from gymnasium import spaces

from .._core import OBS_DIM
from .._vehicle import resolve_vehicle

#: Reward weights (see `propfail.envs.QuadrocopterEnv`'s docstring). Units: per second.
DEFAULT_REWARD = {
    "alive": 1.0, "pos": 0.04, "vel": 0.01, "tilt": 0.0, "action": 0.0, "crash": 10.0, "pos_clip": 10.0, "vel_clip": 20.0,
}


def _range(name: str, value: Any, lo_bound: float = -math.inf) -> tuple[float, float]:
    """A scalar v gives (v, v); a pair gives (lo, hi)."""
    if np.isscalar(value):
        v = float(value)
        rng = (v, v)
    else:
        seq = list(value)
        if len(seq) != 2:
            raise ValueError(f"{name}: expected a value or a (lo, hi) pair, got {value!r}")
        rng = (float(seq[0]), float(seq[1]))
    if not (all(math.isfinite(v) for v in rng) and lo_bound <= rng[0] <= rng[1]):
        raise ValueError(f"{name}: expected finite lo <= hi (lo >= {lo_bound}), got {value!r}")
    return rng


def _vec3(name: str, value: Any) -> tuple[float, float, float]:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected 3 finite values (m), got {value!r}")
    return tuple(float(v) for v in arr)  # type: ignore[return-value]


def _lost(value: Any) -> tuple[int, ...]:
    if isinstance(value, (int, np.integer)):
        value = (int(value),)
    try:
        props = tuple(sorted(int(p) for p in value))
    except TypeError:
        raise TypeError(f"lost: expected a tuple of propeller numbers 1..4, got {value!r}") from None
    if any(p not in (1, 2, 3, 4) for p in props) or len(set(props)) != len(props):
        raise ValueError(f"lost: propeller numbers must be distinct and in 1..4, got {value!r}")
    return props


@dataclass(frozen=True)
class EnvConfig:
    """Resolved settings of an environment (all SI units)."""

    core: dict[str, Any] = field(repr=False)
    vehicle: Any
    lost: tuple[int, ...]
    control_hz: float
    physics_dt: float
    max_episode_steps: int
    start: str

    @property
    def control_dt(self) -> float:
        return 1.0 / self.control_hz

    def observation_space(self) -> spaces.Box:
        low = np.full(OBS_DIM, -np.inf, dtype=np.float32)
        high = np.full(OBS_DIM, np.inf, dtype=np.float32)
        low[6:15], high[6:15] = -1.0, 1.0
        low[18:22], high[18:22] = 0.0, self.vehicle.f_max
        low[22:26], high[22:26] = 0.0, 1.0
        return spaces.Box(low, high, dtype=np.float32)

    @staticmethod
    def action_space() -> spaces.Box:
        return spaces.Box(-1.0, 1.0, (4,), dtype=np.float32)


def build_config(
    *,
    lost: Sequence[int] | int = (),
    failure_time: float = 0.0,
    vehicle: Any = "paper",
    f_max: float | None = None,
    control_hz: float = 100.0,
    physics_dt: float = 0.001,
    start_height: float = 10.0,
    episode_seconds: float = 10.0,
    max_episode_steps: int | None = None,
    setpoint: Sequence[float] | None = None,
    start: str = "hover",
    periodic_rho: float = 0.5,
    start_offset: Sequence[float] = (0.0, 0.0, 0.0),
    start_yaw_rate: float | Sequence[float] = 0.0,
    init_pos_max: float = 0.0,
    init_tilt_max: float = 0.0,
    init_rate_max: float = 0.0,
    init_vel_max: float = 0.0,
    random_yaw: bool = False,
    mass_scale: float | Sequence[float] = 1.0,
    inertia_scale: float | Sequence[float] = 1.0,
    reward: Mapping[str, float] | None = None,
    bounds: Sequence[float] = (10.0, 10.0, 10.0),
    max_body_rate: float = 1000.0,
    linear_drag: float = 0.0,
    rotational_damping: float = 0.0,
    rigid_body: str = "paper",
    ground: str = "crash",
    max_landing_speed: float = 1.0,
) -> EnvConfig:
    """Validates the environment keyword arguments (see `QuadrocopterEnv`) and resolves them."""
    v = resolve_vehicle(vehicle, f_max)
    lost_t = _lost(lost)
    if not (isinstance(control_hz, (int, float)) and math.isfinite(control_hz) and control_hz > 0):
        raise ValueError(f"control_hz: must be a finite number > 0 Hz, got {control_hz!r}")
    if not (math.isfinite(episode_seconds) and episode_seconds > 0):
        raise ValueError(f"episode_seconds: must be finite and > 0 s, got {episode_seconds!r}")
    steps = max_episode_steps if max_episode_steps is not None else int(round(episode_seconds * control_hz))
    if int(steps) < 1:
        raise ValueError(f"max_episode_steps: must be >= 1, got {steps!r}")
    if start not in ("hover", "periodic"):
        raise ValueError(f"start: must be 'hover' or 'periodic', got {start!r}")
    reward_w = dict(DEFAULT_REWARD)
    if reward is not None:
        unknown = set(reward) - set(DEFAULT_REWARD)
        if unknown:
            raise ValueError(f"reward: unknown weights {sorted(unknown)}; known: {sorted(DEFAULT_REWARD)}")
        reward_w.update({k: float(x) for k, x in reward.items()})
    core: dict[str, Any] = {
        "vehicle": v,
        "lost": list(lost_t),
        "failure_time": float(failure_time),
        "control_dt": 1.0 / float(control_hz),
        "physics_dt": float(physics_dt),
        "max_episode_steps": int(steps),
        "start": start,
        "start_height": float(start_height),
        "start_offset": list(_vec3("start_offset", start_offset)),
        "init_pos_max": float(init_pos_max),
        "init_tilt_max": float(init_tilt_max),
        "init_rate_max": float(init_rate_max),
        "init_vel_max": float(init_vel_max),
        "start_yaw_rate": list(_range("start_yaw_rate", start_yaw_rate)),
        "random_yaw": bool(random_yaw),
        "mass_scale": list(_range("mass_scale", mass_scale, 1e-3)),
        "inertia_scale": list(_range("inertia_scale", inertia_scale, 1e-3)),
        "setpoint": None if setpoint is None else list(_vec3("setpoint", setpoint)),
        "reward": reward_w,
        "bounds": list(_vec3("bounds", bounds)),
        "max_body_rate": float(max_body_rate),
        "linear_drag": float(linear_drag),
        "rotational_damping": float(rotational_damping),
        "rigid_body": rigid_body,
        "ground": ground,
        "max_landing_speed": float(max_landing_speed),
    }
    if start == "periodic":
        if not lost_t:
            raise ValueError("start: 'periodic' needs a lost set (the periodic solutions are for 1-3 lost)")
        from ..analysis import periodic_solution

        sol = periodic_solution(v, lost_t, rho=periodic_rho if len(lost_t) == 1 else None)
        core["periodic"] = {
            "omega_body": [float(x) for x in sol.omega_body],
            "primary_axis": [float(x) for x in sol.primary_axis],
            "propeller_speeds": [float(x) for x in sol.propeller_speeds],
        }
    return EnvConfig(core=core, vehicle=v, lost=lost_t, control_hz=float(control_hz), physics_dt=float(physics_dt),
                     max_episode_steps=int(steps), start=start)
