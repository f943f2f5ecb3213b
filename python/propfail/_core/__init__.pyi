"""Type stubs of the native module (Rust, pyo3). Physics, env logic and analysis live there, in
three submodules: `env` (the simulator), `analysis` (the paper's analysis, documented by
`propfail.analysis`) and `control` (the LQR controller, the networks' feature map and network policies); the names the package imports are
re-exported here. Checked against the module by ``python -m mypy.stubtest propfail._core``
(``make test``)."""

import os
from typing import Any, Sequence, final

from . import analysis as analysis
from . import control as control
from . import env as env
from .analysis import ControllabilityConditions as ControllabilityConditions
from .analysis import LqrDesign as LqrDesign
from .analysis import ModelDifference as ModelDifference
from .analysis import PaperDesign as PaperDesign
from .analysis import PeriodicSolution as PeriodicSolution
from .control import LqrController as LqrController
from .env import OBS_DIM as OBS_DIM
from .env import OBS_LAYOUT as OBS_LAYOUT
from .env import REASONS as REASONS
from .env import MAX_NUM_ENVS as MAX_NUM_ENVS
from .env import STATE_DIM as STATE_DIM
from .env import STATE_LAYOUT as STATE_LAYOUT
from .env import BatchEnv as BatchEnv
from .env import EnvConfig as EnvConfig
from .env import derivative as derivative
from .env import rk4 as rk4
from .env import true_obs as true_obs

__all__ = [
    "BatchEnv",
    "ControllabilityConditions",
    "ConvergenceError",
    "EnvConfig",
    "InternalError",
    "LqrController",
    "LqrDesign",
    "ModelDifference",
    "OBS_DIM",
    "OBS_LAYOUT",
    "PaperDesign",
    "PeriodicSolution",
    "REASONS",
    "STATE_DIM",
    "MAX_NUM_ENVS",
    "STATE_LAYOUT",
    "Vehicle",
    "analysis",
    "control",
    "derivative",
    "env",
    "rk4",
    "true_obs",
]

class ConvergenceError(ValueError):
    """A numerical method did not reach its tolerance for these inputs."""

class InternalError(RuntimeError):
    """A Rust panic caught at the binding boundary (a bug)."""

@final
class Vehicle:
    FIELDS: list[str]
    PRESETS: list[str]
    # Every parameter defaults to the paper's Hummingbird (Section V-A), kept in the core.
    def __new__(
        cls,
        *,
        mass: float = ...,
        arm_length: float = ...,
        inertia_total: Sequence[float] = ...,
        prop_inertia: Sequence[float] = ...,
        kappa_f: float = ...,
        kappa_tau: float = ...,
        gamma: float = ...,
        f_min: float = ...,
        f_max: float = ...,
        sigma_mot: float = ...,
        gravity: float = ...,
    ) -> Vehicle: ...
    @staticmethod
    def paper(**overrides: Any) -> Vehicle: ...
    @staticmethod
    def preset(name: str) -> Vehicle: ...
    @staticmethod
    def from_file(path: str | os.PathLike[str]) -> Vehicle: ...
    def replace(self, **overrides: Any) -> Vehicle: ...
    @property
    def mass(self) -> float: ...
    @property
    def arm_length(self) -> float: ...
    @property
    def inertia_total(self) -> tuple[float, float, float]: ...
    @property
    def prop_inertia(self) -> tuple[float, float]: ...
    @property
    def kappa_f(self) -> float: ...
    @property
    def kappa_tau(self) -> float: ...
    @property
    def gamma(self) -> float: ...
    @property
    def f_min(self) -> float: ...
    @property
    def f_max(self) -> float: ...
    @property
    def sigma_mot(self) -> float: ...
    @property
    def gravity(self) -> float: ...
    @property
    def inertia_body(self) -> tuple[float, float, float]: ...
    @property
    def weight(self) -> float: ...
    def to_dict(self) -> dict[str, Any]: ...
    def __getnewargs_ex__(self) -> tuple[tuple[()], dict[str, Any]]: ...
