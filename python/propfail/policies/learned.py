"""The shipped SB3 policies (needs the `train` extra: stable-baselines3 and torch, at load time).

A policy folder (`policies/shipped/<EnvName>/`, or any run folder written by `training/train.py`)
holds `model.zip` (the SB3 model), `vecnormalize.pkl` (the observation normalisation statistics
of training), `config.yml` (algorithm, hyperparameters, env kwargs), `command.txt` and
`summary.json`; `propfail.policies.load_policy` reads it.
`LearnedPolicy.predict` applies the observation normalisation itself, so it takes raw env
observations.
"""

from __future__ import annotations

import math
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._layout import OBS
from .. import _arguments as arguments
from .base import EnvMemory, Policy
from .features import HistoryFeatures
from .handover import LatchedHandover
from .lqr import LqrPolicy
from .observation import _numbers, as_obs_batch, episode_mask, up_in_body
from ..envs import build_config

__all__ = ["ObsNormalizer", "ResidualLqr", "LearnedPolicy"]


@dataclass(frozen=True)
class ObsNormalizer:
    """SB3 `VecNormalize`'s observation transform: clip((obs - mean) / sqrt(var + eps), +-clip)."""

    mean: np.ndarray
    var: np.ndarray
    clip_obs: float
    epsilon: float
    enabled: bool = True

    @classmethod
    def from_pickle(cls, path: str | Path) -> "ObsNormalizer":
        """Reads the statistics out of a saved `VecNormalize` (no env needed)."""
        with open(path, "rb") as f:
            vn = pickle.load(f)
        rms = vn.obs_rms
        return cls(
            mean=np.asarray(rms.mean, dtype=np.float64),
            var=np.asarray(rms.var, dtype=np.float64),
            clip_obs=float(vn.clip_obs),
            epsilon=float(vn.epsilon),
            enabled=bool(getattr(vn, "norm_obs", True)),
        )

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


class LearnedPolicy(Policy):
    """A trained SB3 model plus its observation normalisation, with `LqrPolicy`'s call shape.

    With `config["residual"]` (e.g. `{"base": "lqr", "scale": 2.0}`) the model outputs a
    correction to the paper's LQR (`ResidualLqr`); the LQR keeps memory per env, so pass
    `episode_start` (bool (N,)) as SB3's `evaluate_policy` does, or call `reset()` between
    episodes, exactly as with `LqrPolicy`. SB3's recurrent `state` and `episode_start` go to
    the model's own `predict`, so a recurrent model keeps its hidden state there.
    """

    def __init__(self, model: Any, normalizer: ObsNormalizer, config: dict[str, Any], path: Path):
        super().__init__()
        self.model = model
        self.normalizer = normalizer
        self.config = config
        self.path = path
        self.env_id: str = config.get("env_id", "")
        self.algo: str = config.get("algo", "")
        res = config.get("residual")
        self.residual: ResidualLqr | None = None
        if res:
            if res.get("base", "lqr") != "lqr":
                raise ValueError(f"config residual.base: only 'lqr' is known, got {res.get('base')!r}")
            self.residual = ResidualLqr(config["env_kwargs"], scale=res.get("scale", 2.0), handover=res.get("handover"),
                                        **(res.get("lqr_options") or {}))
        #: The network's input map (`config["features"]`, e.g. `{"kind": "history", ...}`), or None:
        #: the normalised observation itself.
        self.features: HistoryFeatures | None = None
        feats = config.get("features")
        if feats:
            feats = dict(feats)
            if feats.pop("kind", "history") != "history":
                raise ValueError(f"config features.kind: only 'history' is known, got {config['features'].get('kind')!r}")
            self.features = HistoryFeatures(build_config(**config.get("env_kwargs", {})).control_hz, **feats)

    def with_handover(self, handover: dict[str, float] | None) -> "LearnedPolicy":
        """The same model and normalisation with another hand-over to the plain LQR (None: none);
        a residual policy only."""
        if self.residual is None:
            raise ValueError(f"handover: {self.path} is not a residual policy")
        residual = {**self.config["residual"], "handover": None if handover is None else dict(handover)}
        return LearnedPolicy(self.model, self.normalizer, {**self.config, "residual": residual}, self.path)

    def _allocate(self, n: int) -> None:
        if self.residual is not None:
            self.residual.start(n)
        if self.features is not None:
            self.features.start(n)

    def _restart(self, mask: np.ndarray) -> None:
        if self.residual is not None:
            self.residual.reset(mask)
        if self.features is not None:
            self.features.reset(mask)

    def _check_obs(self, obs: np.ndarray) -> None:
        if self.residual is not None:
            self.residual.lqr._check_obs(obs)

    def _act(self, obs: np.ndarray, state: Any, starts: np.ndarray, deterministic: bool):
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

    def __repr__(self) -> str:
        return f"LearnedPolicy(env_id={self.env_id!r}, algo={self.algo!r}, path={str(self.path)!r})"
