"""The hyperparameter file and what it resolves to: env kwargs and curriculum stages.

Hyperparameters are data, keyed by env id and then algorithm (as rl-baselines3-zoo's
`hyperparams/ppo.yml`), with a `default` entry for ids that are not listed. Keys that are not
constructor arguments of the SB3 algorithm:

- `n_envs`, `n_timesteps`: default number of envs and budget (the CLI overrides both);
- `policy`: SB3 policy name (default `MlpPolicy`); `policy_kwargs`: a mapping, with
  `activation_fn` given by name (`tanh`, `relu`, `elu`);
- `normalize`: `VecNormalize` keyword arguments (`norm_obs`, `norm_reward`, `clip_obs`, ...);
- `env_kwargs`: keyword arguments of the env (on top of the registered defaults);
- `residual`: optional `{base: lqr, scale: s, penalty: w, handover: {...}}`: the agent outputs
  a correction to the paper's LQR, env action = clip(LQR + s * a, -1, 1)
  (`propfail.policies.ResidualLqr`, applied the same way by `propfail.load_policy`), with an
  optional latched hand-over to the plain LQR once in its basin; training adds
  `-w dt mean(a^2)` to the reward;
- `curriculum`: optional list of stages `{fraction: f, env_kwargs: {...}}`; stage k trains for
  `f * total_steps` with `env_kwargs` merged over the base `env_kwargs`, continuing the same
  model and normalisation statistics. Fractions are renormalised to sum to 1.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import gymnasium as gym
import yaml

#: The hyperparameters of the shipped policies (package data next to this module).
DEFAULT_HYPERPARAMS = Path(__file__).resolve().with_name("hyperparams.yml")

#: Keys of a hyperparameter entry consumed by the script rather than passed to the algorithm.
SCRIPT_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "env_kwargs", "curriculum", "residual")

ACTIVATIONS = {"tanh": "Tanh", "relu": "ReLU", "elu": "ELU", "leaky_relu": "LeakyReLU"}


def load_hyperparams(path: str | Path, env_id: str, algo: str) -> dict[str, Any]:
    """The entry `[env_id][algo]` of a YAML file, falling back to `[default][algo]`."""
    with open(path) as f:
        table = yaml.safe_load(f) or {}
    for key in (env_id, "default"):
        if key in table and algo in (table[key] or {}):
            return dict(table[key][algo])
    raise KeyError(f"{path}: no hyperparameters for env {env_id!r} / algo {algo!r} (and no 'default' entry for {algo!r})")


def resolve_policy_kwargs(policy_kwargs: dict[str, Any] | None) -> dict[str, Any]:
    """YAML-friendly policy kwargs -> SB3 ones (activation function by name)."""
    import torch.nn as nn

    out = dict(policy_kwargs or {})
    act = out.get("activation_fn")
    if isinstance(act, str):
        name = ACTIVATIONS.get(act.lower())
        if name is None:
            raise ValueError(f"policy_kwargs.activation_fn: unknown {act!r}; known: {sorted(ACTIVATIONS)}")
        out["activation_fn"] = getattr(nn, name)
    return out


def merge_env_kwargs(*layers: dict[str, Any] | None) -> dict[str, Any]:
    """Later layers override earlier ones; `reward` dicts are merged key by key."""
    out: dict[str, Any] = {}
    for layer in layers:
        for k, v in (layer or {}).items():
            if k == "reward" and isinstance(v, dict) and isinstance(out.get(k), dict):
                out[k] = {**out[k], **v}
            else:
                out[k] = v
    return out


def curriculum_stages(hp: dict[str, Any], total_steps: int, n_envs: int, overrides: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """[{steps, env_kwargs}] for each stage (a single stage when no curriculum is given):
    the entry's `env_kwargs`, then the stage's, then `overrides` (the command line's).
    Stage budgets are rounded to whole multiples of `n_envs`; the last one takes the rest."""
    base = dict(hp.get("env_kwargs") or {})
    stages = hp.get("curriculum") or [{"fraction": 1.0, "env_kwargs": {}}]
    fracs = np.array([float(s.get("fraction", 1.0)) for s in stages])
    if np.any(fracs <= 0):
        raise ValueError(f"curriculum: fractions must be > 0, got {fracs.tolist()}")
    fracs = fracs / fracs.sum()
    out, used = [], 0
    for k, (stage, frac) in enumerate(zip(stages, fracs)):
        steps = total_steps - used if k == len(stages) - 1 else int(round(frac * total_steps / n_envs)) * n_envs
        used += steps
        out.append({"steps": int(steps), "env_kwargs": merge_env_kwargs(base, stage.get("env_kwargs"), overrides)})
    return out


def resolved_env_kwargs(env_id: str, overrides: dict[str, Any]) -> dict[str, Any]:
    """The registered kwargs of `env_id` with `overrides` on top (what the env is built with)."""
    return {**gym.spec(env_id).kwargs, **overrides}
