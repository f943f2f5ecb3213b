"""Flying an export folder in the simulator (software in the loop): its C code built with the
machine's C compiler and called through ctypes (`CPolicy`), or its ONNX model on onnxruntime
(`OnnxPolicy`). Both take a batch of observations and keep one memory per env, with the
`predict(obs, episode_start=...)` of the package's policies, so the evaluation flies them as it
flies the Python policy."""

from __future__ import annotations

import ctypes
import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any, Sequence

import numpy as np

__all__ = ["CPolicy", "OnnxPolicy", "build_c", "C_FLAGS"]

#: The warnings the generated C must build without.
C_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")


def compiler() -> str:
    """The machine's C compiler ($CC, cc, gcc or clang)."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return name
    raise RuntimeError("no C compiler found (set CC, or install cc / gcc / clang)")


def build_c(folder: str | os.PathLike, out: str | os.PathLike, cc: str | None = None, flags: Sequence[str] = ("-O2",),
            extra: Sequence[str] = ()) -> Path:
    """Compiles the folder's `policy.c` (with `C_FLAGS` and `flags`) into the shared library `out`."""
    folder, out = Path(folder), Path(out)
    cmd = [cc or compiler(), *C_FLAGS, *flags, "-fPIC", "-shared", "-I", str(folder), str(folder / "policy.c"), *extra,
           "-o", str(out), "-lm"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{done.stderr}")
    return out


class _Batched:
    """One memory per env, restarted by `episode_start` (or `reset`)."""

    state_size: int

    def __init__(self, folder: str | os.PathLike):
        self.folder = Path(folder)
        self.info = json.loads((self.folder / "export.json").read_text())
        self.state_size = int(self.info["state_size"])
        self._state: np.ndarray | None = None
        self._fresh: np.ndarray | None = None

    def reset(self, mask: Any = None) -> None:
        if self._fresh is not None:
            self._fresh[:] = True if mask is None else np.asarray(mask, dtype=bool)

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True):
        """Actions (N, 4) for observations (N, obs_size) or (obs_size,), finite; checked before
        the memory changes (the C reads obs_size floats per row: a narrower array is refused)."""
        size = int(self.info["obs_size"])
        obs = np.asarray(obs)
        if obs.dtype.kind not in "fiu":
            raise TypeError(f"obs: expected numbers, got an array of {obs.dtype}")
        obs = np.ascontiguousarray(np.atleast_2d(obs.astype(np.float32)))
        if obs.ndim != 2 or obs.shape[1] != size or len(obs) == 0:
            raise ValueError(f"obs: expected shape (N, {size}) or ({size},), got {np.shape(obs)}")
        if not np.isfinite(obs).all():
            raise ValueError("obs: must be finite")
        n = len(obs)
        if episode_start is not None and np.size(episode_start) != n:
            raise ValueError(f"episode_start: expected {n} flags, got {np.size(episode_start)}")
        if self._state is None or len(self._state) != n:
            self._state = np.zeros((n, max(self.state_size, 1)), dtype=np.float32)
            self._fresh = np.ones(n, dtype=bool)
        assert self._fresh is not None
        if episode_start is not None:
            self._fresh |= np.asarray(episode_start, dtype=bool).reshape(n)
        actions = self._step(obs, self._fresh)
        self._fresh[:] = False
        return actions, state


class CPolicy(_Batched):
    """The folder's C code, built once (in a temporary folder) and called per env."""

    def __init__(self, folder: str | os.PathLike, cc: str | None = None, flags: Sequence[str] = ("-O2",)):
        super().__init__(folder)
        self._tmp = tempfile.TemporaryDirectory(prefix="propfail-export-")
        self.library = build_c(self.folder, Path(self._tmp.name) / "policy.so", cc=cc, flags=flags)
        self._lib = ctypes.CDLL(str(self.library))
        ptr = ctypes.POINTER(ctypes.c_float)
        self._lib.propfail_policy_init.argtypes = [ptr]
        self._lib.propfail_policy_step.argtypes = [ptr, ptr, ptr]

    def _step(self, obs: np.ndarray, fresh: np.ndarray) -> np.ndarray:
        assert self._state is not None
        out = np.zeros((len(obs), int(self.info["action_size"])), dtype=np.float32)
        ptr = ctypes.POINTER(ctypes.c_float)
        width = self._state.shape[1] * 4
        base = self._state.ctypes.data
        for i in range(len(obs)):
            s = ctypes.cast(base + i * width, ptr)
            if fresh[i]:
                self._lib.propfail_policy_init(s)
            self._lib.propfail_policy_step(s, obs[i].ctypes.data_as(ptr), out[i].ctypes.data_as(ptr))
        return out


class OnnxPolicy(_Batched):
    """The folder's ONNX model on onnxruntime (CPU), the whole batch per call."""

    def __init__(self, folder: str | os.PathLike):
        try:
            import onnxruntime as ort
        except ImportError:
            raise ImportError("flying an ONNX export needs onnxruntime: pip install \"propfail[export]\"") from None

        super().__init__(folder)
        options = ort.SessionOptions()
        options.intra_op_num_threads = 1
        options.inter_op_num_threads = 1
        self._session = ort.InferenceSession(str(self.folder / "policy.onnx"), options, providers=["CPUExecutionProvider"])

    def _step(self, obs: np.ndarray, fresh: np.ndarray) -> np.ndarray:
        assert self._state is not None
        state = self._state[:, :self.state_size]
        action, nxt = self._session.run(["action", "next_state"], {
            "obs": obs, "state": np.ascontiguousarray(state), "start": fresh.astype(np.float32)[:, None]})
        self._state[:, :self.state_size] = nxt
        return np.asarray(action, dtype=np.float32)
