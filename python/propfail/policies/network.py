"""A trained network's weights without torch: `network.npz` beside a policy folder's `model.zip`.

SB3 is the training path and `model.zip` stays the training record (`PPO.load` reads it); what a
policy needs to fly is the actor's dense layers, which this file holds as float32 arrays, so
`load_policy` and `propfail evaluate` fly every shipped network with numpy and the core alone
(`propfail._core.control.NetworkPolicy`). The file also holds the SHA-256 of the `policy.pth` it
was exported from, so a stale export (a retrained `model.zip` beside an old `network.npz`) is an
error, not a silently different policy. Written by `propfail.training.export_network` (needs torch).
"""

from __future__ import annotations

import hashlib
import io
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .paths import PolicyFolderError

__all__ = ["NETWORK_FILE", "NETWORK_FORMAT", "ACTIVATIONS", "NetworkWeights", "read_network", "save_network", "model_source",
           "weights_from_state_dict"]

#: The file of a policy folder that holds the network's weights.
NETWORK_FILE = "network.npz"
#: Its `format` entry.
NETWORK_FORMAT = 1
#: The hidden layers' activations the core evaluates.
ACTIVATIONS = ("tanh", "relu")
#: The largest file read (a shipped one is ~0.3 MB).
MAX_NETWORK_BYTES = 1 << 27
#: The most layers.
MAX_LAYERS = 64


