"""Where policies live and how a folder becomes a policy (`propfail.load_policy`).

    policy = propfail.load_policy("propfail/LoseThree-v0")
    action, _ = policy.predict(obs)          # obs (26,) or (N, 26) -> (4,) or (N, 4)
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

__all__ = ["POLICY_ROOT", "POLICY_ENV_VAR", "KINDS", "policy_root", "policy_dir", "load_policy"]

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
#: planned on a model of the vehicle it identifies (`propfail.planner.PlannedSpinUp`).
KINDS = ("searched", "planned")


def _kind_dir(env_id: str, kind: Any) -> Path:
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


def load_policy(env_id: str, path: str | Path | None = None, kind: str | None = None):
    """The learned policy for `env_id`: the shipped one in `policy_dir(env_id)` (the package's
    `policies/shipped/<EnvName>/`, or `$PROPFAIL_POLICIES/<EnvName>/`), or the run or
    policy folder `path`, or (`kind="searched"`) the shipped searched spin-up law for the id, or
    (`kind="planned"`, `LoseThree-v0`) that law with every hover start's law planned for the
    vehicle it identifies (`propfail.planner.PlannedSpinUp`, default `PlanConfig`). An SB3 folder (`model.zip`, `vecnormalize.pkl`, `config.yml`) gives a
    `LearnedPolicy` (loaded on CPU; PPO or SAC from `config.yml`); a policy-search folder
    (`policy.json`, `config.yml` with algo `cmaes`) gives a `propfail.spinup.SpinUpPolicy`.

    Raises `FileNotFoundError` naming `env_id` when no policy is shipped for it.
    """
    if kind is not None and path is not None:
        raise ValueError("load_policy: give a path or a kind, not both")
    folder = Path(path) if path is not None else policy_dir(env_id) if kind is None else _kind_dir(env_id, kind)
    where = "no shipped policy" if path is None else "no policy"
    if not (folder / "config.yml").is_file():
        raise FileNotFoundError(f"{where} for {env_id!r} in {folder} (missing config.yml)")
    import yaml

    with open(folder / "config.yml") as f:
        config = yaml.safe_load(f) or {}
    if config.get("env_id") not in (None, env_id):
        raise ValueError(f"{folder}: the policy was trained on {config['env_id']!r}, not {env_id!r}")
    algo = str(config.get("algo", "ppo")).lower()
    if algo == "cmaes":
        return _load_spin_up(env_id, folder, config, planned=kind == "planned")
    missing = [n for n in ("model.zip", "vecnormalize.pkl") if not (folder / n).is_file()]
    if missing:
        raise FileNotFoundError(f"{where} for {env_id!r} in {folder} (missing {', '.join(missing)})")
    from stable_baselines3 import PPO, SAC

    from .learned import LearnedPolicy, ObsNormalizer

    classes = {"ppo": PPO, "sac": SAC}
    if algo not in classes:
        raise ValueError(f"{folder / 'config.yml'}: unknown algo {algo!r}; expected one of {sorted(classes) + ['cmaes']}")
    model = classes[algo].load(str(folder / "model.zip"), device="cpu")
    return LearnedPolicy(model, ObsNormalizer.from_pickle(folder / "vecnormalize.pkl"), config, folder)


def _load_spin_up(env_id: str, folder: Path, config: dict[str, Any], planned: bool = False):
    """A policy-search folder -> SpinUpPolicy (`planned`: PlannedSpinUp) for the env kwargs it was trained with."""
    import gymnasium as gym

    from ..spinup import SpinUpPolicy, SpinUpSchedule

    if not (folder / "policy.json").is_file():
        raise FileNotFoundError(f"no policy for {env_id!r} in {folder} (missing policy.json)")
    law = SpinUpSchedule.load(folder / "policy.json")
    env = gym.make(env_id, **(config.get("env_kwargs") or {}))
    try:
        if planned:
            from ..planner import PlannedSpinUp

            return PlannedSpinUp.for_env(env, law)
        return SpinUpPolicy.for_env(law, env)
    finally:
        env.close()
