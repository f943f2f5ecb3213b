"""What a frame is drawn from, without pygame: the snapshot of an env, the trail, the size
check, and pygame's import with the `render` extra's hint."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .._layout import OBS, STATE

__all__ = ["TRAIL_SECONDS", "MIN_SIZE", "MAX_SIZE", "Snapshot", "Trail", "import_pygame", "parse_size", "setpoints", "snapshots"]

#: Seconds of trail kept (positions are recorded every control step).
TRAIL_SECONDS = 3.0

_EXTRA_HINT = "rendering needs pygame-ce: pip install 'propfail[render]' (or pip install pygame-ce)"


def import_pygame() -> Any:
    """pygame, quietly, with a clear error naming the `render` extra if it is missing."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError(_EXTRA_HINT) from exc
    return pygame


#: The smallest and largest width and height of a frame (pixels).
MIN_SIZE, MAX_SIZE = 16, 4096


def _shown(x: Any) -> str:
    """`repr(x)`, cut short (an error message quotes what it was given, not a novel)."""
    r = repr(x)
    return r if len(r) <= 60 else r[:57] + "..."


def _side(v: Any, size: Any) -> int:
    """One side of `render_size`: an int (Python or numpy; not a bool) in [MIN_SIZE, MAX_SIZE]."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer, float, np.floating)):
        raise TypeError(f"render_size: expected an int or a (width, height) pair of ints in [{MIN_SIZE}, {MAX_SIZE}], "
                        f"got {type(v).__name__} in {_shown(size)}")
    if not isinstance(v, (int, np.integer)):  # a float, integral or not, finite or not: not coerced
        raise ValueError(f"render_size: width and height must be ints in [{MIN_SIZE}, {MAX_SIZE}], got {_shown(v)} in {_shown(size)}")
    n = int(v)
    if not MIN_SIZE <= n <= MAX_SIZE:
        raise ValueError(f"render_size: width and height must be in [{MIN_SIZE}, {MAX_SIZE}], got {_shown(n)} in {_shown(size)}")
    return n


def parse_size(size: Any) -> tuple[int, int]:
    """(width, height) from an int or a pair (tuple, list or 1-d array) of ints, each in
    [MIN_SIZE, MAX_SIZE]. Nothing is coerced: a str, a bool or a float is an error naming
    `render_size` (TypeError for what is not a number, ValueError for a float or a value out of
    range)."""
    if isinstance(size, (tuple, list)) or (isinstance(size, np.ndarray) and size.ndim == 1):
        if len(size) != 2:
            raise ValueError(f"render_size: expected an int or a (width, height) pair, got {len(size)} values: {_shown(size)}")
        return _side(size[0], size), _side(size[1], size)
    if isinstance(size, (bool, np.bool_)) or not isinstance(size, (int, np.integer, float, np.floating)):
        raise TypeError(f"render_size: expected an int or a (width, height) pair of ints in [{MIN_SIZE}, {MAX_SIZE}], "
                        f"got {type(size).__name__} {_shown(size)}")
    w = _side(size, size)
    return w, w


@dataclass
class Snapshot:
    """What one frame shows of one env (SI units, inertial frame z up)."""

    pos: np.ndarray  # (3,) m
    quat: np.ndarray  # (4,) w, x, y, z body-to-inertial
    rates: np.ndarray  # (3,) body rates p, q, r, rad/s
    thrust: np.ndarray  # (4,) N
    lost: np.ndarray  # (4,) bool
    time: float  # s
    setpoint: np.ndarray  # (3,) m


def setpoints(batch: Any) -> np.ndarray:
    """(N, 3) the true setpoint of every env of a core `BatchEnv` (m). Not from the observation:
    its position error is measured (noise, drift, delay) and cannot give it."""
    return np.asarray(batch.setpoints(), dtype=np.float64).reshape(-1, 3)


def snapshots(batch: Any, indices: Sequence[int]) -> list[Snapshot]:
    """Snapshots of envs `indices` of a core `BatchEnv`: the state rows for position, attitude
    and rates, the slots' true setpoints, the observation for thrust and the lost mask."""
    states = batch.states()
    obs = batch.observe()
    times = batch.time()
    targets = setpoints(batch)
    out = []
    for i in indices:
        s, o = states[i], obs[i]
        out.append(
            Snapshot(
                pos=np.array(s[STATE["pos"]]),
                quat=np.array(s[STATE["quat"]]),
                rates=np.array(s[STATE["rates"]]),
                thrust=np.asarray(o[OBS["thrust"]], dtype=np.float64),
                lost=np.asarray(o[OBS["lost"]]) > 0.5,
                time=float(times[i]),
                setpoint=targets[i].copy(),
            )
        )
    return out


class Trail:
    """The last `capacity` positions, in a ring buffer."""

    def __init__(self, capacity: int):
        self._buf = np.zeros((max(2, int(capacity)), 3))
        self._n = 0
        self._head = 0

    @property
    def capacity(self) -> int:
        return len(self._buf)

    def clear(self) -> None:
        self._n = 0
        self._head = 0

    def append(self, pos: np.ndarray) -> None:
        self._buf[self._head] = pos
        self._head = (self._head + 1) % len(self._buf)
        self._n = min(self._n + 1, len(self._buf))

    def points(self) -> np.ndarray:
        """(n, 3), oldest first."""
        if self._n < len(self._buf):
            return self._buf[: self._n]
        return np.concatenate([self._buf[self._head :], self._buf[: self._head]])
