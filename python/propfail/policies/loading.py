"""Where policies live and how a folder becomes a policy (`propfail.load_policy`).

    policy = propfail.load_policy("propfail/LoseThree-v0")
    action, _ = policy.predict(obs)          # obs (26,) or (N, 26) -> (4,) or (N, 4)
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .._layout import OBS_DIM
from .learned import NORM_FILE, NORM_PICKLE, LearnedPolicy, read_normalizer
from .network import NETWORK_FILE, model_source, read_network
from .paths import (KINDS, POLICY_ENV_VAR, POLICY_ROOT, PolicyFolderError, check_env_id, folder_env_kwargs, kind_dir, policy_dir, policy_root,
                    read_yaml, unknown_id_message)
from .sb3_model import SB3_ALGOS, load_model
from .recovery import folder as recovery_folder
from .spinup import folder as spin_up_folder

__all__ = ["POLICY_ROOT", "POLICY_ENV_VAR", "KINDS", "PolicyFolderError", "policy_root", "policy_dir", "load_policy"]

#: The algorithms of a policy folder's `config.yml`: SB3's, the spin-up search's, and a fitted
#: `RecoveryController`'s.
ALGOS = (*SB3_ALGOS, "cmaes", recovery_folder.ALGO)

#: The `config.yml` entries `load_policy` reads, and the types each may have.
_CONFIG_TYPES: dict[str, tuple[type, ...]] = {"env_id": (str,), "algo": (str,), "env_kwargs": (dict, type(None)),
                                              "residual": (dict, type(None)), "features": (dict, type(None))}


def load_policy(env_id: str, path: str | os.PathLike | None = None, kind: str | None = None, *, allow_pickle: bool = False):
    """The learned policy for `env_id`: the shipped one in `policy_dir(env_id)` (the package's
    `policies/shipped/<EnvName>/`, or `$PROPFAIL_POLICIES/<EnvName>/`), or the run or
    policy folder `path`, or (`kind="searched"`) the shipped searched spin-up law for the id, or
    (`kind="planned"`, `LoseThree-v0`) that law with every hover start's law planned for the
    vehicle it identifies (`propfail.policies.spinup.PlannedSpinUp`, default `PlanConfig`), or
    (`kind="robust"`, MidFlightOne-v0 / MidFlightTwo-v0) the network trained across the field
    conditions one at a time (RESULTS.md, "Field conditions").

    An SB3 folder (`model.zip`, `vecnormalize.npz`, `config.yml`) gives a `LearnedPolicy` (loaded
    on CPU; PPO, SAC or TD3 from `config.yml`; needs the `train` extra, else an ImportError saying
    `pip install "propfail[train]"`); a policy-search folder (`policy.json`, `config.yml` with
    algo `cmaes`) gives a `propfail.policies.spinup.SpinUpPolicy`; a controller folder
    (`config.yml` with algo `recovery`, from `propfail airframe fit`) a `RecoveryController` with
    its settings, for its vehicle. A relative airframe file in `env_kwargs` is read from the folder.

    Nothing in a folder runs code: the model is read without SB3's unpickling of its settings
    (`propfail.policies.sb3_model`), the normalisation statistics from the .npz. A folder that
    holds only SB3's `vecnormalize.pkl` (a run folder written before the .npz existed) loads only
    with `allow_pickle=True`, which unpickles that file and so RUNS ANY CODE IT HOLDS: pass it only
    for a folder you wrote yourself.

    Raises `TypeError` / `ValueError` naming `env_id` (a str of at most 200 characters),
    `FileNotFoundError` naming `env_id` when there is no such policy (for an unknown id, with the
    ids that ship), `PolicyFolderError` (a `ValueError`) naming the folder and the file when the
    folder is malformed: unreadable YAML or JSON, missing keys, a model SB3 cannot read, statistics
    that are not finite or do not fit the model, a policy trained on another id.
    """
    check_env_id(env_id)
    if not isinstance(allow_pickle, bool):
        raise TypeError(f"allow_pickle: expected a bool, got {type(allow_pickle).__name__}")
    if kind is not None and path is not None:
        raise ValueError("load_policy: give a path or a kind, not both")
    if path is not None and not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path: expected a folder (str or path), got {type(path).__name__}")
    folder = Path(path) if path is not None else policy_dir(env_id) if kind is None else kind_dir(env_id, kind)
    if not (folder / "config.yml").is_file():
        if path is None:
            raise FileNotFoundError(unknown_id_message(env_id, folder))
        raise FileNotFoundError(f"no policy for {env_id!r} in {folder} (missing config.yml)")
    config = _config(folder, env_id)
    algo = config.get("algo", "ppo").lower()
    if algo == "cmaes":
        return spin_up_folder.load(env_id, folder, config, planned=kind == "planned")
    if algo == recovery_folder.ALGO:
        return recovery_folder.load(env_id, folder, config)
    where = "no shipped policy" if path is None else "no policy"
    missing = [n for n in ("model.zip",) if not (folder / n).is_file()]
    if not (folder / NORM_FILE).is_file() and not (folder / NORM_PICKLE).is_file():
        missing.append(NORM_FILE)
    if missing:
        raise FileNotFoundError(f"{where} for {env_id!r} in {folder} (missing {', '.join(missing)})")
    normalizer = read_normalizer(folder, allow_pickle=allow_pickle)
    network, model = None, None
    if (folder / NETWORK_FILE).is_file():
        network = read_network(folder / NETWORK_FILE)
        if network.source != model_source(folder / "model.zip"):
            raise PolicyFolderError(folder, NETWORK_FILE, "exported from another model.zip than the one beside it; re-export "
                                    "with `python -m propfail.training.export_network FOLDER`")
    else:  # flies through SB3 (the train extra)
        model = load_model(folder / "model.zip", algo)
    try:
        policy = LearnedPolicy(model, normalizer, config, folder, network)
    except (TypeError, ValueError, KeyError, AttributeError) as e:
        raise PolicyFolderError(folder, "config.yml", f"{type(e).__name__}: {e}") from None
    _check_sizes(folder, policy)
    if network is not None:
        try:
            policy._new_core(1)  # the weights, the statistics and the features fit the core
        except (TypeError, ValueError) as e:
            raise PolicyFolderError(folder, NETWORK_FILE, str(e)) from None
    return policy


def _task(env_id: Any) -> Any:
    """The task of an id: a `-Field-v0` id is its nominal task in field conditions (the same
    observation, action and failure case), so a policy of one flies the other."""
    return env_id.replace("-Field-v0", "-v0") if isinstance(env_id, str) else env_id


def _config(folder: Path, env_id: str) -> dict[str, Any]:
    """The folder's `config.yml`, its entries of the types `_CONFIG_TYPES` says, trained on `env_id`."""
    config = read_yaml(folder / "config.yml")
    for key, types in _CONFIG_TYPES.items():
        if key in config and not isinstance(config[key], types):
            raise PolicyFolderError(folder, "config.yml", f"{key}: expected {' or '.join(t.__name__ for t in types)}, "
                                    f"got {type(config[key]).__name__} {config[key]!r}"[:300])
    if config.get("env_id") is not None and _task(config["env_id"]) != _task(env_id):
        raise PolicyFolderError(folder, "config.yml", f"the policy was trained on {config['env_id']!r}, not {env_id!r}")
    if config.get("env_kwargs"):
        config["env_kwargs"] = folder_env_kwargs(folder, config)
    algo = config.get("algo", "ppo")
    if algo.lower() not in ALGOS:
        raise PolicyFolderError(folder, "config.yml", f"unknown algo {algo!r}; expected one of {list(ALGOS)}"[:300])
    return config


def _check_sizes(folder: Path, policy: LearnedPolicy) -> None:
    """The network's input is what the policy feeds it (the observation, or `features`), and the
    normalisation statistics are of that length; its output is four motor commands."""
    size = OBS_DIM if policy.features is None else policy.features.size
    if policy.network is not None:
        file, obs_shape, act_shape = NETWORK_FILE, (policy.network.inputs,), (policy.network.outputs,)
    else:
        file = "model.zip"
        obs_shape = tuple(getattr(policy.model.observation_space, "shape", None) or ())
        act_shape = tuple(getattr(policy.model.action_space, "shape", None) or ())
    what = "the observation" if policy.features is None else "config.yml's features"
    if obs_shape != (size,):
        raise PolicyFolderError(folder, file, f"the network takes inputs of shape {obs_shape}, {what} has {size} entries")
    if act_shape != (4,):
        raise PolicyFolderError(folder, file, f"the network gives actions of shape {act_shape}, expected (4,)")
    if policy.normalizer.size != size:
        file = NORM_FILE if (folder / NORM_FILE).is_file() else NORM_PICKLE
        raise PolicyFolderError(folder, file, f"statistics of {policy.normalizer.size} entries, the network takes {size}")
