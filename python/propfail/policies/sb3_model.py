"""An SB3 `model.zip` loaded without running code from it (needs the `train` extra).

SB3's format: a zip of `data` (JSON: the algorithm's settings; objects JSON cannot hold, such as
the spaces, the policy class, `policy_kwargs` and the schedules, are cloudpickled into it, base64)
and PyTorch state dicts (`policy.pth`, `policy.optimizer.pth`, `pytorch_variables.pth`).
`PPO.load` (stable_baselines3/common/save_util.py, `json_to_data`) unpickles each cloudpickled
entry with `cloudpickle.loads`, which runs whatever a crafted entry names; the `.pth` files go
through `torch.load(weights_only=True)`, PyTorch's restricted unpickler of tensors and plain data.
So a crafted model.zip can run code through `PPO.load` itself. `load_model` therefore unpickles
every cloudpickled entry first with `SafeUnpickler`, which builds only an allowlist of classes
(numpy arrays and dtypes, numpy's bit generators, gymnasium spaces, SB3's policies, feature
extractors, buffers, schedules, action noises and train frequencies, torch's layers, activations
and optimizers, `collections.deque`), and hands SB3 the results as `custom_objects`, so that SB3
unpickles nothing itself. An entry that names anything else is replaced by a neutral value where
only training reads it (the schedules, which older SB3 saved as closures, the buffers, the last
rollout), and is a `PolicyFolderError` otherwise; a stored `env` (an id SB3 would `gym.make`) is
dropped. The state dicts still load through `torch.load(weights_only=True)`: safe as far as
PyTorch's restricted unpickler is (torch >= 2.6, where CVE-2025-32434 is fixed).
"""

from __future__ import annotations

import base64
import binascii
import copy
import io
import json
import pickle
import zipfile
from pathlib import Path
from typing import Any

from gymnasium import spaces

from .paths import PolicyFolderError

__all__ = ["SafeUnpickler", "SB3_ALGOS", "TRAIN_EXTRA", "import_algorithms", "safe_custom_objects", "load_model"]

#: The SB3 algorithms a policy folder may name (its `config.yml`'s `algo`): trained by
#: `training/train.py` and flown by `load_policy`.
SB3_ALGOS = ("ppo", "sac", "td3", "recurrentppo")
#: The ones from sb3-contrib (the `train` extra has it), and where each lives.
CONTRIB_ALGOS = {"recurrentppo": "RecurrentPPO"}
#: What to install for a learned policy.
TRAIN_EXTRA = 'pip install "propfail[train]"'

#: The largest `data` entry read (a real one is some tens of kB).
MAX_DATA_BYTES = 1 << 26

#: Globals a model's pickled entries may name, exactly (module, name); numpy's `core` moved to
#: `_core` in numpy 2, and a pickle names the one it was written with.
_EXACT = {
    ("collections", "deque"), ("collections", "OrderedDict"), ("builtins", "slice"), ("builtins", "complex"),
    ("builtins", "set"), ("builtins", "frozenset"),
    ("numpy", "dtype"), ("numpy", "ndarray"),
    *((f"numpy.{core}.{mod}", name) for core in ("core", "_core")
      for mod, name in (("multiarray", "_reconstruct"), ("multiarray", "scalar"), ("numeric", "_frombuffer"))),
    ("numpy.random._pickle", "__generator_ctor"), ("numpy.random._pickle", "__bit_generator_ctor"),
    ("numpy.random._pickle", "__randomstate_ctor"), ("numpy.random.bit_generator", "SeedSequence"),
    ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence"), ("numpy.random._pcg64", "PCG64"),
    ("numpy.random._pcg64", "PCG64DXSM"), ("numpy.random._mt19937", "MT19937"), ("numpy.random._philox", "Philox"),
    ("numpy.random._sfc64", "SFC64"), ("numpy.random._generator", "Generator"), ("numpy.random.mtrand", "RandomState"),
}
#: numpy scalar types by name (`numpy.float64`, ...), which a pickle may name directly.
_NUMPY_TYPES = {"float16", "float32", "float64", "int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64", "bool_"}

