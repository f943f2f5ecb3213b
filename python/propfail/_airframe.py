"""Airframe files: a vehicle described in YAML, SI units and a source for every value
(docs/airframe.md), read into a `propfail.Vehicle`. `propfail.Vehicle.from_file(path)` and every
env's `vehicle="path.yml"` come here; the presets are package data (`AIRFRAMES`).

The core models four rotors 90 degrees apart at one radius, with alternating spin, in the frame
whose x axis points at one of them (the paper's "+" layout). A file gives the rotors where they
are (an "x" layout too); the reader turns the frame onto them and numbers them so that the core's
propeller 1 is one whose reaction torque on the body is about +z. Where that turn makes the
inertia non-diagonal (I_xx != I_yy in an "x" frame), the product of inertia it leaves is dropped
when within 1 % of the smaller moment, and refused otherwise.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ._core import Vehicle

__all__ = ["AIRFRAMES", "AirframeError", "Airframe", "read_airframe", "load_vehicle", "airframe_path", "FORMAT"]

FORMAT = 1
#: The preset airframe files (package data): name -> path.
AIRFRAMES: dict[str, Path] = {p.stem: p for p in sorted((Path(__file__).parent / "airframes").glob("*.yml"))}
#: The largest file read.
MAX_BYTES = 1 << 20

#: key -> (accepted unit spellings, required, what). Values are {value, unit, source} maps.
FIELDS: dict[str, tuple[tuple[str, ...], bool, str]] = {
    "mass": (("kg",), True, "total mass"),
    "inertia": (("kg m^2", "kg*m^2", "kg m2"), True, "total principal moments (I_xx, I_yy, I_zz) of body and propellers"),
    "thrust_coefficient": (("N s^2/rad^2", "N/(rad/s)^2"), True, "kappa_f in f = kappa_f omega^2"),
    "torque_coefficient": (("N m s^2/rad^2", "N m/(rad/s)^2"), False, "k_m in tau = k_m omega^2 (or kappa_tau)"),
    "kappa_tau": (("m",), False, "reaction torque per thrust, k_m / kappa_f (or torque_coefficient)"),
    "thrust_max": (("N",), False, "largest thrust of one rotor (or rotor_speed_max)"),
    "rotor_speed_max": (("rad/s",), False, "largest rotor speed (or thrust_max)"),
    "thrust_min": (("N",), False, "smallest thrust of a running rotor (default 0)"),
    "motor_time_constant": (("s",), True, "first-order motor time constant (0: ideal)"),
    "propeller_inertia": (("kg m^2", "kg*m^2", "kg m2"), False, "one propeller's (I_xx, I_zz) (default 0, 0)"),
    "yaw_drag": (("N m s/rad",), False, "gamma in tau_z = -gamma r (default 0)"),
    "gravity": (("m/s^2",), False, "gravitational acceleration (default 9.81)"),
}
TOP = {"format", "name", "source", "rotors", *FIELDS}
ROTOR_KEYS = {"positions", "spin", "unit", "source"}


class AirframeError(ValueError):
    """A malformed airframe file; the message names the file and the field."""


@dataclass(frozen=True)
class Airframe:
    """A read airframe: its name, the vehicle, and what the reader did to fit the core's model."""

    name: str
    path: Path | None
    vehicle: Vehicle
    #: The frame's turn (rad) from the file's x axis to the core's propeller 1.
    frame_turn: float
    #: The file's rotor (1-based) at each of the core's propellers 1..4.
    rotor_order: tuple[int, ...]
    #: The product of inertia the turn left and the reader dropped (kg m^2).
    dropped_product: float
    sources: dict[str, str]

    @property
    def thrust_to_weight(self) -> float:
        v = self.vehicle
        return 4.0 * v.f_max / (v.mass * v.gravity)


def airframe_path(name_or_path: str | os.PathLike) -> Path:
    """A preset's file (`AIRFRAMES`), or the path itself."""
    if isinstance(name_or_path, str) and name_or_path in AIRFRAMES:
        return AIRFRAMES[name_or_path]
    return Path(name_or_path)


def _bad(where: str, field: str, why: str) -> AirframeError:
    return AirframeError(f"{where}: {field}: {why}")


def _number(where: str, field: str, x: Any) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise _bad(where, field, f"expected a number, got {type(x).__name__} {x!r}"[:200])
    if not math.isfinite(float(x)):
        raise _bad(where, field, f"must be finite, got {x!r}")
    return float(x)


