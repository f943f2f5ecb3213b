"""The latched hand-over to the paper's LQR: once an env has been inside the LQR's basin for a
number of consecutive steps, the LQR flies it for the rest of the episode. Used by the residual
policies (`ResidualLqr`) and by the three-lost spin-up (`propfail.spinup.SpinUpPolicy`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .base import EnvMemory

__all__ = ["LatchedHandover"]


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
