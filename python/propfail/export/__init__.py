"""A shipped policy out of Python: ONNX and dependency-free C99 of its whole decision.

    from propfail.export import export
    export("propfail/MidFlightOne-v0", "out/MidFlightOne")          # the shipped learned policy
    export("propfail/LoseOne-v0", "out/LoseOne-lqr", kind="lqr")    # the paper's cascade
    export("runs/my_run", "out/mine")                                # a policy folder

writes `policy.onnx`, `policy.h` / `policy.c` and a `README.md` (inputs, outputs, rate, state,
flash and RAM, the policy's version and seed), plus `export.json` (the same figures as numbers).
The decision is the policy's, part for part (`programs`): the feature map, the normalisation,
the network, the clip, and for a residual policy the LQR cascade and the hand-over; the memory
(history, integrators, filter window, latches) is explicit state in and out. The command is
`propfail export` (`propfail.cli.export`).
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym

from .._version import __version__
from ..envs import TASKS, build_config
from ..policies import load_policy
from ..policies.learned import LearnedPolicy
from ..policies.indi import IndiController
from ..policies.lqr import LqrPolicy
from ..policies.recovery import RecoveryController
from ..policies.spinup import SpinUpPolicy
from ..policies.paths import PolicyFolderError, read_yaml
from . import programs
from .c_code import local_floats, to_c
from .graph import Graph
from .onnx_model import to_onnx
from .readme import readme
from .recovery import recovery_program
from .spinup import UnsupportedLaw, spin_up_program

__all__ = ["export", "ExportError", "program_for", "load_target", "Exported", "KINDS", "PREFIX"]

#: What `kind` selects for an env id: the shipped learned policy (None) or a baseline.
KINDS = ("learned", "lqr", "recovery")
#: The C names' prefix.
PREFIX = "propfail_policy"


class ExportError(ValueError):
    """A policy that cannot be exported, or a target that is not a policy; the message names it."""


@dataclass(frozen=True)
class Exported:
    """What `export` wrote: the folder and the figures of its README."""

    out: Path
    info: dict[str, Any]


def program_for(policy: Any) -> Graph:
    """The `Graph` of a policy's decision; `ExportError` for a kind that has none."""

    if isinstance(policy, LearnedPolicy):
        if policy.network is None:
            raise ExportError(f"{policy.path}: no network.npz (a network SB3 flies: export its weights first with "
                              "`python -m propfail.training.export_network FOLDER`)")
        return programs.network_program(policy)
    if isinstance(policy, LqrPolicy):
        return programs.lqr_program(policy)
    if isinstance(policy, RecoveryController) and not isinstance(policy, IndiController):
        return recovery_program(policy)
    if type(policy) is SpinUpPolicy:
        try:
            return spin_up_program(policy)
        except UnsupportedLaw as e:
            raise ExportError(f"a SpinUpPolicy cannot be exported: {e}") from None
    name = type(policy).__name__
    reasons = {
        "PlannedSpinUp": "the online planner searches a law per vehicle while it flies (CMA-ES over model episodes): "
                         "no fixed function to export",
        "DetectedSpinUp": "the spin-up after detection (detector and schedule) has no export yet",
        "IndiController": "the IndiController has no export yet",
    }
    raise ExportError(f"a {name} cannot be exported: {reasons.get(name, 'not a policy kind the export knows')}")


def load_target(target: str, kind: str | None) -> tuple[Any, str, Path | None]:
    """(policy, env id, policy folder or None) for an env id or a policy folder."""

    if kind is not None and kind not in KINDS:
        raise ExportError(f"kind: expected one of {list(KINDS)}, got {kind!r}")
    folder = Path(target)
    if folder.is_dir():
        if kind not in (None, "learned"):
            raise ExportError(f"kind: {kind!r} exports a baseline of an env id; {target} is a policy folder")
        if not (folder / "config.yml").is_file():
            raise ExportError(f"{target}: not a policy folder (no config.yml)")
        try:
            config = read_yaml(folder / "config.yml")
        except PolicyFolderError as e:
            raise ExportError(str(e)) from None
        env_id = config.get("env_id")
        if env_id is None and config.get("algo") == "recovery":
            # a controller folder (`propfail airframe fit`) flies every in-flight id: one or two lost
            env_id = "propfail/MidFlightOneOrTwo-v0"
        if not isinstance(env_id, str):
            raise ExportError(f"{target}/config.yml: no env_id")
        return load_policy(env_id, path=folder), env_id, folder
    if not target.startswith("propfail/"):
        raise ExportError(f"{target!r}: neither a policy folder nor an env id (propfail/<Task>-v0)")
    if kind == "lqr":
        if target not in TASKS:
            raise ExportError(f"{target!r}: unknown env id; known: {', '.join(TASKS)}")
        cfg = build_config(**TASKS[target])
        if not cfg.lost:
            raise ExportError(f"{target}: the paper's LQR needs the lost set, which this task does not announce "
                              "(an in-flight task): export the learned policy instead")
        return LqrPolicy(cfg.vehicle, cfg.lost, cfg.control_hz), target, None
    if kind == "recovery":
        if target not in TASKS:
            raise ExportError(f"{target!r}: unknown env id; known: {', '.join(TASKS)}")
        env = gym.make(target)
        try:
            return RecoveryController.for_env(env), target, None
        finally:
            env.close()
    try:
        policy = load_policy(target)
    except FileNotFoundError as e:
        raise ExportError(str(e).splitlines()[0]) from None
    path = getattr(policy, "path", None)
    return policy, target, Path(path) if path is not None else None


