"""The native vector environment: one Rust batch, no Python loop over envs."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .._core import BatchEnv
from ._config import action_space, build_config, observation_space
from ._lifecycle import CoreEnvLifecycle, RenderModes, as_action, check_render_mode, core_seed, reset_options, seed_value
from ..render import VectorView  # (pygame only when a view is made)
from ..render.frame import parse_size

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


class QuadrocopterVectorEnv(CoreEnvLifecycle, VectorEnv):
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
    `SyncVectorEnv`; `human` shows them side by side in one window and returns None. After
    `close()` it raises `gymnasium.error.ClosedEnvironmentError`.

    Copies: `copy.copy`, like `copy.deepcopy` and pickling, is a full, independent copy (every
    env's state and random stream, the autoreset state and the render trails), as a gymnasium
    user copying an env to branch a rollout expects; nothing is shared with the original.
    """

    metadata = {"render_modes": RenderModes(["rgb_array", "human"]), "autoreset_mode": AutoresetMode.NEXT_STEP}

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
        check_render_mode(render_mode, self.metadata["render_modes"])
        parse_size(render_size)
        if isinstance(render_envs, bool) or not isinstance(render_envs, (int, np.integer)):
            raise TypeError(f"render_envs: expected an integer >= 1, got {type(render_envs).__name__}")
        if render_envs < 1:
            raise ValueError(f"render_envs: must be an integer >= 1, got {render_envs!r}")
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.config = build_config(**kwargs)
        # The core checks num_envs (an integer in 1..MAX) and num_threads before allocating.
        self._batch = BatchEnv(self.config, num_envs, 0, num_threads)
        self.num_envs = self._batch.num_envs
        self._seeded = False
        self._mode = _MODES[self.autoreset_mode]
        self.single_observation_space = observation_space(self.config)
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode, "render_fps": self.config.control_hz}
        self._intact: dict[str, Any] | None = None
        if not self.config.can_fail:
            eff, times = self._batch.truth()
            every = np.ones(self.num_envs, dtype=bool)
            for a in (eff, times, every):
                a.setflags(write=False)
            self._intact = {"effectiveness": eff, "_effectiveness": every, "failure_time": times, "_failure_time": every}
        self.render_mode = render_mode
        self._render_envs = min(int(render_envs), self.num_envs)
        self._render_size = render_size
        self._view: Any = self._make_view() if render_mode is not None else None

    def _make_view(self) -> Any:
        return VectorView(
            self._batch, self.config, self.render_mode, self._render_envs, size=self._render_size, fps=self.config.control_hz
        )

    @property
    def batch(self) -> BatchEnv:
        """The underlying core batch (states, setpoint changes)."""
        return self._batch

    def reset(self, *, seed: int | Sequence[int] | None = None, options: dict[str, Any] | None = None):
        """`seed`: an int (env i gets seed + i), a sequence of `num_envs` ints or Nones (env i gets
        seed[i]; None continues its stream), or None. Everything is checked before any env or
        generator changes."""
        self._check_open()
        opts = reset_options(options, ("reset_mask",))
        mask = None
        if "reset_mask" in opts:
            mask = np.asarray(opts["reset_mask"])
            if mask.dtype != np.bool_ and mask.dtype.kind not in "biuf":
                raise TypeError(f"options['reset_mask']: expected a bool array of shape ({self.num_envs},), got dtype {mask.dtype}")
            if mask.dtype != np.bool_ or mask.shape != (self.num_envs,):
                raise ValueError(
                    f"options['reset_mask']: expected a bool array of shape ({self.num_envs},), got {mask.dtype} {mask.shape}"
                )
        if seed is None or isinstance(seed, (int, np.integer, bool, np.bool_)):
            base = seed_value(seed)
            super().reset(seed=base)
            obs = self._batch.reset(core_seed(self, base, self._seeded), mask)
        else:
            if isinstance(seed, (str, bytes)) or not hasattr(seed, "__len__"):
                raise TypeError(f"seed: expected an int, a sequence of {self.num_envs} ints or None, got {type(seed).__name__}")
            seeds = [seed_value(s, f"seed[{i}]") for i, s in enumerate(seed)]
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: expected an int or {self.num_envs} ints, got {len(seeds)}")
            super().reset(seed=seeds[0])
            obs = self._batch.reset(seeds=seeds, mask=mask)
        self._seeded = True
        if self._view is not None:
            self._view.on_reset(mask)
        return obs, self._truth({})

    def _truth(self, infos: dict[str, Any]) -> dict[str, Any]:
        """Adds each env's failure truth (effectiveness (N, 4), failure_time (N, 4), s, inf while
        intact) to `infos`, for metrics; it is never part of the observation. A task in which
        nothing can fail copies a stored all-intact pair instead of asking the core."""
        if self._intact is not None:  # fresh arrays: callers keep what they are given
            infos.update({k: v.copy() for k, v in self._intact.items()})
            return infos
        eff, times = self._batch.truth()
        every = np.ones(self.num_envs, dtype=bool)
        infos.update({"effectiveness": eff, "_effectiveness": every, "failure_time": times, "_failure_time": every})
        return infos

    def step(self, actions: Any):
        self._check_open()
        actions = as_action(actions, "actions")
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
        return obs, reward, terminated, truncated, self._truth(infos)

    def render(self) -> Any:
        """A tuple of the first `render_envs` envs' frames (`rgb_array`); None for `human`."""
        self._check_open()
        if self._view is None:
            return None
        return self._view.render()

    def close_extras(self, **kwargs: Any) -> None:
        self._mark_closed()
