"""Where policies live (the shipped ones, package data, and the folder that overrides them), and
how a policy folder's text files are read: a malformed folder is one `PolicyFolderError` naming
the folder and the file, a missing one a `FileNotFoundError` naming the id."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

import gymnasium as gym
import yaml

__all__ = ["POLICY_ROOT", "POLICY_ENV_VAR", "KINDS", "PolicyFolderError", "policy_root", "policy_dir", "kind_dir", "shipped_ids", "folder_env_kwargs", "folder_env",
           "check_env_id", "read_yaml", "read_json"]

#: Where shipped policies live: package data, `propfail/policies/shipped/<EnvName>/` (in the
#: source tree `python/propfail/policies/shipped/`), so every install (wheel, sdist, editable)
#: has them. The environment variable `PROPFAIL_POLICIES` (a folder holding `<EnvName>/`
#: folders) overrides it; see `policy_root`.
POLICY_ROOT = Path(__file__).resolve().parent / "shipped"

#: The environment variable naming another root of `<EnvName>/` policy folders.
POLICY_ENV_VAR = "PROPFAIL_POLICIES"

#: The longest env id taken (gymnasium's are a few tens of characters).
MAX_ENV_ID = 200

#: The folder name an env id maps to (`propfail/LoseOne-v0` -> `LoseOne-v0`): no path separator,
#: no `..`, so an id cannot reach outside the policy root.
_ENV_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]*")


class PolicyFolderError(ValueError):
    """A policy folder that is there but cannot be read: a file of the wrong format (YAML, JSON,
    the SB3 model, the normalisation statistics), missing or wrong keys, numbers out of range.
    `folder` and `file` (its name inside the folder) say where; the message says what."""

    def __init__(self, folder: str | os.PathLike, file: str, reason: str):
        self.folder = Path(folder)
        self.file = file
        self.reason = reason
        super().__init__(f"{self.folder / file}: {reason}")

    def __reduce__(self):
        return type(self), (self.folder, self.file, self.reason)


def check_env_id(env_id: Any) -> str:
    """`env_id` checked: a str of 1 to `MAX_ENV_ID` characters, else a TypeError / ValueError
    naming it."""
    if not isinstance(env_id, str):
        raise TypeError(f"env_id: expected a str such as 'propfail/LoseOne-v0', got {type(env_id).__name__}")
    if not env_id or len(env_id) > MAX_ENV_ID:
        raise ValueError(f"env_id: expected 1 to {MAX_ENV_ID} characters such as 'propfail/LoseOne-v0', got {len(env_id)}")
    if not env_id.isprintable():
        raise ValueError(f"env_id: expected printable characters, got {env_id!r}")
    return env_id


def _env_name(env_id: Any) -> str:
    name = check_env_id(env_id).split("/")[-1]
    if not _ENV_NAME.fullmatch(name) or ".." in name:
        raise ValueError(f"env_id: {env_id!r} names no policy folder (expected an id such as 'propfail/LoseOne-v0')")
    return name


def policy_root() -> Path:
    """The folder `load_policy` looks in: `$PROPFAIL_POLICIES` when set (and not empty), else
    the package's `POLICY_ROOT`."""
    env = os.environ.get(POLICY_ENV_VAR)
    return Path(env) if env else POLICY_ROOT


#: The suffix of a task's id in field conditions (`MidFlightOne-Field-v0`).
FIELD_SUFFIX = "-Field-v0"


def policy_dir(env_id: str) -> Path:
    """The shipped folder of `env_id` (`propfail/LoseThree-v0` -> `<policy_root()>/LoseThree-v0`).
    A field id without a folder of its own takes its nominal task's (`MidFlightOne-Field-v0` ->
    `MidFlightOne-v0`): one policy for the task in both conditions."""
    own = policy_root() / _env_name(env_id)
    if env_id.endswith(FIELD_SUFFIX) and not (own / "config.yml").is_file():
        nominal = policy_root() / _env_name(env_id[: -len(FIELD_SUFFIX)] + "-v0")
        if (nominal / "config.yml").is_file():
            return nominal
    return own


def shipped_ids(root: Path | None = None) -> list[str]:
    """The ids with a policy folder (one holding `config.yml`) in `root` (default `policy_root()`)."""
    root = policy_root() if root is None else root
    try:
        folders = sorted(p for p in root.iterdir() if p.is_dir())
    except OSError:
        return []
    return [f"propfail/{p.name}" for p in folders if not p.name.endswith(("-searched", "-robust")) and (p / "config.yml").is_file()]


