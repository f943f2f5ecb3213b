"""The one policy base: memory per env, batch-size changes and `episode_start`, once.

Every propfail policy flies a whole batch of envs and may remember something per env (the LQR's
outer-loop filter and spin-up state, the time since the failure, a latched hand-over, a
recurrent network's hidden state). `EnvMemory` owns the rules for that memory:

- a new batch size (the first call included) starts every env afresh (`_allocate(n)`);
- `episode_start` (SB3's flags) or `reset(mask)` restarts the flagged envs only (`_restart`);
- all arguments are checked before any memory changes, so a bad call leaves the policy as it was.

`Policy` adds SB3's call shape, `predict(obs, state=None, episode_start=None,
deterministic=True) -> (actions, state)`, and hands the caller's `state` (SB3's recurrent
state) to `_act`, which returns the next one; memoryless networks pass it through.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from .observation import _numbers, as_obs_batch, episode_mask

__all__ = ["EnvMemory", "Policy"]


class EnvMemory:
    """Memory kept per env of a batch; subclasses fill in `_allocate` and `_restart`.

    A part held by another (the LQR under a spin-up law, a hand-over latch) is an `EnvMemory`
    too: the holder starts it in its own `_allocate` (`part.start(n)`) and restarts it in its
    own `_restart` (`part.reset(mask)`).
    """

    #: The one batch size this memory can fly (a search population); None: any.
    fixed_num_envs: int | None = None

    def __init__(self) -> None:
        self._n: int | None = None

    # ---- one caller at a time -------------------------------------------------------------
    # The memory (and the core controllers holding it) is not safe for concurrent calls: a
    # second thread gets a clear error instead of pyo3's "Already borrowed" or torn memory.

    def _busy(self) -> "_Busy":
        lock = self.__dict__.get("_lock")
        if lock is None:
            lock = self.__dict__.setdefault("_lock", threading.RLock())
        return _Busy(lock, type(self).__name__)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state.pop("_lock", None)  # a lock does not pickle; the copy gets its own
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    @property
    def num_envs(self) -> int | None:
        """The batch size the memory is laid out for (None before the first batch)."""
        return self._n

    def _allocate(self, n: int) -> None:
        """Fresh memory for `n` envs, all at the start of an episode."""

    def _restart(self, mask: np.ndarray) -> None:
        """Forgets the memory of the envs in `mask` (bool (n,), at least one True)."""

    def begin(self, n: int, episode_start: Any = None) -> np.ndarray:
        """Lays the memory out for a batch of `n` envs and restarts those flagged in
        `episode_start`; returns which envs start an episode at this step (all of them after a
        change of batch size)."""
        starts = episode_mask(episode_start, n)
        if self.fixed_num_envs is not None and n != self.fixed_num_envs:
            raise ValueError(f"observation: this policy flies {self.fixed_num_envs} envs, got {n}")
        if self._n != n:
            self._allocate(n)
            self._n = n
            return np.ones(n, dtype=bool)
        if starts is None:
            return np.zeros(n, dtype=bool)
        if starts.any():
            self._restart(starts)
        return starts

    def start(self, n: int) -> None:
        """Starts `n` envs afresh (a holder's `_allocate` calls this on its parts)."""
        self.begin(n, np.ones(n, dtype=bool))

    def reset(self, mask: Any = None) -> None:
        """Starts the episodes of all envs (or those in `mask`, bool (n,)) afresh; before the
        first batch there is nothing to forget."""
        with self._busy():
            self._reset(mask)

    def _reset(self, mask: Any) -> None:
        if self._n is None:
            if mask is not None:  # nothing to forget, but a mask that is no mask is still an error
                arr = _numbers("mask", mask)
                if arr.ndim > 1:
                    raise ValueError(f"mask: expected shape (n,), got {arr.shape}")
                if arr.dtype.kind != "b" and not ((arr == 0) | (arr == 1)).all():
                    raise ValueError("mask: expected bool flags (or 0 / 1)")
            return
        m = np.ones(self._n, dtype=bool) if mask is None else episode_mask(mask, self._n, "mask")
        if m.any():
            self._restart(m)


class _Busy:
    """Holds a policy's lock for one call; raises RuntimeError if another thread holds it."""

    __slots__ = ("lock", "name")

    def __init__(self, lock: Any, name: str) -> None:
        self.lock, self.name = lock, name

    def __enter__(self) -> None:
        if not self.lock.acquire(blocking=False):
            raise RuntimeError(f"{self.name}: in use by another thread; one policy cannot predict or reset concurrently "
                               "(give each thread its own policy, e.g. copy.deepcopy(policy))")

    def __exit__(self, *exc: Any) -> None:
        self.lock.release()


class Policy(EnvMemory):
    """A batched policy with SB3's `predict` call shape; subclasses implement `_act`."""

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True):
        """Actions for raw env observations of shape (26,) or (N, 26): returns `(actions,
        state)` with actions (4,) or (N, 4) float32 in [-1, 1]. Pass `episode_start` (bool
        (N,)) at episode starts, as SB3's `evaluate_policy` does, or call `reset()`.

        Everything is checked (the observation, `episode_start`, what `_act` would reject)
        before the memory changes: a call that raises leaves the policy as it was. One thread
        at a time: a concurrent call raises RuntimeError."""
        with self._busy():
            return self._predict(observation, state, episode_start, deterministic)

    def _predict(self, observation: Any, state: Any, episode_start: Any, deterministic: Any):
        obs, single = as_obs_batch(observation)
        mask = episode_mask(episode_start, len(obs))
        if not isinstance(deterministic, (bool, np.bool_)):
            raise TypeError(f"deterministic: expected a bool, got {type(deterministic).__name__} {deterministic!r}")
        self._check_obs(obs)
        starts = self.begin(len(obs), mask)
        actions, state = self._act(obs, state, starts, deterministic)
        return (actions[0] if single else actions), state

    __call__ = predict

    def _check_obs(self, obs: np.ndarray) -> None:
        """Raises (ValueError) for finite (N, 26) observations `_act` would reject; called
        before any memory changes."""

    def _act(self, obs: np.ndarray, state: Any, starts: np.ndarray, deterministic: bool) -> tuple[np.ndarray, Any]:
        """(N, 26) float32 observations -> ((N, 4) float32 actions, next state). The memory of
        the envs in `starts` is already fresh; a recurrent policy zeroes their `state` itself."""
        raise NotImplementedError
