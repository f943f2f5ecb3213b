"""`Vehicle` lives in the core (`propfail._core.Vehicle`: presets, overrides, validation,
pickling); this module keeps the import path and the helper older pickles name."""

from __future__ import annotations

from typing import Any, Mapping

from ._core import Vehicle

__all__ = ["Vehicle"]


def _vehicle_from_dict(d: Mapping[str, Any]) -> Vehicle:
    # Pickles written before the core rebuilt vehicles itself point here.
    return Vehicle(**d)