#: Entries that only training reads, and what stands in for one that `SafeUnpickler` refuses
#: (a schedule that was a closure in older SB3, a custom buffer class).
NEUTRAL: dict[str, Any] = {"lr_schedule": None, "learning_rate": 0.0, "clip_range": 0.2, "clip_range_vf": None, "_last_obs": None,
           "_last_episode_starts": None, "_last_original_obs": None, "ep_info_buffer": None, "ep_success_buffer": None,
           "rollout_buffer_class": None, "rollout_buffer_kwargs": {}, "replay_buffer_class": None, "replay_buffer_kwargs": {},
           "action_noise": None, "exploration_schedule": None}


def _class_bases() -> dict[str, tuple[type, ...]]:
    """Module prefix -> the base classes a global found under it must derive from."""
    import torch
    from stable_baselines3.common import buffers, noise, policies, torch_layers, type_aliases, utils

    schedules = tuple(getattr(utils, n) for n in ("FloatSchedule", "ConstantSchedule", "LinearSchedule") if hasattr(utils, n))
    return {
        "gymnasium.spaces": (spaces.Space,),
        "stable_baselines3": (policies.BasePolicy, torch_layers.BaseFeaturesExtractor, buffers.BaseBuffer, noise.ActionNoise,
                              type_aliases.TrainFreq, type_aliases.TrainFrequencyUnit, *schedules),
        # sb3-contrib's policies (RecurrentPPO's) derive from SB3's
        "sb3_contrib": (policies.BasePolicy, torch_layers.BaseFeaturesExtractor, buffers.BaseBuffer),
        "torch.nn.modules": (torch.nn.Module,),
        "torch.optim": (torch.optim.Optimizer,),
    }


class SafeUnpickler(pickle.Unpickler):
    """A pickle reader that builds only the allowlisted classes (see the module's docstring);
    any other global is an `UnpicklingError` naming it, before anything of it is imported."""

    def __init__(self, file: Any, bases: dict[str, tuple[type, ...]] | None = None):
        super().__init__(file)
        self._bases = _class_bases() if bases is None else bases

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in _EXACT or (module == "numpy" and name in _NUMPY_TYPES):
            return super().find_class(module, name)
        for prefix, bases in self._bases.items():
            if (module == prefix or module.startswith(prefix + ".")) and name.isidentifier() and not name.startswith("_"):
                obj = super().find_class(module, name)
                if isinstance(obj, type) and issubclass(obj, bases):
                    return obj
        raise pickle.UnpicklingError(f"refused to load {module}.{name} (not a class a model holds)")

    def persistent_load(self, pid: Any) -> Any:
        raise pickle.UnpicklingError("refused a persistent id")


def safe_loads(raw: bytes, bases: dict[str, tuple[type, ...]] | None = None) -> Any:
    """`pickle.loads` through `SafeUnpickler`."""
    return SafeUnpickler(io.BytesIO(raw), bases).load()


def _read_data(path: Path) -> dict[str, Any]:
    """The `data` entry of an SB3 zip, as JSON."""
    def bad(reason: str) -> PolicyFolderError:
        return PolicyFolderError(path.parent, path.name, reason)

    try:
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
            if "data" not in names:
                raise bad(f"not an SB3 model: no 'data' entry (entries: {names[:8]})")
            if "policy.pth" not in names:
                raise bad(f"not an SB3 model: no 'policy.pth' entry (entries: {names[:8]})")
            if z.getinfo("data").file_size > MAX_DATA_BYTES:
                raise bad(f"'data' entry of {z.getinfo('data').file_size} bytes (at most {MAX_DATA_BYTES})")
            raw = z.read("data")
    except PolicyFolderError:
        raise
    except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, ValueError, NotImplementedError, RuntimeError) as e:
        raise bad(f"not an SB3 model (a zip archive): {type(e).__name__}: {e}") from None
    try:
        data = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise bad(f"'data' entry is not UTF-8 text (byte {e.start})") from None
    except json.JSONDecodeError as e:
        raise bad(f"'data' entry is not valid JSON: {e.msg} at line {e.lineno}, column {e.colno}") from None
    except RecursionError:
        raise bad("'data' entry nested too deeply") from None
    if not isinstance(data, dict):
        raise bad(f"'data' entry: expected a JSON object, got {type(data).__name__}")
    return data