@dataclass(frozen=True)
class NetworkWeights:
    """The actor of an SB3 `MlpPolicy`: `layers` [(weight (out, in), bias (out,)), ...] float32,
    `activation` after every layer but the last; the deterministic action is the output.
    `source`: the SHA-256 (hex) of the `policy.pth` they came from ("" if none)."""

    layers: tuple[tuple[np.ndarray, np.ndarray], ...]
    activation: str
    source: str = ""

    def __post_init__(self) -> None:
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"activation: expected one of {list(ACTIVATIONS)}, got {self.activation!r}")
        if not 1 <= len(self.layers) <= MAX_LAYERS:
            raise ValueError(f"layers: expected 1..{MAX_LAYERS} layers, got {len(self.layers)}")
        for k, (w, b) in enumerate(self.layers):
            if not (isinstance(w, np.ndarray) and isinstance(b, np.ndarray) and w.dtype == np.float32 and b.dtype == np.float32):
                raise TypeError(f"layers[{k}]: expected float32 arrays")
            if w.ndim != 2 or b.shape != (w.shape[0],):
                raise ValueError(f"layers[{k}]: expected weight (out, in) and bias (out,), got {w.shape} and {b.shape}")
            if k and w.shape[1] != self.layers[k - 1][0].shape[0]:
                raise ValueError(f"layers[{k}]: takes {w.shape[1]} inputs, layer {k - 1} gives {self.layers[k - 1][0].shape[0]}")
            if not (np.isfinite(w).all() and np.isfinite(b).all()):
                raise ValueError(f"layers[{k}]: weights must be finite")

    @property
    def inputs(self) -> int:
        return int(self.layers[0][0].shape[1])

    @property
    def outputs(self) -> int:
        return int(self.layers[-1][0].shape[0])

    def core_layers(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The layers as the core takes them (C-contiguous float32)."""
        return [(np.ascontiguousarray(w), np.ascontiguousarray(b)) for w, b in self.layers]


def weights_from_state_dict(state: Mapping[str, Any], activation: str, source: str = "") -> NetworkWeights:
    """The actor of an SB3 `ActorCriticPolicy` state dict (numpy arrays, or anything
    `np.asarray` takes): `mlp_extractor.policy_net.<i>.weight/bias` (the Linear layers, each but
    the first after the activation), then `action_net`."""
    keys = sorted({int(k.split(".")[2]) for k in state if k.startswith("mlp_extractor.policy_net.") and k.endswith(".weight")})
    names = [f"mlp_extractor.policy_net.{i}" for i in keys] + ["action_net"]
    missing = [f"{n}.weight" for n in names if f"{n}.weight" not in state]
    if missing:
        raise ValueError(f"state dict: not an SB3 actor-critic MLP (missing {', '.join(missing)})")
    layers = tuple((np.asarray(state[f"{n}.weight"], dtype=np.float32), np.asarray(state[f"{n}.bias"], dtype=np.float32))
                   for n in names)
    return NetworkWeights(layers, activation, source)


def model_source(model_zip: str | os.PathLike) -> str:
    """The SHA-256 (hex) of the `policy.pth` in an SB3 `model.zip` (`PolicyFolderError` naming
    the file if it is no such archive)."""
    path = Path(model_zip)
    try:
        with zipfile.ZipFile(path) as z:
            info = z.getinfo("policy.pth")
            if info.file_size > MAX_NETWORK_BYTES:
                raise ValueError(f"policy.pth of {info.file_size} bytes (at most {MAX_NETWORK_BYTES})")
            return hashlib.sha256(z.read(info)).hexdigest()
    except (zipfile.BadZipFile, KeyError, ValueError, OSError, EOFError, NotImplementedError) as e:
        if isinstance(e, FileNotFoundError):
            raise
        raise PolicyFolderError(path.parent, path.name, f"not an SB3 model (a zip holding policy.pth): {type(e).__name__}: {e}") from None


def save_network(path: str | os.PathLike, weights: NetworkWeights) -> Path:
    """Writes `weights` as an .npz that `np.load(allow_pickle=False)` reads, byte for byte the same
    for the same weights (fixed entry order and times), through a temporary file."""
    path = Path(path)
    entries: list[tuple[str, np.ndarray]] = [("format", np.array(NETWORK_FORMAT, dtype=np.int64)),
                                             ("activation", np.array(weights.activation)), ("source", np.array(weights.source))]
    for k, (w, b) in enumerate(weights.layers):
        entries += [(f"weight{k}", w), (f"bias{k}", b)]
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for key, arr in entries:
            raw = io.BytesIO()
            np.lib.format.write_array(raw, np.asarray(arr), allow_pickle=False)
            z.writestr(zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0)), raw.getvalue(), zipfile.ZIP_DEFLATED)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(buf.getvalue())
    os.replace(tmp, path)
    return path


def read_network(path: str | os.PathLike) -> NetworkWeights:
    """The weights `save_network` wrote, checked; `PolicyFolderError` naming the file for anything
    else (no pickle is read)."""
    path = Path(path)

    def bad(reason: str) -> PolicyFolderError:
        return PolicyFolderError(path.parent, path.name, reason)

    if path.stat().st_size > MAX_NETWORK_BYTES:
        raise bad(f"{path.stat().st_size} bytes: not a network (at most {MAX_NETWORK_BYTES})")
    raw = path.read_bytes()
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as z:
            if sum(i.file_size for i in z.infolist()) > MAX_NETWORK_BYTES:
                raise ValueError(f"more than {MAX_NETWORK_BYTES} bytes unpacked")
        with np.load(io.BytesIO(raw), allow_pickle=False) as npz:
            data = {k: npz[k] for k in npz.files}
    except Exception as e:  # not an archive, truncated, pickled arrays, ...
        raise bad(f"not a network (.npz): {type(e).__name__}: {e}") from None
    fmt = data.get("format")
    if fmt is None or fmt.shape != () or fmt.dtype.kind not in "iu" or int(fmt) != NETWORK_FORMAT:
        raise bad(f"format: expected {NETWORK_FORMAT}, got {fmt!r}")
    for key in ("activation", "source"):
        if key not in data or data[key].dtype.kind != "U" or data[key].shape != ():
            raise bad(f"{key}: expected a string")
    n = 0
    while f"weight{n}" in data:
        n += 1
    if n == 0 or any(f"bias{k}" not in data for k in range(n)):
        raise bad("expected weight0, bias0, ... (a bias per weight)")
    try:
        return NetworkWeights(tuple((data[f"weight{k}"], data[f"bias{k}"]) for k in range(n)), str(data["activation"]),
                              str(data["source"]))
    except (TypeError, ValueError) as e:
        raise bad(str(e)) from None