def unknown_id_message(env_id: str, folder: Path) -> str:
    """Why there is no shipped policy for `env_id`, with the ids that ship (and where from)."""
    root = policy_root()
    ids = shipped_ids(root)
    where = f"{root} (${POLICY_ENV_VAR})" if os.environ.get(POLICY_ENV_VAR) else str(root)
    have = f"policies ship for {', '.join(ids)}" if ids else "no policy folder is there"
    missing = " (missing config.yml)" if folder.is_dir() else ""
    return f"no shipped policy for {env_id!r} in {where}{missing}; {have}"


#: The kinds of shipped policy `load_policy` can be asked for besides the default.
#: "searched": the CMA-ES spin-up schedule; "planned": that schedule with each hover start's law
#: planned on a model of the vehicle it identifies (`propfail.policies.spinup.PlannedSpinUp`).
#: "robust": the in-flight network trained across the field conditions one at a time
#: (`<EnvName>-robust/`, MidFlightOne-v0 and MidFlightTwo-v0).
KINDS = ("searched", "planned", "robust")


def kind_dir(env_id: str, kind: Any) -> Path:
    """The shipped folder of `kind`: "searched" is the CMA-ES spin-up law (`<EnvName>-searched/`
    where a network ships as the default, else the default folder if it holds the law); "planned"
    plans over that law; "robust" is `<EnvName>-robust/`."""
    if not isinstance(kind, str):
        raise TypeError(f"kind: expected None or one of {list(KINDS)}, got {type(kind).__name__}")
    if kind not in KINDS:
        raise ValueError(f"kind: expected None or one of {list(KINDS)}, got {kind!r}")
    if kind == "robust":
        folder = policy_root() / (_env_name(env_id) + "-robust")
        if (folder / "config.yml").is_file():
            return folder
        raise FileNotFoundError(f"no shipped policy of kind 'robust' for {env_id!r} in {policy_root()}")
    for folder in (policy_root() / (_env_name(env_id) + "-searched"), policy_dir(env_id)):
        if (folder / "policy.json").is_file():
            return folder
    raise FileNotFoundError(f"no shipped policy of kind {kind!r} for {env_id!r} in {policy_root()}")


def _read_text(path: Path) -> str:
    """The UTF-8 text of `path` (a missing file stays a FileNotFoundError)."""
    data = path.read_bytes()
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise PolicyFolderError(path.parent, path.name, f"not UTF-8 text (byte {e.start}: {data[e.start:e.start + 1]!r})") from None


def read_yaml(path: str | os.PathLike) -> dict[str, Any]:
    """A YAML mapping (an empty file: {}), safely loaded (plain data only)."""
    path = Path(path)
    text = _read_text(path)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark, problem = getattr(e, "problem_mark", None), getattr(e, "problem", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise PolicyFolderError(path.parent, path.name, f"not valid YAML{where}: {problem or ' '.join(str(e).split())}") from None
    except RecursionError:
        raise PolicyFolderError(path.parent, path.name, "YAML nested too deeply") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise PolicyFolderError(path.parent, path.name, f"expected a mapping of settings, got a YAML {type(data).__name__}")
    return data


def read_json(path: str | os.PathLike) -> dict[str, Any]:
    """A JSON object."""
    path = Path(path)
    text = _read_text(path)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise PolicyFolderError(path.parent, path.name, f"not valid JSON: {e.msg} at line {e.lineno}, column {e.colno}") from None
    except RecursionError:
        raise PolicyFolderError(path.parent, path.name, "JSON nested too deeply") from None
    if not isinstance(data, dict):
        raise PolicyFolderError(path.parent, path.name, f"expected a JSON object, got {type(data).__name__}")
    return data


def folder_env_kwargs(folder: Path, config: dict[str, Any]) -> dict[str, Any]:
    """`config.yml`'s `env_kwargs` (a mapping, else a `PolicyFolderError`), a `vehicle` given as a
    relative airframe file read from the folder (so a folder that names its airframe file flies
    the same wherever it is moved with it)."""
    env_kwargs = config.get("env_kwargs") or {}
    if not isinstance(env_kwargs, dict):
        raise PolicyFolderError(folder, "config.yml", f"env_kwargs: expected a mapping, got {type(env_kwargs).__name__}")
    vehicle = env_kwargs.get("vehicle")
    if isinstance(vehicle, str) and vehicle.lower().endswith((".yml", ".yaml")) and not Path(vehicle).is_absolute():
        env_kwargs = {**env_kwargs, "vehicle": str((folder / vehicle).resolve())}
    return dict(env_kwargs)


def folder_env(folder: Path, config: dict[str, Any], env_id: str) -> Any:
    """`env_id` made with the folder's env keywords (`folder_env_kwargs`); keywords the env
    refuses are a `PolicyFolderError` naming `config.yml`."""
    try:
        return gym.make(env_id, **folder_env_kwargs(folder, config))
    except (TypeError, ValueError) as e:
        raise PolicyFolderError(folder, "config.yml", f"env_kwargs: {e}") from None
