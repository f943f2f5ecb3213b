"""SB3 pieces of training (imports stable-baselines3): the residual action map and the task
statistics as `VecEnvWrapper`s, and the callback that logs those statistics."""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnvWrapper

from ..policies import ResidualLqr, env_config
from ..envs.success import EpisodeStats, SuccessRule

__all__ = ["TaskStats", "ResidualWrapper", "TaskStatsCallback"]


class TaskStats(VecEnvWrapper):
    """Placed under `VecNormalize` (so it sees raw observations): adds `info["task"] =
    {alt_loss, success, final_dz, final_dxy, final_speed, truncated, r0, reason}` when an episode
    ends, by `propfail.envs.success` (the evaluation's rule for the task's lost set, unless
    `rule` is given)."""

    def __init__(self, venv, rule: SuccessRule | None = None):
        super().__init__(venv)
        cfg = env_config(venv)
        self.stats = EpisodeStats(rule or SuccessRule.for_lost(cfg.lost), cfg.control_dt)

    def reset(self):
        obs = self.venv.reset()
        self.stats.start(obs)
        return obs

    def step_wait(self):
        obs, reward, dones, infos = self.venv.step_wait()
        # obs of a finished env is already the next episode's first one: use the terminal one.
        ended = np.flatnonzero(dones)
        terminal = {int(i): infos[i]["terminal_observation"] for i in ended}
        truncated = {int(i): bool(infos[i].get("TimeLimit.truncated", False)) for i in ended}
        for i, task in self.stats.step(obs, dones, terminal, truncated).items():
            infos[i]["task"] = {**task, "truncated": truncated[i], "reason": infos[i].get("termination", "time_limit")}
        return obs, reward, dones, infos


class ResidualWrapper(VecEnvWrapper):
    """On the raw adapter: the agent's actions are corrections to the LQR (`ResidualLqr`); the
    LQR's memory restarts for every env whose episode ended (its obs is already the next
    episode's first)."""

    def __init__(self, venv, env_kwargs: dict[str, Any], scale: float = 2.0, lqr_options: dict[str, Any] | None = None,
                 penalty: float = 0.0, handover: dict[str, float] | None = None):
        super().__init__(venv)
        self.map = ResidualLqr(env_kwargs, scale=scale, handover=handover, **(lqr_options or {}))
        self._obs: np.ndarray | None = None
        self._starts: np.ndarray | None = None
        # Training-only cost of the correction, per second at full |a| (keeps the LQR's
        # precise hold where it already works); scaled by the control period as the env's
        # own reward terms are.
        self.penalty_per_step = float(penalty) / float(env_kwargs.get("control_hz", 100.0))
        self._cost = np.zeros(venv.num_envs)

    def reset(self):
        obs = self.venv.reset()
        self._obs = obs
        self._starts = np.ones(len(obs), dtype=bool)
        return obs

    def step_async(self, actions):
        assert self._obs is not None, "reset first"
        a = np.clip(np.asarray(actions, dtype=np.float32), -1.0, 1.0)
        self._cost = self.penalty_per_step * np.mean(np.square(a), axis=1)
        self.venv.step_async(self.map(self._obs, a, episode_start=self._starts))

    def step_wait(self):
        obs, reward, dones, infos = self.venv.step_wait()
        if self.penalty_per_step:
            reward = (reward - self._cost).astype(np.float32)
        self._obs = obs
        self._starts = np.asarray(dones, dtype=bool)
        return obs, reward, dones, infos


class TaskStatsCallback(BaseCallback):
    """Logs `task/*` (means over the last `window` finished episodes) from `info["task"]`:
    altitude loss, survival (fraction truncated rather than terminated), success (the
    evaluation's rule) and the final errors, also by bands of the yaw rate at the start."""

    def __init__(self, window: int = 100):
        super().__init__()
        self.buf: deque = deque(maxlen=window)
        self.stage = 0  # the curriculum stage, set by the trainer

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
        self.logger.record("task/success_rate", float(np.mean([t["success"] for t in self.buf])))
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
