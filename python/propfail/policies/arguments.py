"""Checks of the policies' constructor arguments, shared by every policy: strict types
(TypeError naming the argument), then values (ValueError naming it), before anything is built.
Limits that belong to the core (the largest controller rate, the vehicle's ranges, the lost
sets the LQR supports) stay there: these checks only make sure its errors are the right kind."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._arguments import real_number
from .._core import Vehicle

__all__ = ["real_number", "rate_hz", "vehicle", "lost_set"]


def rate_hz(name: str, x: Any) -> float:
    """A rate in Hz: a real number, finite and > 0 (the core checks its largest rate)."""
    hz = real_number(name, x)
    if not (math.isfinite(hz) and hz > 0.0):
        raise ValueError(f"{name}: must be finite and > 0 Hz, got {x!r}")
    if not math.isfinite(1.0 / hz):  # a subnormal rate: its period overflows
        raise ValueError(f"{name}: must be finite and > 0 Hz with a finite period, got {x!r}")
    return hz


def vehicle(x: Any) -> Vehicle:
    if not isinstance(x, Vehicle):
        raise TypeError(f"vehicle: expected a propfail.Vehicle (e.g. propfail.Vehicle.paper()), got {type(x).__name__}")
    return x


def lost_set(x: Any) -> tuple[int, ...]:
    """Lost propellers: an int or a sequence of ints (tuple, list, array); the core checks which
    sets it supports."""
    if isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_)):
        x = (x,)
    elif isinstance(x, np.ndarray):
        if x.dtype.kind not in "iu":
            raise TypeError(f"lost: expected propeller numbers (ints), got an array of {x.dtype}")
        x = tuple(x.reshape(-1).tolist())
    elif not isinstance(x, (tuple, list)):
        raise TypeError(f"lost: expected propeller numbers (an int or a sequence of ints), got {type(x).__name__} {x!r}")
    out = []
    for p in x:
        if isinstance(p, (bool, np.bool_)) or not isinstance(p, (int, np.integer)):
            raise TypeError(f"lost: expected propeller numbers (ints), got {type(p).__name__} {p!r} in {x!r}")
        out.append(int(p))
    if not out:
        raise ValueError("lost: the LQR baseline needs a lost set; (4,), (2, 4), (2, 3, 4) or their symmetric images")
    return tuple(out)
