"""Stable-Baselines3 adapter over the native vector env (needs the `train` extra).

SB3's `VecEnv` contract differs from gymnasium's: a finished env is reset in the *same* step,
its last observation goes into its own `infos[i]["terminal_observation"]`, and
`infos[i]["TimeLimit.truncated"]` says whether it ended by the time limit. The core batch does
that natively (SAME_STEP autoreset), so the adapter only builds SB3's list of info dicts.
"""

from __future__ import annotations

from typing import Any, Iterable, Sequence

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import VecEnv

from gymnasium.error import ClosedEnvironmentError

from .envs._lifecycle import as_action, seed_value
from .envs.vector import QuadrocopterVectorEnv
from ._core import REASONS


def _spec_kwargs(env_id: str, overrides: dict[str, Any]) -> dict[str, Any]:
    spec = gym.spec(env_id)
    kwargs = {**spec.kwargs, **overrides}
    if "max_episode_steps" not in kwargs and spec.max_episode_steps is not None and "episode_seconds" not in overrides:
        kwargs["max_episode_steps"] = spec.max_episode_steps
    return kwargs


class PropfailVecEnv(VecEnv):
    """A `stable_baselines3.common.vec_env.VecEnv` stepping all envs in one Rust call.

    `PropfailVecEnv("propfail/LoseOne-v0", num_envs=16, seed=0, **env_kwargs)`; works with
    `VecNormalize`, `VecMonitor` and SB3's algorithms. Env i is seeded with `seed + i` at the
    first reset, as SB3's own vec envs do.
    """

    def __init__(self, env_id: str, num_envs: int, seed: int | None = None, num_threads: int | None = None, **env_kwargs: Any):
        self.env_id = env_id
        self.env_kwargs = _spec_kwargs(env_id, env_kwargs)
        self.venv = QuadrocopterVectorEnv(num_envs, autoreset_mode=AutoresetMode.SAME_STEP, num_threads=num_threads, **self.env_kwargs)
        self.render_mode = None
        self._seed = seed_value(seed)  # checked now, not at the first reset
        self._actions: np.ndarray | None = None
        self._closed = False
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)

    @property
    def batch(self):
        return self.venv.batch

    @property
    def config(self):
        """The resolved `EnvConfig` every env of the batch shares."""
        return self.venv.config

    def _check_open(self) -> None:
        if self._closed:
            raise ClosedEnvironmentError("PropfailVecEnv: the environment is closed; make a new one")

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        seed = seed_value(seed)
        self._seed = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def reset(self) -> np.ndarray:
        self._check_open()
        obs, _ = self.venv.reset(seed=self._seed)
        self._seed = None  # later resets continue each env's stream
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._check_open()
        self._actions = as_action(actions)  # TypeError for what is not numbers; the core checks the rest

    def step_wait(self):
        self._check_open()
        if self._actions is None:
            raise RuntimeError("PropfailVecEnv: step_async must be called before step_wait")
        actions, self._actions = self._actions, None
        obs, reward, terminated, truncated, reason, reset, final_obs = self.batch.step(actions, "same_step")
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            info = infos[i]
            info["terminal_observation"] = final_obs[i]
            info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            if terminated[i]:
                info["termination"] = REASONS[reason[i]]
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        if not self._closed:
            self.venv.close()
            self._closed = True

    # SB3's attribute plumbing: every env shares one config, so attributes come from the batch.
    def _targets(self, indices) -> Iterable[int]:
        return self._get_indices(indices)

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        if attr_name == "render_mode":
            return [None for _ in self._targets(indices)]
        value = getattr(self.venv, attr_name)
        return [value for _ in self._targets(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        method = getattr(self.venv, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._targets(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._targets(indices)]
