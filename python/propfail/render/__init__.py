"""Rendering of the envs with pygame-ce (the `render` extra), headless for `rgb_array`.

`propfail.render.Scene` draws one frame from a `Snapshot` and a trail; `EnvView` /
`VectorView` are the envs' render hooks; `propfail.cli.animate` writes episodes to GIF/MP4.
Importing this package does not import pygame; making a view or scene does.

What a frame shows (camera: perspective, following the vehicle, fixed world-up, looking down
20 degrees): the ground z = 0 as a grid (spacing adapted to the height) under a sky, the
setpoint (a small cross), the trail of the last 3 s, the body, the four arms (arm 1, +x, red),
the propeller discs (1 and 3 blue, 2 and 4 orange, as their sense of rotation; lost ones grey
and crossed out), thrust arrows along body z scaled by thrust / f_max, the spin axis (the
direction of the angular velocity, drawn when |omega| > 0.5 rad/s), and a readout: time,
height, yaw rate r (body z), |omega|, lost propellers (its text scales with the frame, at least
15 px, so it reads at 240 px). `legend=True` (as `propfail animate` draws) adds a key to the
arrows, discs and setpoint at the bottom left, where it fits in a quarter of the height.
"""

from __future__ import annotations

from typing import Any

from .frame import Snapshot, Trail, import_pygame, parse_size, snapshots
from .view import EnvView, VectorView

__all__ = ["EnvView", "VectorView", "Snapshot", "Trail", "Scene", "import_pygame", "parse_size", "snapshots"]


def __getattr__(name: str) -> Any:
    if name == "Scene":
        import_pygame()
        from ._scene import Scene

        return Scene
    raise AttributeError(name)
