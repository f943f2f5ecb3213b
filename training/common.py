"""Shared pieces of the training scripts: hyperparameter files, env construction, task
statistics, run-folder bookkeeping and shipping a finished run into `policies/`.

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
  model and normalisation statistics. Fractions are renormalised to sum to 1.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
DEFAULT_HYPERPARAMS = REPO / "training" / "hyperparams.yml"
POLICIES = REPO / "policies"

#: Keys of a hyperparameter entry consumed by the script rather than passed to the algorithm.
SCRIPT_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "env_kwargs", "curriculum", "residual")

ACTIVATIONS = {"tanh": "Tanh", "relu": "ReLU", "elu": "ELU", "leaky_relu": "LeakyReLU"}


def env_name(env_id: str) -> str:
    """`propfail/LoseThree-v0` -> `LoseThree-v0` (the folder name under `policies/`)."""
    return env_id.split("/")[-1]


def load_hyperparams(path: str | Path, env_id: str, algo: str) -> dict[str, Any]:
    """The entry `[env_id][algo]` of a YAML file, falling back to `[default][algo]`."""
    with open(path) as f:
        table = yaml.safe_load(f) or {}
    for key in (env_id, "default"):
        if key in table and algo in (table[key] or {}):
            return dict(table[key][algo])
    raise KeyError(f"{path}: no hyperparameters for env {env_id!r} / algo {algo!r} (and no 'default' entry for {algo!r})")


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
    Stage budgets are rounded to whole multiples of `n_envs`; the last one takes the rest."""
    base = dict(hp.get("env_kwargs") or {})
    stages = hp.get("curriculum") or [{"fraction": 1.0, "env_kwargs": {}}]
    fracs = np.array([float(s.get("fraction", 1.0)) for s in stages])
    if np.any(fracs <= 0):
        raise ValueError(f"curriculum: fractions must be > 0, got {fracs.tolist()}")
    fracs = fracs / fracs.sum()
    out, used = [], 0
    for k, (stage, frac) in enumerate(zip(stages, fracs)):
        steps = total_steps - used if k == len(stages) - 1 else int(round(frac * total_steps / n_envs)) * n_envs
        used += steps
        out.append({"steps": int(steps), "env_kwargs": merge_env_kwargs(base, stage.get("env_kwargs"), overrides)})
    return out


def resolved_env_kwargs(env_id: str, overrides: dict[str, Any]) -> dict[str, Any]:
    """The registered kwargs of `env_id` with `overrides` on top (what the env is built with)."""
    import gymnasium as gym

    import propfail  # noqa: F401  (registers the ids)

    return {**gym.spec(env_id).kwargs, **overrides}


