"""The native vector environment: one Rust batch, no Python loop over envs."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .._core import BatchEnv
from ._config import action_space, build_config, observation_space
from .quadrocopter import _core_seed

_MODES = {
    AutoresetMode.NEXT_STEP: "next_step",
    AutoresetMode.SAME_STEP: "same_step",
    AutoresetMode.DISABLED: "disabled",
}


def _autoreset_mode(value: str | AutoresetMode) -> AutoresetMode:
    """An `AutoresetMode`, also from its value ('NextStep') or name ('next_step')."""
    if isinstance(value, AutoresetMode):
        return value
    for mode in AutoresetMode:
        if value in (mode.value, mode.name, mode.name.lower()):
            return mode
    raise ValueError(f"autoreset_mode: expected one of {[m.name.lower() for m in AutoresetMode]}, got {value!r}")


class QuadrocopterVectorEnv(VectorEnv):
    """`num_envs` copies of `QuadrocopterEnv` (same keyword arguments) in one Rust batch.

    Stepped in parallel with rayon with the GIL released; results are bit-identical for any
    thread count (`num_threads`, default rayon's global pool) and batch size. Follows
    gymnasium 1.x autoreset (`autoreset_mode`: NEXT_STEP (default), SAME_STEP or DISABLED;
    with DISABLED reset finished envs with `reset(options={"reset_mask": mask})`).

    Infos (numpy arrays with `_key` masks, as gymnasium's vector envs):
    `termination` (int8 reason code, names in `propfail.REASONS`) where terminated; with
    SAME_STEP instead `final_obs` (object array) and `final_info` (holding `termination`).

    Rendering (`render_mode` as the single env's, `render_size` likewise): `render()` returns a
    tuple of frames of the first `render_envs` envs (default 1) for `rgb_array`, as gymnasium's
    `SyncVectorEnv`; `human` shows them side by side in one window and returns None.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        *,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        num_threads: int | None = None,
        render_mode: str | None = None,
        render_envs: int = 1,
        render_size: Any = 480,
        **kwargs: Any,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: expected None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        if not isinstance(render_envs, (int, np.integer)) or render_envs < 1:
            raise ValueError(f"render_envs: must be an integer >= 1, got {render_envs!r}")
        if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs: must be an integer >= 1, got {num_envs!r}")
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.config = build_config(**kwargs)
        self.num_envs = int(num_envs)
        self._batch = BatchEnv(self.config, self.num_envs, 0, num_threads)
        self._seeded = False
        self._mode = _MODES[self.autoreset_mode]
        self.single_observation_space = observation_space(self.config)
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode, "render_fps": self.config.control_hz}
        self.render_mode = render_mode
        self._view: Any = None
        if render_mode is not None:
            from ..render import VectorView  # pygame only when rendering

            n = min(int(render_envs), self.num_envs)
            self._view = VectorView(self._batch, self.config, render_mode, n, size=render_size, fps=self.config.control_hz)

    @property
    def batch(self) -> BatchEnv:
        """The underlying core batch (states, setpoint changes)."""
        return self._batch

    def reset(self, *, seed: int | Sequence[int] | None = None, options: dict[str, Any] | None = None):
        mask = None
        if options is not None and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], dtype=bool)
            if mask.shape != (self.num_envs,):
                raise ValueError(f"options['reset_mask']: expected shape ({self.num_envs},), got {mask.shape}")
        if seed is None or isinstance(seed, (int, np.integer)):
            super().reset(seed=None if seed is None else int(seed))
            obs = self._batch.reset(_core_seed(self, seed, self._seeded), mask)
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: expected an int or {self.num_envs} ints, got {len(seeds)}")
            super().reset(seed=None if seeds[0] is None else int(seeds[0]))
            for i, s in enumerate(seeds):
                if mask is not None and not mask[i]:
                    continue
                one = np.zeros(self.num_envs, dtype=bool)
                one[i] = True
                # The core seeds env i with base + i; choose base so env i gets s.
                base = None if s is None else (int(s) - i) % 2**64
                self._batch.reset(base, one)
            obs = self._batch.observe()
        self._seeded = True
        if self._view is not None:
            self._view.on_reset(mask)
        return obs, {}

    def step(self, actions: Any):
        if type(actions) is not np.ndarray:
            actions = np.asarray(actions, dtype=np.float64)
        obs, reward, terminated, truncated, reason, reset, final_obs = self._batch.step(actions, self._mode)
        infos: dict[str, Any] = {}
        # With SAME_STEP a terminated env is already reset: its reason goes into final_info only,
        # as in gymnasium's SyncVectorEnv.
        if terminated.any() and final_obs is None:
            infos["termination"] = reason.astype(np.int8)
            infos["_termination"] = terminated
        if final_obs is not None and reset.any():
            fo = np.full(self.num_envs, None, dtype=object)
            idx = np.flatnonzero(reset)
            fo[idx] = list(final_obs[idx])
            infos["final_obs"] = fo
            infos["_final_obs"] = reset
            final_info: dict[str, Any] = {}
            if terminated.any():
                final_info = {"termination": reason.astype(np.int8), "_termination": terminated}
            infos["final_info"] = final_info
            infos["_final_info"] = reset
        if self._view is not None:
            self._view.on_step(reset)
        return obs, reward, terminated, truncated, infos

    def render(self) -> Any:
        """A tuple of the first `render_envs` envs' frames (`rgb_array`); None for `human`."""
        if self._view is None:
            return None
        return self._view.render()

    def close_extras(self, **kwargs: Any) -> None:
        if self._view is not None:
            self._view.close()