def safe_custom_objects(path: str | Path) -> dict[str, Any]:
    """Every cloudpickled entry of the model's `data`, unpickled by `SafeUnpickler` (or its
    `NEUTRAL` stand-in), plus `env`: None (a stored env id would be `gym.make`'d), as SB3's
    `custom_objects`: with them SB3 unpickles nothing."""
    path = Path(path)
    data = _read_data(path)
    bases = _class_bases()
    out: dict[str, Any] = {"env": None}
    for key, item in data.items():
        if not (isinstance(item, dict) and ":serialized:" in item):
            continue
        try:
            raw = base64.b64decode(str(item[":serialized:"]).encode("ascii"), validate=True)
            out[key] = safe_loads(raw, bases)
        except (pickle.UnpicklingError, binascii.Error, UnicodeEncodeError, EOFError, ValueError, TypeError, AttributeError,
                KeyError, IndexError, ImportError, OverflowError, MemoryError, RecursionError) as e:
            if key not in NEUTRAL:
                raise PolicyFolderError(path.parent, path.name, f"entry {key!r} of 'data' cannot be loaded without running code "
                                        f"from the file ({type(e).__name__}: {e})") from None
            out[key] = copy.copy(NEUTRAL[key])
    return out


def import_algorithms(folder: Path) -> dict[str, Any]:
    """The algorithms of `SB3_ALGOS` by name (sb3-contrib's where it is installed), or an
    ImportError saying what to install."""
    try:
        return algorithm_classes()
    except ImportError as e:
        raise ImportError(f"the learned policy in {folder} needs stable-baselines3 and torch, which this install lacks "
                          f"({e}): {TRAIN_EXTRA}") from e


def algorithm_classes() -> dict[str, Any]:
    """SB3's algorithm classes by name, and sb3-contrib's (`CONTRIB_ALGOS`) where it is installed."""
    from stable_baselines3 import PPO, SAC, TD3

    out: dict[str, Any] = {"ppo": PPO, "sac": SAC, "td3": TD3}
    try:
        import sb3_contrib
    except ImportError:  # a folder of one of SB3's own algorithms still loads
        return out
    return {**out, **{algo: getattr(sb3_contrib, name) for algo, name in CONTRIB_ALGOS.items()}}


def load_model(path: str | Path, algo: str) -> Any:
    """The SB3 model of `algo` (one of `SB3_ALGOS`) in the zip `path`, on CPU, without running code
    from the file (`safe_custom_objects`); an archive SB3 cannot read is a `PolicyFolderError`."""
    path = Path(path)
    classes = import_algorithms(path.parent)
    if algo not in classes:
        raise ImportError(f"the learned policy in {path.parent} is a {algo} model, which needs sb3-contrib: {TRAIN_EXTRA}")
    custom = safe_custom_objects(path)
    try:
        return classes[algo].load(str(path), device="cpu", custom_objects=custom)
    except (MemoryError, KeyboardInterrupt):
        raise
    except Exception as e:  # SB3 asserts, KeyErrors, torch's errors on the state dicts, a zip's ...
        raise PolicyFolderError(path.parent, path.name, f"SB3 cannot load it as a {algo.upper()} model: "
                                f"{type(e).__name__}: {e}") from None