def to_yaml_data(obj: Any) -> Any:
    """Plain YAML-safe data (tuples -> lists, numpy scalars -> Python)."""
    if isinstance(obj, dict):
        return {str(k): to_yaml_data(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_yaml_data(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_yaml(path: Path, data: Any) -> None:
    with open(path, "w") as f:
        yaml.safe_dump(to_yaml_data(data), f, sort_keys=False)


def write_json(path: Path, data: Any) -> None:
    with open(path, "w") as f:
        json.dump(to_yaml_data(data), f, indent=2)
        f.write("\n")


def make_task_stats_wrapper():
    """`TaskStats(venv)`: a `VecEnvWrapper` (placed under `VecNormalize`, so it sees raw
    observations) that tracks each episode's lowest altitude relative to the setpoint and adds
    `info["task"] = {alt_loss, final_dz, final_dxy, final_speed, truncated, r0, reason}` when it ends
    (`r0`: the body yaw rate at the episode's start, rad/s)."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class TaskStats(VecEnvWrapper):
        def reset(self):
            obs = self.venv.reset()
            self._min_dz = obs[:, 2].astype(np.float64).copy()
            self._r0 = obs[:, 17].astype(np.float64).copy()
            return obs

        def step_wait(self):
            obs, reward, dones, infos = self.venv.step_wait()
            # obs of a finished env is already the next episode's first one: use the terminal one.
            dz = obs[:, 2].astype(np.float64)
            for i in np.flatnonzero(dones):
                term = infos[i]["terminal_observation"]
                self._min_dz[i] = min(self._min_dz[i], float(term[2]))
                infos[i]["task"] = {
                    "alt_loss": float(-min(self._min_dz[i], 0.0)),
                    "final_dz": float(term[2]),
                    "final_dxy": float(np.hypot(term[0], term[1])),
                    "final_speed": float(np.linalg.norm(term[3:6])),
                    "truncated": bool(infos[i].get("TimeLimit.truncated", False)),
                    "r0": float(self._r0[i]),
                    "reason": infos[i].get("termination", "time_limit"),
                }
            np.minimum(self._min_dz, dz, out=self._min_dz)
            if dones.any():
                self._min_dz[dones] = dz[dones]
                self._r0[dones] = obs[dones, 17]
            return obs, reward, dones, infos

    return TaskStats


def make_residual_wrapper():
    """`ResidualWrapper(venv, env_kwargs, scale)`: a `VecEnvWrapper` on the raw adapter whose
    actions are corrections to the LQR (`propfail.policies.ResidualLqr`); the LQR's memory is
    reset for every env whose episode ended (its obs is already the next episode's first)."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    from propfail.policies import ResidualLqr

    class ResidualWrapper(VecEnvWrapper):
        def __init__(self, venv, env_kwargs: dict[str, Any], scale: float = 2.0, lqr_options: dict[str, Any] | None = None,
                     penalty: float = 0.0, handover: dict[str, float] | None = None):
            super().__init__(venv)
            self.map = ResidualLqr(env_kwargs, scale=scale, handover=handover, **(lqr_options or {}))
            self._obs: np.ndarray | None = None
            # Training-only cost of the correction, per second at full |a| (keeps the LQR's
            # precise hold where it already works); scaled by the control period as the env's
            # own reward terms are.
            self.penalty_per_step = float(penalty) / float(env_kwargs.get("control_hz", 100.0))
            self._cost = np.zeros(venv.num_envs)

        def reset(self):
            obs = self.venv.reset()
            self.map.reset()
            self._obs = obs
            return obs

        def step_async(self, actions):
            assert self._obs is not None, "reset first"
            a = np.clip(np.asarray(actions, dtype=np.float32), -1.0, 1.0)
            self._cost = self.penalty_per_step * np.mean(np.square(a), axis=1)
            self.venv.step_async(self.map(self._obs, a))

        def step_wait(self):
            obs, reward, dones, infos = self.venv.step_wait()
            if self.penalty_per_step:
                reward = (reward - self._cost).astype(np.float32)
            if dones.any():
                self.map.reset(dones)
            self._obs = obs
            return obs, reward, dones, infos

    return ResidualWrapper


def make_task_stats_callback(window: int = 100):
    """Logs `task/*` (means over the last `window` finished episodes) from `info["task"]`:
    altitude loss, survival (fraction truncated rather than terminated), `success` (survived
    and, at the end, slower than 1 m/s and within 10 m of the setpoint horizontally) and the
    final errors."""
    from collections import deque

    from stable_baselines3.common.callbacks import BaseCallback

    class TaskStatsCallback(BaseCallback):
        def __init__(self):
            super().__init__()
            self.buf: deque = deque(maxlen=window)
            self.stage = 0  # the curriculum stage, set by train.py

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                t = info.get("task")
                if t is not None:
                    self.buf.append(t)
            return True

        def _on_rollout_end(self) -> None:
            self.logger.record("curriculum/stage", self.stage)
            if not self.buf:
                return
            alt = np.array([t["alt_loss"] for t in self.buf])
            surv = np.array([t["truncated"] for t in self.buf])
            speed = np.array([t["final_speed"] for t in self.buf])
            dxy = np.array([t["final_dxy"] for t in self.buf])
            self.logger.record("task/alt_loss_mean", float(alt.mean()))
            self.logger.record("task/alt_loss_median", float(np.median(alt)))
            self.logger.record("task/survival_rate", float(surv.mean()))
            self.logger.record("task/success_rate", float(np.mean(surv & (speed < 1.0) & (dxy < 10.0))))
            self.logger.record("task/final_speed_mean", float(speed.mean()))
            self.logger.record("task/final_dxy_mean", float(dxy.mean()))
            self.logger.record("task/final_dz_mean", float(np.mean([t["final_dz"] for t in self.buf])))
            reasons = [t["reason"] for t in self.buf]
            for reason in ("crash", "out_of_bounds", "diverged"):
                self.logger.record(f"task/rate_{reason}", reasons.count(reason) / len(reasons))
            r0 = np.abs([t["r0"] for t in self.buf])
            for lo, hi in ((0.0, 5.0), (5.0, 15.0), (15.0, np.inf)):
                sel = (r0 >= lo) & (r0 < hi)
                if sel.any():
                    tag = f"r0_{lo:g}_{hi:g}" if np.isfinite(hi) else f"r0_{lo:g}_up"
                    self.logger.record(f"task/alt_loss_{tag}", float(alt[sel].mean()))
                    self.logger.record(f"task/survival_{tag}", float(surv[sel].mean()))

    return TaskStatsCallback()


def quick_eval(env_id: str, path: str | Path, episodes: int = 32, seed: int = 10_000, **env_overrides: Any) -> dict[str, float]:
    """A seeded check of a policy folder on the registered task (its default reward):
    survival rate, mean return, median/max altitude loss (m) and the position RMS (m) over the
    last half of each episode. For choosing between runs, not the project's evaluation."""
    import gymnasium as gym

    from propfail.envs.vector import QuadrocopterVectorEnv
    from propfail.policies import load_policy

    policy = load_policy(env_id, path=path)
    env = QuadrocopterVectorEnv(episodes, autoreset_mode="disabled", **{**gym.spec(env_id).kwargs, **env_overrides})
    obs, _ = env.reset(seed=seed)
    steps = env.config.max_episode_steps
    alive = np.ones(episodes, dtype=bool)
    ret = np.zeros(episodes)
    alt = np.zeros(episodes)
    sq = np.zeros(episodes)
    nsq = np.zeros(episodes)
    start = np.ones(episodes, dtype=bool)
    for t in range(steps):
        action, _ = policy.predict(obs, episode_start=start)
        start[:] = False
        obs, reward, term, trunc, _ = env.step(action)
        ret[alive] += reward[alive]
        alt[alive] = np.maximum(alt[alive], -obs[alive, 2])
        if t >= steps // 2:
            sq[alive] += np.sum(obs[alive, 0:3] ** 2, axis=1)
            nsq[alive] += 1
        alive &= ~(term | trunc)
        if not alive.any():
            break
    return {
        "survival": float(np.mean(nsq >= steps - steps // 2)),
        "return": float(ret.mean()),
        "alt_loss_median": float(np.median(alt)),
        "alt_loss_max": float(alt.max()),
        "pos_rms": float(np.sqrt(np.sum(sq) / max(np.sum(nsq), 1))),
    }


#: What a shipped policy folder holds (copied from a run folder), by algorithm.
SHIPPED_FILES = ("model.zip", "vecnormalize.pkl", "config.yml", "args.yml", "command.txt", "summary.json")
SHIPPED_FILES_CMAES = ("policy.json", "config.yml", "args.yml", "command.txt", "summary.json", "train_log.csv")


def ship(run_dir: str | Path, dest: str | Path | None = None) -> Path:
    """Copies a finished run into `policies/<EnvName>/` (model, normalisation stats, config,
    args, command, summary, and `progress.csv` as `train_log.csv`)."""
    run = Path(run_dir)
    with open(run / "config.yml") as f:
        cfg = yaml.safe_load(f)
    out = Path(dest) if dest is not None else POLICIES / env_name(cfg["env_id"])
    out.mkdir(parents=True, exist_ok=True)
    for stale in ("model.zip", "vecnormalize.pkl", "policy.json"):
        (out / stale).unlink(missing_ok=True)
    if cfg.get("algo") == "cmaes":
        for name in SHIPPED_FILES_CMAES:
            shutil.copy2(run / name, out / name)
        return out
    for name in SHIPPED_FILES:
        shutil.copy2(run / name, out / name)
    write_train_log(run / "progress.csv", out / "train_log.csv")
    return out


#: Columns of SB3's progress.csv kept in a shipped `train_log.csv` (the learning curve).
TRAIN_LOG_PREFIXES = ("time/total_timesteps", "time/time_elapsed", "rollout/", "task/", "curriculum/", "train/std",
                      "train/explained_variance", "train/approx_kl", "train/value_loss")


def write_train_log(progress: Path, dest: Path) -> None:
    """The learning-curve columns of `progress.csv` (rows of each rollout logged)."""
    import csv

    with open(progress, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        shutil.copy2(progress, dest)
        return
    def rank(c: str):
        return next(i for i, p in enumerate(TRAIN_LOG_PREFIXES) if c.startswith(p)), c

    cols = sorted((c for c in rows[0] if c.startswith(TRAIN_LOG_PREFIXES)), key=rank)
    with open(dest, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in rows:
            w.writerow([_short(r.get(c, "")) for c in cols])


def _short(v: str) -> str:
    try:
        x = float(v)
    except ValueError:
        return v
    return f"{x:.6g}"


if __name__ == "__main__":
    import sys

    if len(sys.argv) not in (3, 4) or sys.argv[1] != "ship":
        sys.exit("usage: python training/common.py ship RUN_DIR [DEST]")
    print(ship(sys.argv[2], sys.argv[3] if len(sys.argv) == 4 else None))
