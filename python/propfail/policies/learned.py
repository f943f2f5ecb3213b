"""Shipped learned policies (needs the `train` extra: stable-baselines3 and torch).

A policy folder (`policies/<EnvName>/` in the repository, or any run folder written by
`training/train.py`) holds `model.zip` (the SB3 model), `vecnormalize.pkl` (the observation
normalisation statistics of training), `config.yml` (algorithm, hyperparameters, env kwargs),
`command.txt`, `train_log.csv` and `summary.json`.

    policy = propfail.load_policy("propfail/LoseThree-v0")
    action, _ = policy.predict(obs)          # obs (26,) or (N, 26) -> (4,) or (N, 4)

`predict` applies the observation normalisation itself, so it takes raw env observations.
"""

from __future__ import annotations

import os
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np


#: Where shipped policies live: `<repo>/policies/<EnvName>/` (next to `python/`, found through
#: the editable install); the environment variable `PROPFAIL_POLICIES` overrides it.
POLICY_ROOT = Path(__file__).resolve().parents[2] / "policies"


def policy_dir(env_id: str) -> Path:
    """The shipped folder of `env_id` (`propfail/LoseThree-v0` -> `policies/LoseThree-v0`)."""
    root = Path(os.environ["PROPFAIL_POLICIES"]) if os.environ.get("PROPFAIL_POLICIES") else POLICY_ROOT
    return root / env_id.split("/")[-1]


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


class ResidualLqr:
    """The action map of a residual policy: env action = clip(LQR action + scale * a, -1, 1),
    with the paper's LQR (`propfail.baselines.LqrPolicy`) for the env's vehicle, lost set and
    control rate. The LQR holds memory (outer-loop filter, spin-up state) per env: call
    `reset(mask)` at episode starts. Used both in training (`training/common.py`) and by
    `LearnedPolicy`, so the two apply exactly the same map."""

    def __init__(self, env_kwargs: dict[str, Any], scale: float = 2.0, handover: dict[str, float] | None = None, **lqr_options: Any):
        from .baselines import LqrPolicy
        from .envs import build_config

        cfg = build_config(**env_kwargs)
        self.scale = float(scale)
        self.lqr = LqrPolicy(cfg.vehicle, cfg.lost, cfg.control_hz, **lqr_options)
        #: Optional hand-over to the plain LQR (latched per episode) once the vehicle has been
        #: in the LQR's basin for `hold_s`: body yaw rate >= `min_yaw_rate` (rad/s), vertical
        #: component of the body z axis >= `min_up`, speed <= `max_speed` (m/s).
        self.handover = dict(handover) if handover else None
        self._hold_steps = 0 if not self.handover else max(1, int(round(float(self.handover.get("hold_s", 0.5)) * cfg.control_hz)))
        self._n: int | None = None
        self._count = np.zeros(0, dtype=np.int64)
        self._latched = np.zeros(0, dtype=bool)

    def reset(self, mask: Any = None) -> None:
        self.lqr.reset(None if mask is None else np.asarray(mask, dtype=bool))
        if mask is None:
            self._count[:] = 0
            self._latched[:] = False
        else:
            m = np.asarray(mask, dtype=bool)
            if m.shape == self._count.shape:
                self._count[m] = 0
                self._latched[m] = False

    @property
    def handed_over(self) -> np.ndarray:
        """Which envs fly on the plain LQR now (always all False without `handover`)."""
        return self._latched.copy()

    def __call__(self, obs: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """obs (N, 26) raw, residual (N, 4) in [-1, 1] -> env actions (N, 4) float32."""
        if self._n != len(obs):
            # LqrPolicy makes a fresh controller for a new batch size; so do we.
            self._n = len(obs)
            self._count = np.zeros(len(obs), dtype=np.int64)
            self._latched = np.zeros(len(obs), dtype=bool)
        base, _ = self.lqr.predict(obs)
        res = self.scale * np.asarray(residual, dtype=np.float32)
        if self.handover:
            h = self.handover
            inside = ((obs[:, 17] >= float(h.get("min_yaw_rate", 20.0))) & (obs[:, 14] >= float(h.get("min_up", 0.8)))
                      & (np.linalg.norm(obs[:, 3:6], axis=1) <= float(h.get("max_speed", np.inf))))
            self._count = np.where(inside, self._count + 1, 0)
            self._latched |= self._count >= self._hold_steps
            res = np.where(self._latched[:, None], 0.0, res)
        return np.clip(np.asarray(base, dtype=np.float32) + res, -1.0, 1.0)


class LearnedPolicy:
    """A trained SB3 model plus its observation normalisation, with `LqrPolicy`'s call shape.

    With `config["residual"]` (e.g. `{"base": "lqr", "scale": 2.0}`) the model outputs a
    correction to the paper's LQR (`ResidualLqr`); the LQR keeps memory per env, so pass
    `episode_start` (bool (N,)) as SB3's `evaluate_policy` does, or call `reset()` between
    episodes, exactly as with `LqrPolicy`.
    """

    def __init__(self, model: Any, normalizer: ObsNormalizer, config: dict[str, Any], path: Path):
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

    def reset(self, mask: Any = None) -> None:
        """Forgets the LQR memory of all envs (or those in `mask`); no-op without a residual."""
        if self.residual is not None:
            self.residual.reset(mask)

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True):
        """Actions for raw observations `obs` of shape (26,) or (N, 26): returns
        `(actions, state)` with actions of shape (4,) or (N, 4) in [-1, 1] (float32);
        `state` is passed through (the network is memoryless; a residual policy's LQR memory
        is reset by `episode_start` / `reset()`)."""
        from .baselines import as_obs_batch, episode_mask

        raw, single = as_obs_batch(obs)
        batch = self.normalizer(raw)
        actions, _ = self.model.predict(batch, deterministic=deterministic)
        actions = np.clip(np.asarray(actions, dtype=np.float32), -1.0, 1.0)
        if self.residual is not None:
            mask = episode_mask(episode_start, len(raw))
            if mask is not None and mask.any() and self.residual._n == len(raw):
                self.residual.reset(mask)
            actions = self.residual(raw, actions)
        return (actions[0] if single else actions), state

    __call__ = predict

    def __repr__(self) -> str:
        return f"LearnedPolicy(env_id={self.env_id!r}, algo={self.algo!r}, path={str(self.path)!r})"


