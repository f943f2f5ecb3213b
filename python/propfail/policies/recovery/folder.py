"""A controller folder (`config.yml` with algo `recovery`): a `RecoveryController` with settings
fitted for a vehicle (`propfail airframe fit`), loaded by `propfail.load_policy(env_id, path=...)`
and flown by `propfail evaluate --policy ID=PATH` like any policy folder.

    algo: recovery
    env_kwargs: {vehicle: ../airframe.yml}     # a relative airframe file is read from the folder
    options: {threshold: 0.4, case_options: {1: {spin_up_rate: 15.0}}}

Plain data only: the options are `RecoveryController`'s keywords, checked by it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..paths import PolicyFolderError, folder_env
from .controller import RecoveryController

__all__ = ["ALGO", "load"]

#: The `algo` of a controller folder's `config.yml`.
ALGO = "recovery"


def load(env_id: str, folder: Path, config: dict[str, Any]) -> RecoveryController:
    """The folder's controller for `env_id` with the folder's env keywords (its vehicle)."""
    options = config.get("options") or {}
    if not isinstance(options, dict):
        raise PolicyFolderError(folder, "config.yml", f"options: expected a mapping, got {type(options).__name__}")
    cases = options.get("case_options")
    if isinstance(cases, dict):  # YAML writes the number lost as a key string
        options = {**options, "case_options": {int(k) if isinstance(k, str) and k.isdigit() else k: v for k, v in cases.items()}}
    env = folder_env(folder, config, env_id)
    try:
        return RecoveryController.for_env(env, **options)
    except (TypeError, ValueError) as e:
        raise PolicyFolderError(folder, "config.yml", f"options: {e}") from None
    finally:
        env.close()

