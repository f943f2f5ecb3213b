"""What the single and the vector env share beyond the core: seeds checked before anything
changes, use after `close()` refused, and copies and pickles that carry the simulator's full
state (so a copy continues bit-identically and independently)."""

from __future__ import annotations

import copy
import pickle
import sys
from typing import Any

import numpy as np
from gymnasium.envs import registration
from gymnasium.error import ClosedEnvironmentError


def seed_value(seed: Any, name: str = "seed") -> int | None:
    """A reset seed: None or an integer in [0, 2**64) (Python or numpy; not a bool or str)."""
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"{name}: expected an int in [0, 2**64) or None, got {type(seed).__name__}")
    s = int(seed)
    if not 0 <= s < 2**64:
        raise ValueError(f"{name}: must be in [0, 2**64), got {s}")
    return s


def core_seed(env: Any, seed: int | None, seeded: bool) -> int | None:
    """The core seed for a reset: the given seed, else (first reset) one drawn from the env's
    `np_random` so that seeding gymnasium's generator alone also fixes the episode."""
    if seed is not None:
        return seed
    if not seeded:
        return int(env.np_random.integers(0, 2**63))
    return None


def make_time_limit() -> int | None:
    """The `max_episode_steps` of the `gymnasium.make` call that is constructing this env, if any.

    `make` keeps that argument for the `TimeLimit` it wraps around the env, so the env (which
    truncates itself after `episode_seconds`) would cut the episode first; reading it from the
    `make` frame lets it win, as a user of `gym.make` expects. Only `make`'s own frame (found by
    its code object) is read, and only that documented argument."""
    frame = sys._getframe(1)
    for _ in range(8):  # make -> env_creator -> __init__ (and a subclass or two)
        if frame is None:
            return None
        if frame.f_code is registration.make.__code__:
            steps = frame.f_locals.get("max_episode_steps")
            if steps is None:  # gym.make(spec): the spec's own limit
                steps = getattr(frame.f_locals.get("env_spec"), "max_episode_steps", None)
            if steps is None:
                return None
            # gymnasium reads -1 as "no TimeLimit"; these envs always truncate themselves, so a
            # limit they cannot honour is an error rather than silently ignored.
            if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)):
                raise TypeError(f"max_episode_steps: expected a positive int, got {type(steps).__name__}")
            if steps < 1:
                raise ValueError(f"max_episode_steps: must be a positive int (this env always truncates), got {steps}")
            return int(steps)
        frame = frame.f_back
    return None


def as_action(action: Any, name: str = "action") -> np.ndarray:
    """A numeric array from what a caller passes as actions (lists too); the core checks shape,
    dtype and finiteness. Anything that is not numbers is a TypeError naming `name`."""
    if type(action) is np.ndarray:
        return action
    if isinstance(action, (str, bytes, dict)):
        raise TypeError(f"{name}: expected an array of numbers, got {type(action).__name__}")
    try:
        return np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected an array of numbers, got {type(action).__name__}") from None


def check_render_mode(render_mode: Any, allowed: list[str]) -> None:
    """`render_mode`: None or one of `allowed` (a str: anything else is a TypeError)."""
    if render_mode is None:
        return
    if not isinstance(render_mode, str):
        raise TypeError(f"render_mode: expected None or a str in {allowed}, got {type(render_mode).__name__}")
    if render_mode not in allowed:
        raise ValueError(f"render_mode: expected None or one of {allowed}, got {render_mode!r}")


def reset_options(options: Any, known: tuple[str, ...]) -> dict[str, Any]:
    """`options` as a dict with only the keys this env understands."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise TypeError(f"options: expected a dict or None, got {type(options).__name__}")
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise ValueError(f"options: unknown keys {unknown}; known: {list(known)}")
    return options


class CoreEnvLifecycle:
    """Mixin of `QuadrocopterEnv` and `QuadrocopterVectorEnv` (both hold `_batch`, `config`,
    `render_mode` and a pygame `_view` made by `_make_view`)."""

    _closed: bool = False
    _view: Any = None

    def _check_open(self) -> None:
        if self._closed:
            raise ClosedEnvironmentError(f"{type(self).__name__}: the environment is closed; make a new one")

    def _mark_closed(self) -> None:
        if self._view is not None:
            self._view.close()
            self._view = None
        self._closed = True

    def _make_view(self) -> Any:  # pragma: no cover - overridden
        raise NotImplementedError

    def __getstate__(self) -> dict[str, Any]:
        self._check_open()
        state = self.__dict__.copy()
        state["_view"] = None  # a window or pygame surface does not pickle; rebuilt on load
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        if self.render_mode is not None:
            self._view = self._make_view()

    def __copy__(self) -> Any:
        # A shallow copy would share the simulator; an env copy is always a full one.
        return pickle.loads(pickle.dumps(self))

    def __deepcopy__(self, memo: dict[int, Any]) -> Any:
        return copy.copy(self)