def load_policy(env_id: str, path: str | Path | None = None):
    """The learned policy for `env_id`: the shipped one in `policies/<EnvName>/`, or the run or
    policy folder `path`. An SB3 folder (`model.zip`, `vecnormalize.pkl`, `config.yml`) gives a
    `LearnedPolicy` (loaded on CPU; PPO or SAC from `config.yml`); a policy-search folder
    (`policy.json`, `config.yml` with algo `cmaes`) gives a `propfail.spinup.SpinUpPolicy`.

    Raises `FileNotFoundError` naming `env_id` when no policy is shipped for it.
    """
    folder = Path(path) if path is not None else policy_dir(env_id)
    where = "no shipped policy" if path is None else "no policy"
    if not (folder / "config.yml").is_file():
        raise FileNotFoundError(f"{where} for {env_id!r} in {folder} (missing config.yml)")
    import yaml

    with open(folder / "config.yml") as f:
        config = yaml.safe_load(f) or {}
    if config.get("env_id") not in (None, env_id):
        raise ValueError(f"{folder}: the policy was trained on {config['env_id']!r}, not {env_id!r}")
    algo = str(config.get("algo", "ppo")).lower()
    if algo == "cmaes":
        return _load_spin_up(env_id, folder, config)
    missing = [n for n in ("model.zip", "vecnormalize.pkl") if not (folder / n).is_file()]
    if missing:
        raise FileNotFoundError(f"{where} for {env_id!r} in {folder} (missing {', '.join(missing)})")
    from stable_baselines3 import PPO, SAC

    classes = {"ppo": PPO, "sac": SAC}
    if algo not in classes:
        raise ValueError(f"{folder / 'config.yml'}: unknown algo {algo!r}; expected one of {sorted(classes) + ['cmaes']}")
    model = classes[algo].load(str(folder / "model.zip"), device="cpu")
    return LearnedPolicy(model, ObsNormalizer.from_pickle(folder / "vecnormalize.pkl"), config, folder)


def _load_spin_up(env_id: str, folder: Path, config: dict[str, Any]):
    """A policy-search folder -> SpinUpPolicy for the env kwargs it was trained with."""
    import gymnasium as gym

    from .spinup import SpinUpPolicy, SpinUpSchedule

    if not (folder / "policy.json").is_file():
        raise FileNotFoundError(f"no policy for {env_id!r} in {folder} (missing policy.json)")
    law = SpinUpSchedule.load(folder / "policy.json")
    env = gym.make(env_id, **(config.get("env_kwargs") or {}))
    try:
        return SpinUpPolicy.for_env(law, env)
    finally:
        env.close()
