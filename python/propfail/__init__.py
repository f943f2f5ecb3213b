"""propfail: a quadrocopter that has lost one, two (opposing) or three propellers.

Simulator, gymnasium environments, the paper's analysis and LQR baseline, after Mueller &
D'Andrea, "Stability and control of a quadrocopter despite the complete loss of one, two, or
three propellers", ICRA 2014. The physics runs in Rust (`propfail._core`).

Layers, each importing only those below it: `envs` (tasks, success rules, scenarios,
rendering) <- `policies` (every controller) <- `training` (search, imitation, RL, evaluation)
<- `cli` (the `propfail` command).
"""

from __future__ import annotations

from . import _core  # noqa: F401  (propfail._core: the Rust extension)
from ._core import OBS_DIM, OBS_LAYOUT, REASONS, BatchEnv, ConvergenceError, EnvConfig, InternalError, Vehicle
from ._layout import OBS, STATE
from ._version import __version__
from .envs import register_envs
from .policies.loading import load_policy
from .policies.paths import PolicyFolderError

__all__ = ["Vehicle", "EnvConfig", "BatchEnv", "ConvergenceError", "InternalError", "OBS", "STATE", "OBS_DIM", "OBS_LAYOUT", "REASONS",
           "load_policy", "PolicyFolderError", "register_envs"]


register_envs()
