"""`Vehicle` helpers that are easier in Python: presets, overrides, pickling."""

from __future__ import annotations

from typing import Any, Mapping

from ._core import Vehicle

VEHICLE_FIELDS = (
    "mass", "arm_length", "inertia_total", "prop_inertia", "kappa_f", "kappa_tau", "gamma",
    "f_min", "f_max", "sigma_mot", "gravity",
)

#: Named presets. "paper": the Hummingbird of Section V-A (I_zz^P in kg m^2, erratum 1).
PRESETS: dict[str, dict[str, Any]] = {"paper": {}}


def _vehicle_from_dict(d: Mapping[str, Any]) -> Vehicle:
    return Vehicle(**d)


def _paper(**overrides: Any) -> Vehicle:
    """The paper's Hummingbird (Section V-A); keyword overrides such as ``f_max=7.6``."""
    return Vehicle(**overrides)


def _replace(self: Vehicle, **overrides: Any) -> Vehicle:
    """A copy with some parameters changed (validated)."""
    return Vehicle(**{**self.to_dict(), **overrides})


Vehicle.paper = staticmethod(_paper)  # type: ignore[attr-defined]
Vehicle.replace = _replace  # type: ignore[attr-defined]


def resolve_vehicle(vehicle: Any, f_max: float | None = None) -> Vehicle:
    """A `Vehicle` from a preset name, a parameter dict or a `Vehicle`; `f_max` overrides."""
    if isinstance(vehicle, Vehicle):
        v = vehicle
    elif isinstance(vehicle, str):
        if vehicle not in PRESETS:
            raise ValueError(f"vehicle: unknown preset {vehicle!r}; known: {sorted(PRESETS)}")
        v = Vehicle(**PRESETS[vehicle])
    elif isinstance(vehicle, Mapping):
        unknown = set(vehicle) - set(VEHICLE_FIELDS)
        if unknown:
            raise ValueError(f"vehicle: unknown parameters {sorted(unknown)}; known: {list(VEHICLE_FIELDS)}")
        v = Vehicle(**vehicle)
    else:
        raise TypeError(f"vehicle: expected a preset name, a dict or a Vehicle, got {type(vehicle).__name__}")
    if f_max is not None:
        v = v.replace(f_max=float(f_max))
    return v