def _quantity(where: str, doc: dict[str, Any], key: str, size: int | None = None) -> float | list[float] | None:
    units, required, what = FIELDS[key]
    if key not in doc:
        if required:
            raise _bad(where, key, f"missing ({what}; {{value: ..., unit: {units[0]}, source: ...}})")
        return None
    q = doc[key]
    if not isinstance(q, dict):
        raise _bad(where, key, f"expected {{value: ..., unit: {units[0]}, source: ...}}, got {type(q).__name__}")
    unknown = sorted(set(q) - {"value", "unit", "source"}, key=str)
    if unknown:
        raise _bad(where, key, f"unknown keys {unknown}; known: value, unit, source")
    for k in ("value", "unit", "source"):
        if k not in q:
            raise _bad(where, key, f"missing '{k}'")
    if not isinstance(q["source"], str) or not q["source"].strip():
        raise _bad(where, f"{key}.source", "expected where the value comes from (a non-empty text)")
    if q["unit"] not in units:
        raise _bad(where, f"{key}.unit", f"expected {' or '.join(repr(u) for u in units)} (SI), got {q['unit']!r}")
    v = q["value"]
    if size is None:
        return _number(where, key, v)
    if not isinstance(v, (list, tuple)) or len(v) != size:
        raise _bad(where, key, f"expected {size} numbers, got {v!r}"[:200])
    return [_number(where, f"{key}[{i}]", x) for i, x in enumerate(v)]


def _rotors(where: str, doc: dict[str, Any]) -> tuple[float, float, tuple[int, ...], list[int]]:
    """(arm length, frame turn, file rotor at each core propeller, spins) from `rotors`."""
    r = doc.get("rotors")
    if not isinstance(r, dict):
        raise _bad(where, "rotors", "missing ({positions: [[x, y] x 4], spin: [+-1 x 4], unit: m, source: ...})")
    unknown = sorted(set(r) - ROTOR_KEYS, key=str)
    if unknown:
        raise _bad(where, "rotors", f"unknown keys {unknown}; known: {sorted(ROTOR_KEYS)}")
    if r.get("unit") != "m":
        raise _bad(where, "rotors.unit", f"expected 'm', got {r.get('unit')!r}")
    if not isinstance(r.get("source"), str) or not r["source"].strip():
        raise _bad(where, "rotors.source", "expected where the positions come from (a non-empty text)")
    pos = r.get("positions")
    if not isinstance(pos, (list, tuple)) or len(pos) != 4 or not all(isinstance(p, (list, tuple)) and len(p) in (2, 3) for p in pos):
        raise _bad(where, "rotors.positions", "expected four [x, y] (or [x, y, z]) positions, m")
    xy = np.array([[_number(where, f"rotors.positions[{i}]", c) for c in p[:2]] for i, p in enumerate(pos)])
    spin = r.get("spin")
    if not isinstance(spin, (list, tuple)) or len(spin) != 4 or any(s not in (1, -1) or isinstance(s, bool) for s in spin):
        raise _bad(where, "rotors.spin", f"expected four of +1 / -1 (the sign of each rotor's reaction torque on the body about +z), got {spin!r}"[:200])
    radius = np.hypot(xy[:, 0], xy[:, 1])
    arm = float(radius.mean())
    if not (arm > 0) or np.abs(radius - arm).max() > 1e-3 * arm:
        raise _bad(where, "rotors.positions", f"the core models four rotors at one radius; radii {np.round(radius, 5).tolist()} m")
    angles = np.arctan2(xy[:, 1], xy[:, 0])
    order = np.argsort(np.mod(angles - angles[0], 2 * math.pi))  # counter-clockwise from the first rotor
    gaps = np.diff(np.concatenate([np.mod(angles[order] - angles[0], 2 * math.pi), [2 * math.pi]]))
    if np.abs(gaps - math.pi / 2).max() > 1e-3:
        raise _bad(where, "rotors.positions", f"the core models rotors 90 degrees apart; gaps {np.round(np.degrees(gaps), 2).tolist()} deg")
    spins = [int(spin[k]) for k in order]
    if any(spins[k] == spins[(k + 1) % 4] for k in range(4)):
        raise _bad(where, "rotors.spin", "neighbouring rotors must spin opposite ways (the core's layout); got "
                   f"{spins} counter-clockwise from rotor {order[0] + 1}")
    # the core's propeller 1 reacts with +z on the body (its 1 and 3 spin with negative speed)
    start = 0 if spins[0] == 1 else 1
    ring = [int(order[(start + k) % 4]) for k in range(4)]
    turn = float(angles[ring[0]])
    return arm, turn, tuple(k + 1 for k in ring), spins


