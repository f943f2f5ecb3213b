"""Where policies live: the shipped ones (package data) and the folder that overrides them."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

__all__ = ["POLICY_ROOT", "POLICY_ENV_VAR", "KINDS", "policy_root", "policy_dir", "kind_dir"]

#: Where shipped policies live: package data, `propfail/policies/shipped/<EnvName>/` (in the
#: source tree `python/propfail/policies/shipped/`), so every install (wheel, sdist, editable)
#: has them. The environment variable `PROPFAIL_POLICIES` (a folder holding `<EnvName>/`
#: folders) overrides it; see `policy_root`.
POLICY_ROOT = Path(__file__).resolve().parent / "shipped"

#: The environment variable naming another root of `<EnvName>/` policy folders.
POLICY_ENV_VAR = "PROPFAIL_POLICIES"


def policy_root() -> Path:
    """The folder `load_policy` looks in: `$PROPFAIL_POLICIES` when set (and not empty), else
    the package's `POLICY_ROOT`."""
    env = os.environ.get(POLICY_ENV_VAR)
    return Path(env) if env else POLICY_ROOT


def policy_dir(env_id: str) -> Path:
    """The shipped folder of `env_id` (`propfail/LoseThree-v0` -> `<policy_root()>/LoseThree-v0`)."""
    return policy_root() / env_id.split("/")[-1]


#: The kinds of shipped policy `load_policy` can be asked for besides the default.
#: "searched": the CMA-ES spin-up schedule; "planned": that schedule with each hover start's law
#: planned on a model of the vehicle it identifies (`propfail.policies.spinup.PlannedSpinUp`).
KINDS = ("searched", "planned")


def kind_dir(env_id: str, kind: Any) -> Path:
    """The shipped folder of `kind`: "searched" is the CMA-ES spin-up law (`<EnvName>-searched/`
    where a network ships as the default, else the default folder if it holds the law); "planned"
    plans over that law."""
    if not isinstance(kind, str):
        raise TypeError(f"kind: expected None or one of {list(KINDS)}, got {type(kind).__name__}")
    if kind not in KINDS:
        raise ValueError(f"kind: expected None or one of {list(KINDS)}, got {kind!r}")
    for folder in (policy_root() / (env_id.split("/")[-1] + "-searched"), policy_dir(env_id)):
        if (folder / "policy.json").is_file():
            return folder
    raise FileNotFoundError(f"no shipped policy of kind {kind!r} for {env_id!r} in {policy_root()}")
