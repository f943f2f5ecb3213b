"""propfail: a quadrocopter that has lost one, two (opposing) or three propellers.

Simulator, gymnasium environments, the paper's analysis and LQR baseline, after Mueller &
D'Andrea, "Stability and control of a quadrocopter despite the complete loss of one, two, or
three propellers", ICRA 2014. The physics runs in Rust (`propfail._core`).
"""

from __future__ import annotations

from types import MappingProxyType

from . import _core
from ._core import OBS_DIM, OBS_LAYOUT, REASONS, BatchEnv, ConvergenceError, EnvConfig, InternalError, Vehicle

#: The observation layout, read-only, from the core: name -> slice of the 26 values
#: (`pos` m, `vel` m/s, `rot` body-to-inertial rotation row-major, `rates` rad/s, `thrust` N,
#: `lost` mask). E.g. ``obs[..., OBS["rates"]]``.
OBS: "MappingProxyType[str, slice]" = MappingProxyType({name: slice(a, b) for name, a, b, _, _ in OBS_LAYOUT})

from .envs import register_envs  # noqa: E402  (needs OBS)

__all__ = ["Vehicle", "EnvConfig", "BatchEnv", "ConvergenceError", "InternalError", "OBS", "OBS_DIM", "REASONS", "load_policy", "register_envs"]

__version__ = "0.1.0"

register_envs()


def load_policy(env_id: str, path: str | None = None, kind: str | None = None):
    """The shipped learned policy for `env_id` (or the one in folder `path`; `kind="searched"`:
    the shipped searched spin-up law), with the same `predict` call shape as
    `propfail.baselines.LqrPolicy` (networks need the `train` extra)."""
    from .policies import load_policy as _load

    return _load(env_id, path, kind)
