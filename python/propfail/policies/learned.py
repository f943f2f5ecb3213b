"""The shipped trained policies: a network, its observation normalisation and its action map.

A policy folder (`policies/shipped/<EnvName>/`, or any run folder written by `training/train.py`)
holds `network.npz` (the actor's float32 weights, `propfail.policies.network`; what flies),
`model.zip` (the SB3 model: the training record, which `PPO.load` reads), `vecnormalize.npz` (the
observation normalisation statistics of training, plain arrays: `NORM_FILE`), `config.yml`
(algorithm, hyperparameters, env kwargs), `command.txt` and `summary.json`;
`propfail.policies.load_policy` reads it. With `network.npz` the whole decision (feature map,
normalisation, network, clip) runs in the core (`propfail._core.control.NetworkPolicy`) and needs
no torch; a folder without it flies through SB3 (the `train` extra). A run folder also holds
SB3's own `vecnormalize.pkl` (to continue training), which is a pickle: loading it runs code from
the file, so `load_policy` reads it only when told (`allow_pickle=True`).
`LearnedPolicy.predict` applies the observation normalisation itself, so it takes raw env
observations.
"""

from __future__ import annotations

import io
import math
import os
import pickle
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._core import control as _control
from .._layout import OBS
from .. import _arguments as arguments
from .base import EnvMemory, Policy
from .features import HistoryFeatures
from .handover import LatchedHandover
from .lqr import LqrPolicy
from .network import NetworkWeights
from .observation import _numbers, as_obs_batch, episode_mask, up_in_body
from .paths import PolicyFolderError, folder_env
from .sb3_model import load_model
from .spinup import SpinUpSchedule, SpinUpPolicy
from ..envs import build_config

__all__ = ["ObsNormalizer", "ResidualLqr", "ResidualSpinUp", "LearnedPolicy", "NORM_FILE", "NORM_PICKLE", "norm_stats", "save_norm_stats",
           "read_norm_stats", "check_norm_stats", "read_normalizer"]

#: The normalisation statistics of a policy folder, without pickle (`save_norm_stats`).
NORM_FILE = "vecnormalize.npz"
#: SB3's `VecNormalize.save` of a run folder (a pickle).
NORM_PICKLE = "vecnormalize.pkl"

#: What `NORM_FILE` holds: SB3 `VecNormalize`'s statistics and settings, each a float64 array
#: (the scalars 0-d), the two switches bool. `obs_*` normalise the observations (what
#: `ObsNormalizer` uses); `ret_*`, `gamma` and `clip_reward` are the return statistics that
#: continuing a training run needs.
NORM_FLOATS = ("obs_mean", "obs_var", "obs_count", "ret_mean", "ret_var", "ret_count", "clip_obs", "clip_reward", "gamma", "epsilon")
NORM_BOOLS = ("norm_obs", "norm_reward")
#: The format of `NORM_FILE` (its `format` entry).
NORM_FORMAT = 1


def norm_stats(vn: Any) -> dict[str, np.ndarray]:
    """The statistics of an SB3 `VecNormalize` (or anything with its attributes) as `NORM_FILE`
    holds them: the same float64 numbers, bit for bit."""
    return {
        "format": np.array(NORM_FORMAT, dtype=np.int64),
        "obs_mean": np.array(vn.obs_rms.mean, dtype=np.float64), "obs_var": np.array(vn.obs_rms.var, dtype=np.float64),
        "obs_count": np.array(vn.obs_rms.count, dtype=np.float64),
        "ret_mean": np.array(vn.ret_rms.mean, dtype=np.float64), "ret_var": np.array(vn.ret_rms.var, dtype=np.float64),
        "ret_count": np.array(vn.ret_rms.count, dtype=np.float64),
        "clip_obs": np.array(vn.clip_obs, dtype=np.float64), "clip_reward": np.array(vn.clip_reward, dtype=np.float64),
        "gamma": np.array(vn.gamma, dtype=np.float64), "epsilon": np.array(vn.epsilon, dtype=np.float64),
        "norm_obs": np.array(bool(getattr(vn, "norm_obs", True))), "norm_reward": np.array(bool(getattr(vn, "norm_reward", True))),
    }


