"""Where policies live and how a folder becomes a policy (`propfail.load_policy`).

    policy = propfail.load_policy("propfail/LoseThree-v0")
    action, _ = policy.predict(obs)          # obs (26,) or (N, 26) -> (4,) or (N, 4)
"""

from __future__ import annotations

from pathlib import Path

import yaml

from .learned import LearnedPolicy, ObsNormalizer
from .paths import KINDS, POLICY_ENV_VAR, POLICY_ROOT, kind_dir, policy_dir, policy_root
from .spinup import folder as spin_up_folder

__all__ = ["POLICY_ROOT", "POLICY_ENV_VAR", "KINDS", "policy_root", "policy_dir", "load_policy"]

def load_policy(env_id: str, path: str | Path | None = None, kind: str | None = None):
    """The learned policy for `env_id`: the shipped one in `policy_dir(env_id)` (the package's
    `policies/shipped/<EnvName>/`, or `$PROPFAIL_POLICIES/<EnvName>/`), or the run or
    policy folder `path`, or (`kind="searched"`) the shipped searched spin-up law for the id, or
    (`kind="planned"`, `LoseThree-v0`) that law with every hover start's law planned for the
    vehicle it identifies (`propfail.policies.spinup.PlannedSpinUp`, default `PlanConfig`). An SB3 folder (`model.zip`, `vecnormalize.pkl`, `config.yml`) gives a
    `LearnedPolicy` (loaded on CPU; PPO or SAC from `config.yml`); a policy-search folder
    (`policy.json`, `config.yml` with algo `cmaes`) gives a `propfail.policies.spinup.SpinUpPolicy`.

    Raises `FileNotFoundError` naming `env_id` when no policy is shipped for it.
    """
    if kind is not None and path is not None:
        raise ValueError("load_policy: give a path or a kind, not both")
    folder = Path(path) if path is not None else policy_dir(env_id) if kind is None else kind_dir(env_id, kind)
    where = "no shipped policy" if path is None else "no policy"
    if not (folder / "config.yml").is_file():
        raise FileNotFoundError(f"{where} for {env_id!r} in {folder} (missing config.yml)")
    with open(folder / "config.yml") as f:
        config = yaml.safe_load(f) or {}
    if config.get("env_id") not in (None, env_id):
        raise ValueError(f"{folder}: the policy was trained on {config['env_id']!r}, not {env_id!r}")
    algo = str(config.get("algo", "ppo")).lower()
    if algo == "cmaes":
        return spin_up_folder.load(env_id, folder, config, planned=kind == "planned")
    missing = [n for n in ("model.zip", "vecnormalize.pkl") if not (folder / n).is_file()]
    if missing:
        raise FileNotFoundError(f"{where} for {env_id!r} in {folder} (missing {', '.join(missing)})")
    from stable_baselines3 import PPO, SAC

    classes = {"ppo": PPO, "sac": SAC}
    if algo not in classes:
        raise ValueError(f"{folder / 'config.yml'}: unknown algo {algo!r}; expected one of {sorted(classes) + ['cmaes']}")
    model = classes[algo].load(str(folder / "model.zip"), device="cpu")
    return LearnedPolicy(model, ObsNormalizer.from_pickle(folder / "vecnormalize.pkl"), config, folder)
