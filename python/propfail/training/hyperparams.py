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
  model and normalisation statistics. Fractions are renormalised to sum to 1; every stage runs
  whole rollouts (PPO: `n_steps` x `n_envs`), at least one, so a budget below one rollout per
  stage runs that many steps (`curriculum_stages` says how many).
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
SCRIPT_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "env_kwargs", "curriculum", "residual", "noise_type", "noise_std")

ACTIVATIONS = {"tanh": "Tanh", "relu": "ReLU", "elu": "ELU", "leaky_relu": "LeakyReLU"}


def read_table(path: str | Path) -> dict[str, Any]:
    """The hyperparameter file as a mapping; a ValueError naming the file where it is no YAML
    mapping of env id -> algorithm -> entry."""
    try:
        with open(path) as f:
            table = yaml.safe_load(f)
    except yaml.YAMLError as e:
        raise ValueError(f"{path}: not YAML ({' '.join(str(e).split())})") from None
    except UnicodeDecodeError as e:
        raise ValueError(f"{path}: not a text file ({e.reason})") from None
    table = table or {}
    if not isinstance(table, dict) or not all(isinstance(v, dict) or v is None for v in table.values()):
        raise ValueError(f"{path}: expected a mapping of env id -> algorithm -> hyperparameters")
    return table


def algorithms(path: str | Path | dict[str, Any], env_id: str) -> list[str]:
    """The algorithms the file (or its table, `read_table`) has an entry for `env_id` (its own
    or the `default` one)."""
    table = path if isinstance(path, dict) else read_table(path)
    out: dict[str, None] = {}
    for key in (env_id, "default"):
        for algo, entry in (table.get(key) or {}).items():
            if isinstance(entry, dict):
                out[str(algo)] = None
    return list(out)


def load_hyperparams(path: str | Path, env_id: str, algo: str, table: dict[str, Any] | None = None) -> dict[str, Any]:
    """The entry `[env_id][algo]` of a YAML file (`table`: the file read already), falling
    back to `[default][algo]`."""
    table = read_table(path) if table is None else table
    for key in (env_id, "default"):
        if key in table and algo in (table[key] or {}):
            entry = table[key][algo]
            if not isinstance(entry, dict):
                raise ValueError(f"{path}: {key} / {algo}: expected a mapping of hyperparameters, got {type(entry).__name__}")
            return dict(entry)
    raise KeyError(f"{path}: no hyperparameters for env {env_id!r} / algo {algo!r} (and no 'default' entry for {algo!r})")


def rollout_steps(hp: dict[str, Any], n_envs: int) -> int:
    """The env steps (all envs together) an SB3 algorithm runs at a time, so a budget is run in
    whole multiples of it: PPO's rollout, `n_steps` x `n_envs` (SB3's default `n_steps` 2048);
    SAC's and TD3's `train_freq` x `n_envs` (steps; `n_envs` where it counts episodes)."""
    if "n_steps" in hp or "train_freq" not in hp:
        return int(float(hp.get("n_steps", 2048))) * n_envs
    freq = hp["train_freq"]
    if isinstance(freq, (list, tuple)):
        freq = freq[0] if len(freq) == 2 and str(freq[1]) == "step" else 1
    return max(1, int(float(freq))) * n_envs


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
    Stage budgets are `total_steps` split by the fractions in multiples of `n_envs` (the last
    one takes the rest), each then rounded up to whole rollouts (`rollout_steps`), at least
    one: the steps SB3 runs for it. So the smallest budget is one rollout per stage."""
    base = dict(hp.get("env_kwargs") or {})
    stages = hp.get("curriculum") or [{"fraction": 1.0, "env_kwargs": {}}]
    fracs = np.array([float(s.get("fraction", 1.0)) for s in stages])
    if np.any(fracs <= 0):
        raise ValueError(f"curriculum: fractions must be > 0, got {fracs.tolist()}")
    fracs = fracs / fracs.sum()
    rollout = rollout_steps(hp, n_envs)
    out, used = [], 0
    for k, (stage, frac) in enumerate(zip(stages, fracs)):
        steps = total_steps - used if k == len(stages) - 1 else int(round(frac * total_steps / n_envs)) * n_envs
        used += steps
        run = max(1, -(-steps // rollout)) * rollout  # (SB3 learns until it has run at least `steps`)
        out.append({"steps": int(run), "env_kwargs": merge_env_kwargs(base, stage.get("env_kwargs"), overrides)})
    return out


def resolved_env_kwargs(env_id: str, overrides: dict[str, Any]) -> dict[str, Any]:
    """The registered kwargs of `env_id` with `overrides` on top (what the env is built with)."""
    return {**gym.spec(env_id).kwargs, **overrides}
