"""Gymnasium environments: the single env, the native vector env, and the registered tasks."""

from ._config import DEFAULT_REWARD, EnvConfig, action_space, build_config, observation_space
from .quadrocopter import QuadrocopterEnv
from .tasks import TASKS, register_envs
from .vector import QuadrocopterVectorEnv

__all__ = ["QuadrocopterEnv", "QuadrocopterVectorEnv", "TASKS", "register_envs", "build_config", "EnvConfig", "DEFAULT_REWARD",
           "observation_space", "action_space"]