def _policy_record(policy: Any, env_id: str, folder: Path | None, kind: str) -> dict[str, Any]:

    record: dict[str, Any] = {"env_id": env_id, "kind": kind, "policy": type(policy).__name__,
                              "propfail_version": __version__}
    if folder is not None:
        config = read_yaml(folder / "config.yml")
        record["seed"] = config.get("seed")
        record["folder"] = folder.name
        network = getattr(policy, "network", None)
        if network is not None and network.source:
            record["network_sha256"] = network.source
    try:
        own = dict(getattr(policy, "config", {}).get("env_kwargs") or {}) if folder is not None else {}
        kwargs = {**TASKS.get(env_id, {}), **own}  # the task's keywords under the policy's own
        cfg = build_config(**kwargs)
        record["control_hz"] = float(cfg.control_hz)
        record["f_min_N"], record["f_max_N"] = float(cfg.vehicle.f_min), float(cfg.vehicle.f_max)
    except (TypeError, ValueError, KeyError):
        record["control_hz"] = float(getattr(policy, "control_hz", 0.0)) or None
    return record


def sizes(graph: Graph) -> dict[str, int]:
    """Bytes: `constants` (weights and tables: flash), `state` (the memory kept between calls),
    `stack` (the step's local arrays, an upper bound of its stack)."""

    consts = 0
    for k in graph.live():
        n = graph.nodes[k]
        if n.op == "const":
            consts += 4 * n.size
        elif n.op == "matvec":
            consts += 4 * n.attr.size
        elif n.op == "take":
            consts += 2 * n.size
    consts += 4 * max(graph.state_size, 1)  # the initial state
    return {"constants": consts, "state": 4 * max(graph.state_size, 1), "stack": 4 * local_floats(graph)}


def export(target: str | os.PathLike, out: str | os.PathLike, kind: str | None = None, force: bool = False) -> Exported:
    """Writes the policy of `target` (an env id `propfail/<Task>-v0`, or a policy folder) to the
    folder `out`: `policy.onnx`, `policy.h`, `policy.c`, `README.md`, `export.json`. `kind`:
    None / "learned" (the shipped learned policy) or "lqr" (the paper's cascade for the id).

    Raises `ExportError` (a `ValueError`, one line) for an unknown id, a folder that is not a
    policy, `out` existing without `force`, or a policy kind that cannot be exported; nothing is
    written then. The folder is written beside `out` and moved there at the end."""

    if not isinstance(target, (str, os.PathLike)):
        raise TypeError(f"target: expected an env id (propfail/<Task>-v0) or a policy folder, got {type(target).__name__}")
    if not isinstance(out, (str, os.PathLike)):
        raise TypeError(f"out: expected a folder (str or path), got {type(out).__name__}")
    if kind is not None and not isinstance(kind, str):
        raise TypeError(f"kind: expected one of {list(KINDS)} or None, got {type(kind).__name__}")
    if not isinstance(force, bool):
        raise TypeError(f"force: expected a bool, got {type(force).__name__}")
    out = Path(out)
    if out.exists() and not force:
        raise ExportError(f"--out {out}: exists (pass --force to replace it)")
    if out.exists() and not out.is_dir():
        raise ExportError(f"--out {out}: exists and is not a folder")
    policy, env_id, folder = load_target(os.fspath(target), kind)
    graph = program_for(policy)
    record = _policy_record(policy, env_id, folder, kind or ("recovery" if isinstance(policy, RecoveryController) else "learned"))
    info = {**record, "obs_size": graph.obs_size, "action_size": graph.nodes[graph.action].size,  # type: ignore[index]
            "state_size": graph.state_size, "flops_per_step": graph.flops(), "bytes": sizes(graph),
            "state_slots": [{"name": s.name, "offset": s.offset, "size": s.size} for s in graph.slots]}
    banner = f"propfail {__version__}: {env_id} ({record['kind']}, {record['policy']})"
    header, source = to_c(graph, PREFIX, banner)
    model = to_onnx(graph, PREFIX, {k: v for k, v in record.items() if v is not None})
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        (tmp / "policy.onnx").write_bytes(model.SerializeToString())
        info["bytes"]["onnx_file"] = (tmp / "policy.onnx").stat().st_size
        (tmp / "policy.h").write_text(header)
        (tmp / "policy.c").write_text(source)
        (tmp / "export.json").write_text(json.dumps(info, indent=2) + "\n")
        (tmp / "README.md").write_text(readme(info))
        if out.exists():
            shutil.rmtree(out)
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return Exported(out, info)
