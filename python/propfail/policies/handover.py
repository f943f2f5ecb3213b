"""The latched hand-over to the paper's LQR: once an env has been inside the LQR's basin for a
number of consecutive steps, the LQR flies it for the rest of the episode. Used by the residual
policies (`ResidualLqr`) and by the three-lost spin-up (`propfail.policies.spinup.law.SpinUpPolicy`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .base import EnvMemory

__all__ = ["LatchedHandover", "ArrestPoint", "FALL_VZ", "ARREST_VZ"]


class LatchedHandover(EnvMemory):
    """Per env: the count of consecutive steps inside the basin, and whether it has latched."""

    def _allocate(self, n: int) -> None:
        self._count = np.zeros(n, dtype=np.int64)
        self._latched = np.zeros(n, dtype=bool)

    def _restart(self, mask: np.ndarray) -> None:
        self._count[mask] = 0
        self._latched[mask] = False

    @property
    def latched(self) -> np.ndarray:
        """Which envs have been handed over (a copy; empty before the first batch)."""
        return self._latched.copy() if self.num_envs is not None else np.zeros(0, dtype=bool)

    def update(self, inside: np.ndarray, hold_steps: Any) -> np.ndarray:
        """One step: `inside` (bool (n,)) says which envs are in the basin now; an env latches
        once inside for `hold_steps` (scalar or (n,)) steps in a row. Returns the latch (n,)
        itself, to read at once (`latched` gives a copy)."""
        inside = np.asarray(inside, dtype=bool)
        if self.num_envs != inside.shape[0]:
            raise ValueError(f"inside: expected {self.num_envs} flags (the holder starts the latch), got {inside.shape[0]}")
        self._count = np.where(inside & ~self._latched, self._count + 1, 0)
        self._latched |= self._count >= hold_steps
        return self._latched

    def force(self, mask: np.ndarray) -> np.ndarray:
        """Latches the envs of `mask` (bool (n,)) now, whatever their count; returns the latch."""
        self._latched |= np.asarray(mask, dtype=bool)
        return self._latched


#: The arrest rule of `ArrestPoint`: a fall is a vertical velocity below FALL_VZ (m/s); it is
#: arrested at the first step after a fall with the vertical velocity above ARREST_VZ (m/s).
FALL_VZ = -5.0
ARREST_VZ = -2.0


class ArrestPoint(EnvMemory):
    """Per env, where a fall was arrested: the position at the first step with v_z > ARREST_VZ
    after a step with v_z < FALL_VZ (m/s; observed values, so that a controller holding this
    point and a network's feature map reading it agree on the same flight). One rule for the
    spin-up's hold (`SpinUpPolicy(hold="arrest")`) and `HistoryFeatures(arrest_point=True)`."""

    def _allocate(self, n: int) -> None:
        self._fell = np.zeros(n, dtype=bool)
        self._arrested = np.zeros(n, dtype=bool)
        self._point = np.zeros((n, 3))

    def _restart(self, mask: np.ndarray) -> None:
        self._fell[mask] = False
        self._arrested[mask] = False
        self._point[mask] = 0.0

    def update(self, pos: np.ndarray, v_z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One step of observed positions (n, 3) and vertical velocities (n,): (arrested (n,),
        the arrest point (n, 3), zeros where none yet), both views to read at once."""
        if self.num_envs != len(v_z):
            raise ValueError(f"v_z: expected {self.num_envs} values (the holder starts the memory), got {len(v_z)}")
        now = self._fell & ~self._arrested & (v_z > ARREST_VZ)
        self._point = np.where(now[:, None], pos, self._point)
        self._arrested |= now
        self._fell |= v_z < FALL_VZ
        return self._arrested, self._point
