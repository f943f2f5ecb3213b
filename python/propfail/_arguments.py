"""Strict argument checks shared by every Python layer (analysis, envs, policies, training): a
wrong type is a TypeError naming the argument, a wrong value a ValueError naming it, before
anything is built. One place, so every layer takes numbers by the same rule. Limits that belong
to the core (the largest controller rate, the vehicle's ranges, the lost sets the LQR supports)
stay there: these checks only make sure its errors are the right kind."""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from ._core import Vehicle

__all__ = ["real_number", "flag", "rate_hz", "vehicle", "lost_set"]


def real_number(name: str, x: Any) -> float:
    """A real number (int, float or numpy scalar; not bool, str, complex, None) as float."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (numbers.Real, np.integer, np.floating)):
        raise TypeError(f"{name}: expected a real number, got {type(x).__name__} {x!r}")
    try:
        return float(x)
    except OverflowError:  # an int beyond float range
        raise ValueError(f"{name}: must be finite, got an int of {int(x).bit_length()} bits") from None


def flag(name: str, x: Any) -> bool:
    """A bool (Python or numpy); numbers and strings are not taken for truth values."""
    if not isinstance(x, (bool, np.bool_)):
        raise TypeError(f"{name}: expected a bool, got {type(x).__name__}")
    return bool(x)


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
