"""What the single and the vector env share beyond the core: seeds checked before anything
changes, use after `close()` refused, and copies and pickles that carry the simulator's full
state and the render trail (so a copy continues bit-identically and independently, and draws
what the original would)."""

from __future__ import annotations

import copy
import pickle
import sys
from typing import Any

import numpy as np
from gymnasium.envs import registration
from gymnasium.error import ClosedEnvironmentError, ResetNeeded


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


def _make_frame(depth: int = 2) -> Any:
    """The frame of the `gymnasium.make` call that is constructing this env, or None (found by
    `make`'s code object, within a few frames: make -> env_creator -> __init__, a subclass or two)."""
    frame = sys._getframe(depth)
    for _ in range(8):
        if frame is None:
            return None
        if frame.f_code is registration.make.__code__:
            return frame
        frame = frame.f_back
    return None


def make_call() -> tuple[bool, int | None]:
    """Whether a `gymnasium.make` call is constructing this env, and its `max_episode_steps`.

    `make` keeps that argument for the `TimeLimit` it wraps around the env, so the env (which
    truncates itself after `episode_seconds`) would cut the episode first; reading it from the
    `make` frame lets it win, as a user of `gym.make` expects. Only `make`'s own frame is read,
    and only that documented argument (and the spec it makes the env from)."""
    frame = _make_frame(2)
    if frame is None:
        return False, None
    steps = frame.f_locals.get("max_episode_steps")
    if steps is None:  # gym.make(spec): the spec's own limit
        steps = getattr(frame.f_locals.get("env_spec"), "max_episode_steps", None)
    if steps is None:
        return True, None
    # gymnasium reads -1 as "no TimeLimit"; these envs always truncate themselves, so a
    # limit they cannot honour is an error rather than silently ignored.
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)):
        raise TypeError(f"max_episode_steps: expected a positive int, got {type(steps).__name__}")
    if steps < 1:
        raise ValueError(f"max_episode_steps: must be a positive int (this env always truncates), got {steps}")
    return True, int(steps)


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


class RenderModes(list):
    """The envs' `metadata["render_modes"]`: a list of str whose `in` refuses what is not a str.

    `gymnasium.make` tests `render_mode not in metadata["render_modes"]` before it builds the env
    and then calls str methods on a mode it does not know, so `render_mode=5` would end in an
    AttributeError inside gymnasium; here it is the TypeError naming `render_mode` that the env
    itself raises. For a str it is the plain list (so "rgb_array_list" still gets gymnasium's
    RenderCollection)."""

    def __contains__(self, mode: object) -> bool:
        if mode is not None and not isinstance(mode, str):
            check_render_mode(mode, self)
        return super().__contains__(mode)


def check_render_mode(render_mode: Any, allowed: list[str]) -> None:
    """`render_mode`: None or one of `allowed` (a str: anything else is a TypeError)."""
    if render_mode is None:
        return
    if not isinstance(render_mode, str):
        raise TypeError(f"render_mode: expected None or a str in {list(allowed)}, got {type(render_mode).__name__} {render_mode!r}")
    if render_mode not in list(allowed):
        raise ValueError(f"render_mode: expected None or one of {list(allowed)}, got {render_mode!r}")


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
    `render_mode` and a pygame `_view` made by `_make_view`).

    Copies: `copy.copy`, `copy.deepcopy` and a pickle round trip are all full, independent
    copies (the simulator's state, its random streams and the render trail); a shallow copy that
    shared the simulator would advance the original when stepped."""

    _closed: bool = False
    _view: Any = None
    #: Made by `gymnasium.make`: step and render before the first reset raise ResetNeeded, as
    #: gymnasium's OrderEnforcing does (the env does it itself so that `gym.make` returns the
    #: env, whose copies are full ones, rather than a wrapper that a shallow copy would share).
    _order_enforced: bool = False
    _has_reset: bool = False

    def _check_open(self) -> None:
        if self._closed:
            raise ClosedEnvironmentError(f"{type(self).__name__}: the environment is closed; make a new one")

    def _check_reset(self, what: str) -> None:
        if self._order_enforced and not self._has_reset:
            raise ResetNeeded(f"Cannot call env.{what}() before calling env.reset()")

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
        # A window or pygame surface does not pickle: the view is rebuilt on load, with the trail.
        view = state.pop("_view", None)
        state["_view"] = None
        if view is not None:
            state["_trails"] = copy.deepcopy(view.trails)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state = dict(state)
        trails = state.pop("_trails", None)
        self.__dict__.update(state)
        if self.render_mode is not None:
            self._view = self._make_view()
            if trails is not None:
                self._view.restore_trails(trails)

    def __copy__(self) -> Any:
        # A shallow copy would share the simulator; an env copy is always a full one.
        return pickle.loads(pickle.dumps(self))

    def __deepcopy__(self, memo: dict[int, Any]) -> Any:
        return copy.copy(self)
