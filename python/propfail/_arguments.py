"""Strict argument checks shared by every Python layer (analysis, policies, training): a wrong
type is a TypeError naming the argument, a wrong value a ValueError naming it. One place, so the
analysis functions and the policies take numbers by the same rule."""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np

__all__ = ["real_number", "flag"]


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