def save_norm_stats(path: str | os.PathLike, stats: dict[str, np.ndarray]) -> Path:
    """Writes `stats` (`norm_stats`) as an .npz that `np.load(allow_pickle=False)` reads, byte for
    byte the same for the same numbers (fixed entry order and times), through a temporary file."""
    path = Path(path)
    check_norm_stats(stats, path)  # what is written is what loads
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for key in ("format", *NORM_FLOATS, *NORM_BOOLS):
            arr = io.BytesIO()
            np.lib.format.write_array(arr, np.asarray(stats[key]), allow_pickle=False)
            z.writestr(zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0)), arr.getvalue(), zipfile.ZIP_DEFLATED)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(buf.getvalue())
    os.replace(tmp, path)
    return path


def check_norm_stats(data: Any, path: Path) -> dict[str, np.ndarray]:
    """The entries of `NORM_FILE` checked (`PolicyFolderError` naming `path` otherwise): every key,
    float64 / bool of the right shapes, the observation statistics finite with variances >= 0."""
    def bad(reason: str) -> PolicyFolderError:
        return PolicyFolderError(path.parent, path.name, reason)

    missing = [k for k in ("format", *NORM_FLOATS, *NORM_BOOLS) if k not in data]
    if missing:
        raise bad(f"not normalisation statistics: missing {', '.join(missing)}")
    out = {k: np.asarray(data[k]) for k in ("format", *NORM_FLOATS, *NORM_BOOLS)}
    if out["format"].shape != () or out["format"].dtype.kind not in "iu" or int(out["format"]) != NORM_FORMAT:
        raise bad(f"format: expected {NORM_FORMAT}, got {out['format']!r}")
    for k in NORM_FLOATS:
        if out[k].dtype != np.float64:
            raise bad(f"{k}: expected float64 numbers, got dtype {out[k].dtype}")
    for k in NORM_BOOLS:
        if out[k].dtype != np.bool_ or out[k].shape != ():
            raise bad(f"{k}: expected one bool, got {out[k].dtype} of shape {out[k].shape}")
    mean, var = out["obs_mean"], out["obs_var"]
    if mean.ndim != 1 or mean.size == 0 or var.shape != mean.shape:
        raise bad(f"obs_mean, obs_var: expected two vectors of the same length, got shapes {mean.shape} and {var.shape}")
    scalars = [k for k in NORM_FLOATS if k not in ("obs_mean", "obs_var", "ret_mean", "ret_var")]
    for k in scalars:
        if out[k].shape != ():
            raise bad(f"{k}: expected one number, got shape {out[k].shape}")
    if out["ret_mean"].shape != out["ret_var"].shape:
        raise bad(f"ret_mean, ret_var: expected the same shape, got {out['ret_mean'].shape} and {out['ret_var'].shape}")
    for k in ("obs_count", "ret_mean", "ret_var", "ret_count", "gamma", "clip_reward"):
        if np.isnan(out[k]).any() or (k != "clip_reward" and not np.isfinite(out[k]).all()):
            raise bad(f"{k}: must be {'a number' if k == 'clip_reward' else 'finite'}, got {out[k].tolist()!r}"[:300])
    try:
        ObsNormalizer(mean=mean, var=var, clip_obs=float(out["clip_obs"]), epsilon=float(out["epsilon"]),
                      enabled=bool(out["norm_obs"]))
    except (TypeError, ValueError) as e:
        raise bad(str(e)) from None
    return out


#: The largest `NORM_FILE` read, packed and unpacked (a real one is a few kB).
MAX_NORM_BYTES = 1 << 24