def read_airframe(path: str | os.PathLike) -> Airframe:
    """The airframe file `path` (or a preset's name), checked; `AirframeError` (a ValueError)
    naming the file and the field otherwise, `FileNotFoundError` for a missing file."""
    path = airframe_path(path)
    where = str(path)
    if path.stat().st_size > MAX_BYTES:
        raise AirframeError(f"{where}: {path.stat().st_size} bytes: not an airframe file (at most {MAX_BYTES})")
    try:
        doc = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise AirframeError(f"{where}: not YAML: {str(e).splitlines()[0]}") from None
    if not isinstance(doc, dict):
        raise AirframeError(f"{where}: expected a mapping of the airframe's fields (docs/airframe.md)")
    unknown = sorted(set(doc) - TOP, key=str)
    if unknown:
        raise _bad(where, str(unknown[0]), f"unknown key; known: {sorted(TOP)}")
    if doc.get("format") != FORMAT:
        raise _bad(where, "format", f"expected {FORMAT}, got {doc.get('format')!r}")
    for key in ("name", "source"):
        if not isinstance(doc.get(key), str) or not doc[key].strip():
            raise _bad(where, key, "expected a non-empty text")
    mass = _quantity(where, doc, "mass")
    inertia = _quantity(where, doc, "inertia", 3)
    kf = _quantity(where, doc, "thrust_coefficient")
    km, kt = _quantity(where, doc, "torque_coefficient"), _quantity(where, doc, "kappa_tau")
    f_max, w_max = _quantity(where, doc, "thrust_max"), _quantity(where, doc, "rotor_speed_max")
    f_min = _quantity(where, doc, "thrust_min")
    sigma = _quantity(where, doc, "motor_time_constant")
    jp = _quantity(where, doc, "propeller_inertia", 2)
    gamma, gravity = _quantity(where, doc, "yaw_drag"), _quantity(where, doc, "gravity")
    if (km is None) == (kt is None):
        raise _bad(where, "torque_coefficient", "give exactly one of torque_coefficient (N m s^2/rad^2) and kappa_tau (m)")
    if (f_max is None) == (w_max is None):
        raise _bad(where, "thrust_max", "give exactly one of thrust_max (N) and rotor_speed_max (rad/s)")
    for name, x in (("mass", mass), ("thrust_coefficient", kf), ("motor_time_constant", sigma)):
        if not x >= (0.0 if name == "motor_time_constant" else 1e-300):  # type: ignore[operator]
            raise _bad(where, name, f"must be {'>= 0' if name == 'motor_time_constant' else '> 0'}, got {x!r}")
    i_xx, i_yy, i_zz = inertia  # type: ignore[misc]
    if min(inertia) <= 0:  # type: ignore[arg-type]
        raise _bad(where, "inertia", f"principal moments must be > 0, got {inertia}")
    for a, b, c, name in ((i_xx, i_yy, i_zz, "I_zz"), (i_yy, i_zz, i_xx, "I_xx"), (i_zz, i_xx, i_yy, "I_yy")):
        if c > a + b:
            raise _bad(where, "inertia", f"{name} = {c:g} exceeds the sum of the other two ({a + b:g}): no rigid body has it "
                       "(triangle inequality)")
    arm, turn, order, _ = _rotors(where, doc)
    # the inertia in the turned frame: I'xx = I_xx c^2 + I_yy s^2, I'xy = (I_yy - I_xx) s c
    c, s = math.cos(turn), math.sin(turn)
    jxx, jyy = i_xx * c * c + i_yy * s * s, i_xx * s * s + i_yy * c * c
    product = (i_yy - i_xx) * s * c
    if abs(product) > 0.01 * min(jxx, jyy):
        raise _bad(where, "inertia", f"turned onto the rotors (by {math.degrees(turn):.1f} deg) it has a product of inertia "
                   f"{product:.3g} kg m^2, over 1 % of I_xx: the core models principal axes through the rotors")
    kappa_tau = kt if kt is not None else km / kf  # type: ignore[operator]
    thrust_max = f_max if f_max is not None else kf * w_max * w_max  # type: ignore[operator]
    g = 9.81 if gravity is None else gravity
    if 4.0 * thrust_max <= mass * g:  # type: ignore[operator]
        raise _bad(where, "thrust_max", f"four rotors at {thrust_max:.4g} N ({4 * thrust_max:.4g} N) cannot carry the weight "
                   f"{mass * g:.4g} N: the healthy vehicle cannot hover")  # type: ignore[operator]
    params = {"mass": mass, "arm_length": arm, "inertia_total": [jxx, jyy, i_zz], "prop_inertia": jp or [0.0, 0.0],
              "kappa_f": kf, "kappa_tau": kappa_tau, "gamma": 0.0 if gamma is None else gamma,
              "f_min": 0.0 if f_min is None else f_min, "f_max": thrust_max, "sigma_mot": sigma, "gravity": g}
    try:
        vehicle = Vehicle(**params)
    except ValueError as e:
        raise AirframeError(f"{where}: {e}") from None
    sources = {k: doc[k]["source"] for k in FIELDS if k in doc}
    sources["rotors"] = doc["rotors"]["source"]
    return Airframe(doc["name"], path, vehicle, turn, order, float(product), sources)


def load_vehicle(path: str | os.PathLike) -> Vehicle:
    """The `Vehicle` of an airframe file (`read_airframe`)."""
    return read_airframe(path).vehicle
