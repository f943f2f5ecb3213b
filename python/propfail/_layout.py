"""The core's vector layouts as read-only name -> slice maps: `OBS` for the 26 observation
values, `STATE` for the 17 state values of `BatchEnv.states()`. Every layer reads vectors by
these names, never by raw index (`obs[..., OBS["rates"]]`, `x[..., STATE["quat"]]`)."""

from __future__ import annotations

from types import MappingProxyType

from . import _core

__all__ = ["OBS", "STATE", "OBS_DIM", "STATE_DIM"]

#: The observation: `pos` m (relative to the setpoint), `vel` m/s, `rot` body-to-inertial
#: rotation row-major, `rates` rad/s (body), `thrust` N, `lost` mask.
OBS: "MappingProxyType[str, slice]" = MappingProxyType({name: slice(a, b) for name, a, b, _, _ in _core.OBS_LAYOUT})
OBS_DIM: int = _core.OBS_DIM

#: The true state: `pos` m, `vel` m/s (inertial), `quat` (w, x, y, z) body-to-inertial, `rates`
#: rad/s (body), `prop_speeds` rad/s (signed: 1 and 3 spin negative).
STATE: "MappingProxyType[str, slice]" = MappingProxyType(
    {name: slice(a, b) for name, a, b, _, _ in _core.STATE_LAYOUT})
STATE_DIM: int = _core.STATE_DIM