def read_norm_stats(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The statistics `save_norm_stats` wrote, checked (`check_norm_stats`); no pickle is read
    (an object array in the file is a `PolicyFolderError`)."""
    path = Path(path)
    if path.stat().st_size > MAX_NORM_BYTES:  # (a missing file stays a FileNotFoundError)
        raise PolicyFolderError(path.parent, path.name, f"{path.stat().st_size} bytes: not normalisation statistics "
                                f"(at most {MAX_NORM_BYTES})")
    raw = path.read_bytes()
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as z:
            unpacked = sum(i.file_size for i in z.infolist())
        if unpacked > MAX_NORM_BYTES:
            raise ValueError(f"{unpacked} bytes unpacked (at most {MAX_NORM_BYTES})")
        with np.load(io.BytesIO(raw), allow_pickle=False) as npz:
            data = {k: npz[k] for k in npz.files}
    except Exception as e:  # not an archive, a truncated one, pickled arrays, ...
        raise PolicyFolderError(path.parent, path.name, f"not normalisation statistics (.npz): {type(e).__name__}: {e}") from None
    return check_norm_stats(data, path)


def read_normalizer(folder: str | os.PathLike, allow_pickle: bool = False) -> "ObsNormalizer":
    """The observation normalisation of a policy folder: its `NORM_FILE`; where it holds only
    `NORM_PICKLE`, that pickle with `allow_pickle=True` (which runs code from the file), else a
    `PolicyFolderError` saying so. Neither: FileNotFoundError."""
    folder = Path(folder)
    if (folder / NORM_FILE).is_file():
        return ObsNormalizer.from_stats(read_norm_stats(folder / NORM_FILE))
    if (folder / NORM_PICKLE).is_file():
        return ObsNormalizer.from_pickle(folder / NORM_PICKLE, allow_pickle=allow_pickle)
    raise FileNotFoundError(f"no normalisation statistics in {folder} (missing {NORM_FILE})")


@dataclass(frozen=True)
class ObsNormalizer:
    """SB3 `VecNormalize`'s observation transform: clip((obs - mean) / sqrt(var + eps), +-clip).

    `mean` and `var` are vectors of one length, finite, `var + epsilon > 0`; `clip_obs` > 0."""

    mean: np.ndarray
    var: np.ndarray
    clip_obs: float
    epsilon: float
    enabled: bool = True

    def __post_init__(self) -> None:
        for name in ("mean", "var"):
            x = getattr(self, name)
            if not isinstance(x, np.ndarray) or x.dtype.kind != "f":
                raise TypeError(f"{name}: expected a numpy array of floats, got {type(x).__name__}"
                                + (f" of {x.dtype}" if isinstance(x, np.ndarray) else ""))
            if x.ndim != 1 or x.size == 0:
                raise ValueError(f"{name}: expected a vector (one number per observation entry), got shape {x.shape}")
            if not np.isfinite(x).all():
                raise ValueError(f"{name}: must be finite, got {np.count_nonzero(~np.isfinite(x))} non-finite entries")
        if self.var.shape != self.mean.shape:
            raise ValueError(f"var: expected the shape of mean {self.mean.shape}, got {self.var.shape}")
        if (self.var < 0).any():
            raise ValueError(f"var: must be >= 0, got min {float(self.var.min())!r}")
        clip = arguments.real_number("clip_obs", self.clip_obs)
        eps = arguments.real_number("epsilon", self.epsilon)
        if not (clip > 0.0):
            raise ValueError(f"clip_obs: must be > 0, got {self.clip_obs!r}")
        if not (math.isfinite(eps) and eps >= 0.0):
            raise ValueError(f"epsilon: must be finite and >= 0, got {self.epsilon!r}")
        if not (self.var + eps > 0).all():
            raise ValueError("var, epsilon: var + epsilon must be > 0 (the scale divides by its square root)")
        arguments.flag("enabled", self.enabled)

    @property
    def size(self) -> int:
        """The length of the observations it normalises."""
        return int(self.mean.shape[0])

    @classmethod
    def from_stats(cls, stats: dict[str, np.ndarray]) -> "ObsNormalizer":
        """From `norm_stats` / `read_norm_stats` arrays."""
        return cls(mean=np.asarray(stats["obs_mean"], dtype=np.float64), var=np.asarray(stats["obs_var"], dtype=np.float64),
                   clip_obs=float(stats["clip_obs"]), epsilon=float(stats["epsilon"]), enabled=bool(stats["norm_obs"]))

    @classmethod
    def from_npz(cls, path: str | os.PathLike) -> "ObsNormalizer":
        """From a `NORM_FILE` (`save_norm_stats`); reads no pickle."""
        return cls.from_stats(read_norm_stats(path))

    @classmethod
    def from_pickle(cls, path: str | os.PathLike, allow_pickle: bool = False) -> "ObsNormalizer":
        """Reads the statistics out of a saved `VecNormalize` (SB3's `vecnormalize.pkl`; no env
        needed). A pickle runs code from the file as it loads: pass `allow_pickle=True` only for a
        file you trust (your own run's); otherwise this raises `PolicyFolderError`. Convert a
        trusted one to `NORM_FILE` once (`python -m propfail.training.convert_vecnormalize`)."""
        path = Path(path)
        if allow_pickle is not True:
            raise PolicyFolderError(path.parent, path.name, f"a pickle, and loading it runs code from the file: {NORM_FILE} "
                                    "holds the statistics without; pass allow_pickle=True only if you trust the file, or "
                                    "convert it once with `python -m propfail.training.convert_vecnormalize FOLDER`")
        with open(path, "rb") as f:
            try:
                vn = pickle.load(f)
                stats = norm_stats(vn)
            except Exception as e:  # a trusted file that is still not a VecNormalize
                raise PolicyFolderError(path.parent, path.name, f"not a saved VecNormalize: {type(e).__name__}: {e}") from None
        return cls.from_stats(check_norm_stats(stats, path))

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if not self.enabled:
            return obs.astype(np.float32)
        out = np.clip((obs - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip_obs, self.clip_obs)
        return out.astype(np.float32)


#: The hand-over settings and their defaults (s, rad/s, -, m/s).
HANDOVER_DEFAULTS = {"hold_s": 0.5, "min_yaw_rate": 20.0, "min_up": 0.8, "max_speed": float("inf")}


def _handover(handover: Any) -> dict[str, float] | None:
    """The hand-over settings checked: None / {} (none), or a dict of known keys with real values
    (`hold_s` finite >= 0, `min_yaw_rate` / `min_up` finite, `max_speed` >= 0, inf allowed)."""
    if handover is None:
        return None
    if not isinstance(handover, dict):
        raise TypeError(f"handover: expected a dict of {sorted(HANDOVER_DEFAULTS)} or None, got {type(handover).__name__}")
    unknown = sorted(set(handover) - set(HANDOVER_DEFAULTS), key=str)
    if unknown:
        raise ValueError(f"handover: unknown settings {unknown}; known: {sorted(HANDOVER_DEFAULTS)}")
    out = {}
    for k, v in handover.items():
        x = arguments.real_number(f"handover.{k}", v)
        ok = (x >= 0.0 and not math.isnan(x)) if k == "max_speed" else (math.isfinite(x) and (k != "hold_s" or x >= 0.0))
        if not ok:
            raise ValueError(f"handover.{k}: out of range, got {v!r}")
        out[k] = x
    return out or None


class ResidualLqr(EnvMemory):
    """The action map of a residual policy: env action = clip(LQR action + scale * a, -1, 1),
    with the paper's LQR (`LqrPolicy`) for the env's vehicle, lost set and control rate. The LQR
    holds memory (outer-loop filter, spin-up state) per env: pass `episode_start` or call
    `reset(mask)` at episode starts. Used both in training (`propfail.training.wrappers`) and
    by `LearnedPolicy`, so the two apply exactly the same map."""

    def __init__(self, env_kwargs: dict[str, Any], scale: float = 2.0, handover: dict[str, float] | None = None, **lqr_options: Any):
        super().__init__()
        if not isinstance(env_kwargs, dict):
            raise TypeError(f"env_kwargs: expected a dict of env keyword arguments, got {type(env_kwargs).__name__}")
        cfg = build_config(**env_kwargs)
        self.scale = arguments.real_number("scale", scale)
        if not (math.isfinite(self.scale) and self.scale >= 0.0):
            raise ValueError(f"scale: must be finite and >= 0, got {scale!r}")
        self.lqr = LqrPolicy(cfg.vehicle, cfg.lost, cfg.control_hz, **lqr_options)
        #: Optional hand-over to the plain LQR (latched per episode) once the vehicle has been
        #: in the LQR's basin for `hold_s`: body yaw rate >= `min_yaw_rate` (rad/s), vertical
        #: component of the body z axis >= `min_up`, speed <= `max_speed` (m/s).
        self.handover = _handover(handover)
        hold = 0.0 if not self.handover else self.handover.get("hold_s", HANDOVER_DEFAULTS["hold_s"]) * cfg.control_hz
        self._hold_steps = 0 if not self.handover else max(1, int(round(min(hold, 2.0 ** 62))))
        self._latch = LatchedHandover()

    def _allocate(self, n: int) -> None:
        self.lqr.start(n)
        self._latch.start(n)

    def _restart(self, mask: np.ndarray) -> None:
        self.lqr.reset(mask)
        self._latch.reset(mask)

    def handover_settings(self) -> tuple[int, float, float, float] | None:
        """The hand-over as the core takes it: (hold steps, min_yaw_rate, min_up, max_speed), the
        defaults filled in; None without a hand-over."""
        if not self.handover:
            return None
        d = {**HANDOVER_DEFAULTS, **self.handover}
        return (self._hold_steps, d["min_yaw_rate"], d["min_up"], d["max_speed"])

    @property
    def handed_over(self) -> np.ndarray:
        """Which envs fly on the plain LQR now (always all False without `handover`)."""
        return self._latch.latched

    def _in_basin(self, obs: np.ndarray) -> np.ndarray:
        h = self.handover
        assert h is not None
        yaw_rate = obs[:, OBS["rates"]][:, 2]
        up = up_in_body(obs)[:, 2]
        speed = np.linalg.norm(obs[:, OBS["vel"]], axis=1)
        return ((yaw_rate >= float(h.get("min_yaw_rate", 20.0))) & (up >= float(h.get("min_up", 0.8)))
                & (speed <= float(h.get("max_speed", np.inf))))

    def __call__(self, obs: Any, residual: Any, episode_start: Any = None) -> np.ndarray:
        """obs (N, 26) raw, residual (N, 4) in [-1, 1] -> env actions (N, 4) float32."""
        with self._busy():
            return self._call(obs, residual, episode_start)

    def _call(self, obs: Any, residual: Any, episode_start: Any) -> np.ndarray:
        obs, _ = as_obs_batch(obs)
        raw = _numbers("residual", residual)
        if raw.shape != (len(obs), 4):
            raise ValueError(f"residual: expected shape ({len(obs)}, 4), got {raw.shape}")
        if not np.isfinite(raw).all():
            raise ValueError("residual: must be finite")
        res = self.scale * raw.astype(np.float32)
        # everything checked before the memory (the LQR's, the latch) changes
        episode_mask(episode_start, len(obs))
        self.lqr._check_obs(obs)
        self.begin(len(obs), episode_start)
        base, _ = self.lqr.predict(obs)
        if self.handover:
            latched = self._latch.update(self._in_basin(obs), self._hold_steps)
            res = np.where(latched[:, None], 0.0, res)
        return np.clip(np.asarray(base, dtype=np.float32) + res, -1.0, 1.0)


#: The file of a residual-on-schedule folder that holds its base schedule (`ResidualSpinUp`).
BASE_SCHEDULE_FILE = "base_schedule.json"


class ResidualSpinUp(EnvMemory):
    """The action map of a network trained as a correction to a three-lost spin-up schedule:
    env action = clip(schedule + `scale` * a, -1, 1) until the schedule hands over to its LQR,
    then the schedule (its LQR and hold) alone. The schedule is the folder's own copy
    (`BASE_SCHEDULE_FILE`, the one the network was trained on), flown on the env's vehicle and
    rate; it keeps memory per env (phase, readings, the hand-over latch), so pass `episode_start`.
    Used both in training (`propfail.training.imitation`) and by `LearnedPolicy`."""

    def __init__(self, schedule: SpinUpSchedule, vehicle: Any, control_hz: float, scale: float = 2.0):
        super().__init__()
        if not isinstance(schedule, SpinUpSchedule):
            raise TypeError(f"schedule: expected a SpinUpSchedule, got {type(schedule).__name__}")
        self.scale = arguments.real_number("scale", scale)
        if not (math.isfinite(self.scale) and self.scale > 0.0):
            raise ValueError(f"scale: must be finite and > 0, got {scale!r}")
        self.base = SpinUpPolicy(schedule, vehicle, control_hz)

    def _allocate(self, n: int) -> None:
        pass  # the base schedule starts its own memory on its first call

    def _restart(self, mask: np.ndarray) -> None:
        pass  # ... and restarts it from `episode_start`

    def base_action(self, obs: np.ndarray, episode_start: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """The schedule's actions (N, 4) for raw obs (N, 26) and which envs it has handed over."""
        b, _ = self.base.predict(obs, episode_start=episode_start)
        return np.asarray(b, dtype=np.float32), self.base.handed_over

    def combine(self, base: np.ndarray, handed_over: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """The env actions from the base's and the network's (both (N, 4))."""
        flown = np.clip(base + self.scale * np.asarray(residual, dtype=np.float32), -1.0, 1.0)
        return np.where(handed_over[:, None], base, flown).astype(np.float32)

    def label(self, expert: np.ndarray, base: np.ndarray) -> np.ndarray:
        """The network's target for an expert's action: (expert - base) / scale in [-1, 1]."""
        return np.clip((np.asarray(expert, dtype=np.float32) - base) / self.scale, -1.0, 1.0)


class LearnedPolicy(Policy):
    """A trained network plus its observation normalisation, with `LqrPolicy`'s call shape.

    `network` (`NetworkWeights`, from the folder's `network.npz`): the deterministic action runs
    in the core, torch-free; `model` (the SB3 model) is read from `model.zip` on first use where
    something needs it (a stochastic action, a recurrent or non-MLP policy, `PPO`'s own methods),
    or given. With `config["residual"]` (e.g. `{"base": "lqr", "scale": 2.0}`) the network
    outputs a correction to the paper's LQR (`ResidualLqr`); the LQR keeps memory per env, so pass
    `episode_start` (bool (N,)) as SB3's `evaluate_policy` does, or call `reset()` between
    episodes, exactly as with `LqrPolicy`. SB3's recurrent `state` and `episode_start` go to
    the model's own `predict`, so a recurrent model keeps its hidden state there.
    """

    def __init__(self, model: Any, normalizer: ObsNormalizer, config: dict[str, Any], path: Path,
                 network: NetworkWeights | None = None):
        super().__init__()
        if model is None and network is None:
            raise ValueError("LearnedPolicy: needs a model or a network")
        if network is not None and not isinstance(network, NetworkWeights):
            raise TypeError(f"network: expected NetworkWeights, got {type(network).__name__}")
        self._model = model
        self.network = network
        self.normalizer = normalizer
        self.config = config
        self.path = path
        self.env_id: str = config.get("env_id", "")
        self.algo: str = config.get("algo", "")
        res = config.get("residual")
        self.residual: ResidualLqr | None = None
        #: With `config["residual"]["base"] == "spin-up"`: the correction to the folder's schedule.
        self.spin_up_residual: ResidualSpinUp | None = None
        if res:
            if res.get("base", "lqr") == "spin-up":
                # flown on the task's nominal vehicle, as the schedule's own folder flies it
                env = folder_env(path, config, self.env_id)
                try:
                    task = env.unwrapped.config
                finally:
                    env.close()
                self.spin_up_residual = ResidualSpinUp(SpinUpSchedule.load(path / BASE_SCHEDULE_FILE), task.vehicle, task.control_hz,
                                                       scale=res.get("scale", 2.0))
            elif res.get("base", "lqr") != "lqr":
                raise ValueError(f"config residual.base: 'lqr' or 'spin-up', got {res.get('base')!r}")
            else:
                self.residual = ResidualLqr(config["env_kwargs"], scale=res.get("scale", 2.0), handover=res.get("handover"),
                                            **(res.get("lqr_options") or {}))
        #: The network's input map (`config["features"]`, e.g. `{"kind": "history", ...}`), or None:
        #: the normalised observation itself.
        self.features: HistoryFeatures | None = None
        control_hz = build_config(**config.get("env_kwargs", {})).control_hz
        self._control_dt = 1.0 / control_hz
        feats = config.get("features")
        if feats:
            feats = dict(feats)
            if feats.pop("kind", "history") != "history":
                raise ValueError(f"config features.kind: only 'history' is known, got {config['features'].get('kind')!r}")
            self.features = HistoryFeatures(control_hz, **feats)
        self._net: Any = None

    @property
    def model(self) -> Any:
        """The SB3 model (`model.zip`), read on first use (needs the `train` extra)."""
        if self._model is None:
            self._model = load_model(self.path / "model.zip", self.algo.lower() or "ppo")
        return self._model

    def _new_core(self, n: int) -> Any:
        assert self.network is not None
        nm = self.normalizer
        residual = None
        if self.residual is not None:
            r = self.residual
            residual = (r.lqr._controller, r.scale, r.handover_settings())
        return _control.NetworkPolicy(self.network.core_layers(), self.network.activation, np.asarray(nm.mean, dtype=np.float64),
                                      np.asarray(nm.var, dtype=np.float64), float(nm.clip_obs), float(nm.epsilon), bool(nm.enabled), n,
                                      self._control_dt, None if self.features is None else self.features.settings_all(), residual)

    def with_handover(self, handover: dict[str, float] | None) -> "LearnedPolicy":
        """The same model and normalisation with another hand-over to the plain LQR (None: none);
        a residual policy only."""
        if self.residual is None:
            raise ValueError(f"handover: {self.path} is not a residual policy")
        residual = {**self.config["residual"], "handover": None if handover is None else dict(handover)}
        return LearnedPolicy(self._model, self.normalizer, {**self.config, "residual": residual}, self.path, self.network)

    def _allocate(self, n: int) -> None:
        if self.network is not None:  # the core holds every part's memory
            self._net = self._new_core(n)
            return
        if self.residual is not None:
            self.residual.start(n)
        if self.features is not None:
            self.features.start(n)

    def _restart(self, mask: np.ndarray) -> None:
        if self._net is not None:
            self._net.reset(np.ascontiguousarray(mask, dtype=bool))
            return
        if self.residual is not None:
            self.residual.reset(mask)
        if self.features is not None:
            self.features.reset(mask)

    def _check_obs(self, obs: np.ndarray) -> None:
        if self.residual is not None:
            self.residual.lqr._check_obs(obs)

    def _act(self, obs: np.ndarray, state: Any, starts: np.ndarray, deterministic: bool):
        if self.spin_up_residual is not None:
            base, handed_over = self.spin_up_residual.base_action(obs, episode_start=starts)
            actions, state = self._network_act(obs, state, starts, deterministic)
            return self.spin_up_residual.combine(base, handed_over, actions), state
        return self._network_act(obs, state, starts, deterministic)

    def _network_act(self, obs: np.ndarray, state: Any, starts: np.ndarray, deterministic: bool):
        if self._net is not None:  # the whole decision in the core, the residual's LQR included
            o = np.ascontiguousarray(obs, dtype=np.float32)
            if deterministic:
                return self._net.act(o), state
            # sampled from the trained distribution: the same inputs and action map, SB3's sampling
            actions, state = self.model.predict(self._net.inputs(o), state=state, episode_start=starts, deterministic=False)
            return self._net.finish(o, np.ascontiguousarray(actions, dtype=np.float32)), state
        else:
            x = obs if self.features is None else self.features(obs)
            actions, state = self.model.predict(self.normalizer(x), state=state, episode_start=starts, deterministic=deterministic)
            actions = np.asarray(actions, dtype=np.float32)
            if actions.shape != (len(obs), 4) or not np.isfinite(actions).all():
                raise RuntimeError(f"model: {self.path} gave actions of shape {actions.shape} that are not all finite / (N, 4); "
                                   "a model with non-finite weights?")
            actions = np.clip(actions, -1.0, 1.0)
        if self.residual is not None:
            actions = self.residual(obs, actions)
        return actions, state

    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        net = state.pop("_net", None)  # a core object: rebuilt on load with its memory
        state["_net_memory"] = None if net is None else np.array(net.memory(), dtype=np.float64)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        memory = state.pop("_net_memory", None)
        super().__setstate__(state)
        self._net = None
        if memory is not None and self._n is not None:
            self._net = self._new_core(self._n)
            self._net.set_memory(memory.tolist())

    def __repr__(self) -> str:
        return f"LearnedPolicy(env_id={self.env_id!r}, algo={self.algo!r}, path={str(self.path)!r})"
