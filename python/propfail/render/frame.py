"""What a frame is drawn from, without pygame: the snapshot of an env, the trail, the size
check, and pygame's import with the `render` extra's hint."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .._layout import OBS

__all__ = ["TRAIL_SECONDS", "Snapshot", "Trail", "import_pygame", "parse_size", "snapshots"]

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


def parse_size(size: Any) -> tuple[int, int]:
    """(width, height) from an int or a pair; both in [16, 4096]."""
    if isinstance(size, (int, np.integer)) and not isinstance(size, bool):
        w = h = int(size)
    else:
        try:
            w, h = (int(v) for v in size)
        except (TypeError, ValueError):
            raise ValueError(f"render_size: expected an int or (width, height), got {size!r}") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise ValueError(f"render_size: width and height must be in [16, 4096], got {(w, h)}")
    return w, h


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


def snapshots(batch: Any, indices: Sequence[int]) -> list[Snapshot]:
    """Snapshots of envs `indices` of a core `BatchEnv`: the state rows for position, attitude
    and rates, the observation for thrust, lost mask and (position minus setpoint) the setpoint."""
    states = batch.states()
    obs = batch.observe()
    times = batch.time()
    out = []
    for i in indices:
        s, o = states[i], obs[i]
        pos = np.array(s[0:3])
        out.append(
            Snapshot(
                pos=pos,
                quat=np.array(s[6:10]),
                rates=np.array(s[10:13]),
                thrust=np.asarray(o[OBS["thrust"]], dtype=np.float64),
                lost=np.asarray(o[OBS["lost"]]) > 0.5,
                time=float(times[i]),
                setpoint=pos - np.asarray(o[OBS["pos"]], dtype=np.float64),
            )
        )
    return out


class Trail:
    """The last `capacity` positions, in a ring buffer."""

    def __init__(self, capacity: int):
        self._buf = np.zeros((max(2, int(capacity)), 3))
        self._n = 0
        self._head = 0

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
