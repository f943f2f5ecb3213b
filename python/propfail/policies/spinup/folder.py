"""A policy-search folder (`policy.json` and `config.yml`, algo `cmaes`) as a spin-up policy."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..paths import POLICY_ROOT, PolicyFolderError, folder_env, read_yaml
from .law import SpinUpPolicy, SpinUpSchedule
from .planner import PlannedSpinUp

__all__ = ["load", "shipped"]


def load(env_id: str, folder: Path, config: dict[str, Any], planned: bool = False) -> SpinUpPolicy:
    """The folder's schedule flown on `env_id` with the env kwargs it was searched with (`planned`:
    as a `PlannedSpinUp`)."""
    if not (folder / "policy.json").is_file():
        raise FileNotFoundError(f"no policy for {env_id!r} in {folder} (missing policy.json)")
    law = SpinUpSchedule.load(folder / "policy.json")
    env = folder_env(folder, config, env_id)
    try:
        if planned:
            return PlannedSpinUp.for_env(env, law)
        return SpinUpPolicy.for_env(law, env)
    except (TypeError, ValueError) as e:  # a law for another lost set, vehicle or rate
        raise PolicyFolderError(folder, "policy.json", f"does not fly {env_id!r}: {e}") from None
    finally:
        env.close()


def shipped(env_id: str = "propfail/LoseThree-v0") -> SpinUpPolicy:
    """The schedule that ships in the package (`POLICY_ROOT`, whatever `$PROPFAIL_POLICIES`
    says: a fixed baseline)."""
    folder = POLICY_ROOT / env_id.split("/")[-1]
    return load(env_id, folder, read_yaml(folder / "config.yml"))
