"""The success rule and the episode statistics that evaluation, policy search and training share
(numpy only: no torch, no stable-baselines3), so all three judge an episode alike.

- `SuccessRule`, `HOLD`, `ARREST`: when an episode counts as a success (the rule behind RESULTS.md);
- `episode_metrics(rule, log)`, `summarise(metrics)`: per-episode figures of a logged batch and
  the evaluation table's; `EpisodeStats`: the same for episodes stepped one step at a time;
- `failure_events`, `detection_metrics`, `summarise_detections`, `response_delay`,
  `healthy_spin_up`: the in-flight detection figures, from the truth in `info`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._layout import OBS

__all__ = ["response_delay", "healthy_spin_up", "SuccessRule", "HOLD", "ARREST", "episode_metrics", "summarise", "EpisodeStats", "failure_events",
           "detection_metrics", "summarise_detections"]

#: Three lost: the largest |v_z| (m/s) and |v_xy| (m/s) of an arrested descent.
ARREST_MAX_VZ = 0.5
ARREST_MAX_VXY = 1.0


@dataclass(frozen=True)
class SuccessRule:
    """When an episode counts as a success: it ran to its time limit without terminating, the
    vehicle was *settled* over the last `tail_s` s, and it lost at most `max_altitude_loss` m
    (start height minus the lowest height flown). Settled: within `radius` m of the setpoint,
    or with `arrest` (three lost) descent arrested, |v_z| < 0.5 m/s and |v_xy| < 1 m/s. In flight
    the same rules are judged on the true state."""

    #: Position error (m) within which the vehicle holds (one or two lost).
    radius: float = 0.5
    #: Three lost: judge by arrested descent instead of the distance to the setpoint.
    arrest: bool = False
    #: Most altitude (m) an episode may lose and still succeed.
    max_altitude_loss: float = math.inf
    #: The end of the episode (s) over which the vehicle must stay settled.
    tail_s: float = 2.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"radius: must be a finite number > 0 m, got {self.radius!r}")
        if not (self.max_altitude_loss >= 0):
            raise ValueError(f"max_altitude_loss: must be >= 0 m, got {self.max_altitude_loss!r}")
        if not (math.isfinite(self.tail_s) and self.tail_s > 0):
            raise ValueError(f"tail_s: must be a finite number > 0 s, got {self.tail_s!r}")

    @classmethod
    def for_lost(cls, lost: tuple[int, ...]) -> "SuccessRule":
        """The rule of the task with these propellers lost: arrest with three, hold otherwise."""
        return ARREST if len(lost) == 3 else HOLD

    def tail_steps(self, control_dt: float) -> int:
        """The number of control steps in the last `tail_s`."""
        return max(1, int(round(self.tail_s / control_dt)))

    def recovered(self, obs: np.ndarray) -> np.ndarray:
        """Per observation (..., 26): holding position (the clock of "time to recover")."""
        if self.arrest:
            return np.abs(obs[..., OBS["vel"]][..., 2]) < ARREST_MAX_VZ
        return np.linalg.norm(obs[..., OBS["pos"]], axis=-1) < self.radius

    def settled(self, obs: np.ndarray) -> np.ndarray:
        """Per observation (..., 26): what must hold over the whole tail for a success."""
        if self.arrest:
            vel = obs[..., OBS["vel"]]
            return (np.abs(vel[..., 2]) < ARREST_MAX_VZ) & (np.linalg.norm(vel[..., :2], axis=-1) < ARREST_MAX_VXY)
        return self.recovered(obs)


#: One or two propellers lost: hold within 0.5 m of the setpoint.
HOLD = SuccessRule()
#: Three lost: descent arrested, at most 100 m lost.
ARREST = SuccessRule(arrest=True, max_altitude_loss=100.0)


def episode_metrics(rule: SuccessRule, log: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per-episode figures of a logged batch: `log` holds `obs` (T, N, 26) after each step,
    `z` (T, N) heights (m), `alive` (T, N) (alive before the step), `terminated` (N,),
    `start_z` (N,) and the control period `dt` (s). Returns success, altitude loss (m), time to
    recover (s; from when on the episode stays recovered, successes only), position RMS after
    recovery (m), mean total thrust (N) and terminated, each (N,)."""
    obs, z, alive, dt = log["obs"], log["z"], log["alive"], float(log["dt"])
    t_len, n = alive.shape
    err = np.linalg.norm(obs[..., OBS["pos"]], axis=2)
    thrust = obs[..., OBS["thrust"]].sum(axis=2)
    alt_loss = log["start_z"] - np.where(alive, z, np.inf).min(axis=0)
    recovered = rule.recovered(obs) & alive
    settled = rule.settled(obs)
    last = rule.tail_steps(dt)
    success = np.zeros(n, dtype=bool)
    recover = np.full(n, np.nan)
    rms = np.full(n, np.nan)
    mean_thrust = np.zeros(n)
    for i in range(n):
        live = np.flatnonzero(alive[:, i])
        k_end = live[-1] + 1 if live.size else 0
        mean_thrust[i] = thrust[:k_end, i].mean() if k_end else 0.0
        if log["terminated"][i] or k_end < t_len:
            continue
        ok = bool(settled[k_end - last:k_end, i].all()) and alt_loss[i] <= rule.max_altitude_loss
        success[i] = ok
        not_recovered = np.flatnonzero(~recovered[:k_end, i])
        k_rec = 0 if not_recovered.size == 0 else not_recovered[-1] + 1
        if ok and k_rec < k_end:
            recover[i] = k_rec * dt
            rms[i] = float(np.sqrt(np.mean(err[k_rec:k_end, i] ** 2)))
    return {"success": success, "altitude_loss": alt_loss, "time_to_recover": recover, "rms_after_recovery": rms,
            "mean_thrust": mean_thrust, "terminated": log["terminated"]}


def summarise(m: dict[str, np.ndarray]) -> dict[str, Any]:
    """The evaluation table's figures of `episode_metrics` (percentiles over finite values)."""
    def q(v, p):
        v = v[np.isfinite(v)]
        return float(np.percentile(v, p)) if v.size else None

    return {
        "episodes": int(m["success"].size),
        "success_rate": float(m["success"].mean()),
        "terminated_rate": float(m["terminated"].mean()),
        "altitude_loss_median_m": q(m["altitude_loss"], 50),
        "altitude_loss_p90_m": q(m["altitude_loss"], 90),
        "altitude_loss_max_m": q(m["altitude_loss"], 100),
        "altitude_loss_within_3m_rate": float((m["altitude_loss"] <= 3.0).mean()),
        "altitude_loss_within_100m_rate": float((m["altitude_loss"] <= 100.0).mean()),
        "time_to_recover_median_s": q(m["time_to_recover"], 50),
        "rms_after_recovery_median_m": q(m["rms_after_recovery"], 50),
        "mean_total_thrust_N": float(m["mean_thrust"].mean()),
    }


def failure_events(failure_time: Any) -> list[tuple[float, tuple[int, ...]]]:
    """An episode's failure events from its true failure times (4,) (s, inf while intact, as
    `info["failure_time"]`): [(time, every propeller (1..4) lost by then)], in time order."""
    ft = np.asarray(failure_time, dtype=np.float64).reshape(4)
    times = sorted({float(t) for t in ft if math.isfinite(t)})
    return [(t, tuple(int(i) + 1 for i in np.flatnonzero(ft <= t))) for t in times]


def detection_metrics(detections: Any, failure_time: np.ndarray, dt: float,
                      end_step: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Per episode: `detections[i]` is env i's [(control step, identified lost propellers)]
    (`RecoveryController.detections`; step k is the k-th observation, at k * dt s),
    `failure_time` (N, 4) the truth, `end_step` (N,) the last step that counts (later
    detections, after the episode ended, are ignored; None: all). Returns
    `detection_delay_ms` (the first failure's, NaN if none or undetected), `failure_events`,
    `missed_detections` and `identification_errors` (counts of events), `false_alarm` (bool).

    For each failure event (`failure_events`: its true set is every propeller lost by then), the
    detections between it and the next event count: the first gives the delay (detection step
    times dt minus the failure time), the last the identified set (an identification error where
    it is not the true set, or where nothing was detected: a missed detection). A detection
    before the first failure is a false alarm; in a flight with no failure, any detection."""
    failure_time = np.asarray(failure_time, dtype=np.float64)
    n = len(failure_time)
    if len(detections) != n:
        raise ValueError(f"detections: expected {n} lists (one per episode), got {len(detections)}")
    eps = 1e-9
    delay = np.full(n, np.nan)
    events_n = np.zeros(n, dtype=np.int64)
    missed = np.zeros(n, dtype=np.int64)
    id_err = np.zeros(n, dtype=np.int64)
    false_alarm = np.zeros(n, dtype=bool)
    for i in range(n):
        dets = sorted((int(k), tuple(sorted(int(p) for p in props))) for k, props in detections[i]
                      if end_step is None or k <= end_step[i])
        events = failure_events(failure_time[i])
        events_n[i] = len(events)
        first = events[0][0] if events else math.inf
        false_alarm[i] = any(k * dt < first - eps for k, _ in dets)
        for j, (t, truth) in enumerate(events):
            t_next = events[j + 1][0] if j + 1 < len(events) else math.inf
            inside = [(k, props) for k, props in dets if t - eps <= k * dt < t_next - eps]
            if not inside:
                missed[i] += 1
                id_err[i] += 1
                continue
            if j == 0:
                delay[i] = (inside[0][0] * dt - t) * 1e3
            id_err[i] += inside[-1][1] != truth
    return {"detection_delay_ms": delay, "failure_events": events_n, "missed_detections": missed,
            "identification_errors": id_err, "false_alarm": false_alarm}


def summarise_detections(d: dict[str, np.ndarray]) -> dict[str, Any]:
    """The evaluation table's detection figures of `detection_metrics`: delay median / p90
    (ms, over detected first failures), missed and identification-error rates (per failure
    event; None without any), the false-alarm rate (over all episodes) and the episodes without
    a failure with their false-alarm rate (None without any)."""
    delay = d["detection_delay_ms"][np.isfinite(d["detection_delay_ms"])]
    events = int(d["failure_events"].sum())
    healthy = d["failure_events"] == 0
    return {
        "detection_delay_median_ms": float(np.percentile(delay, 50)) if delay.size else None,
        "detection_delay_p90_ms": float(np.percentile(delay, 90)) if delay.size else None,
        "failure_events": events,
        "missed_detection_rate": float(d["missed_detections"].sum() / events) if events else None,
        "identification_error_rate": float(d["identification_errors"].sum() / events) if events else None,
        "false_alarm_rate": float(d["false_alarm"].mean()),
        "episodes_without_failure": int(healthy.sum()),
        "false_alarm_rate_without_failure": float(d["false_alarm"][healthy].mean()) if healthy.any() else None,
    }


class EpisodeStats:
    """`episode_metrics`' altitude loss and success, kept per env while a batch steps (training:
    same-step autoreset, so a finished env's observation is already the next episode's first).

    `start(obs)` at the first observations; `step(obs, dones, terminal_obs)` after every step
    returns, for each finished env, `{alt_loss, success, final_dz, final_dxy, final_speed, r0}`
    (`r0`: the body yaw rate at the episode's start, rad/s); heights are relative to the
    setpoint, so the start height is the first observation's."""

    def __init__(self, rule: SuccessRule, control_dt: float):
        self.rule = rule
        self.tail = rule.tail_steps(control_dt)

    def start(self, obs: np.ndarray, mask: np.ndarray | None = None) -> None:
        obs = np.asarray(obs)
        if mask is None:
            n = len(obs)
            self._z0, self._min_z = np.zeros(n), np.full(n, np.inf)
            self._run, self._r0 = np.zeros(n, dtype=np.int64), np.zeros(n)
            mask = np.ones(n, dtype=bool)
        self._z0[mask] = obs[mask][:, OBS["pos"]][:, 2]
        self._min_z[mask] = np.inf
        self._run[mask] = 0  # steps in a row settled, up to now
        self._r0[mask] = obs[mask][:, OBS["rates"]][:, 2]

    def step(self, obs: np.ndarray, dones: np.ndarray, terminal_obs: dict[int, np.ndarray], truncated: dict[int, bool]) -> dict[int, dict[str, Any]]:
        """`obs` (N, 26) after the step (finished envs: the next episode's first), `dones` (N,),
        `terminal_obs[i]` / `truncated[i]` (ended by the time limit) for each finished env i."""
        last = np.array(obs, dtype=np.float64)
        for i, o in terminal_obs.items():
            last[i] = o
        np.minimum(self._min_z, last[:, OBS["pos"]][:, 2], out=self._min_z)
        self._run = np.where(self.rule.settled(last), self._run + 1, 0)
        out: dict[int, dict[str, Any]] = {}
        for i in np.flatnonzero(dones):
            o = last[i]
            alt_loss = float(self._z0[i] - self._min_z[i])
            ok = bool(truncated[i]) and self._run[i] >= self.tail and alt_loss <= self.rule.max_altitude_loss
            out[int(i)] = {"alt_loss": alt_loss, "success": ok, "final_dz": float(o[OBS["pos"]][2]),
                           "final_dxy": float(np.hypot(*o[OBS["pos"]][:2])),
                           "final_speed": float(np.linalg.norm(o[OBS["vel"]])), "r0": float(self._r0[i])}
        if dones.any():
            self.start(obs, np.asarray(dones, dtype=bool))
        return out


def response_delay(actions: np.ndarray, unfailed: np.ndarray, failure_time: np.ndarray, dt: float,
                   end_step: np.ndarray, threshold: float = 0.2) -> np.ndarray:
    """Per episode (N,) the detection delay (ms) of a policy without detections (a network): from
    the first failure to the first control step k >= it (action k is taken on the k-th
    observation, at k * dt s) with max |actions[k] - unfailed[k]| > `threshold`; `unfailed`
    (T, N, 4) are the same policy's actions on the same episodes with the failure moved past the
    episode's end. NaN: no failure, or no such step up to `end_step`."""
    first = np.asarray(failure_time, dtype=np.float64).min(axis=1)
    t_len = min(len(actions), len(unfailed))
    differs = np.abs(np.asarray(actions[:t_len], np.float64) - np.asarray(unfailed[:t_len], np.float64)).max(axis=2) > threshold
    k = np.arange(t_len)[:, None]
    after = (k * dt >= first[None, :] - 1e-9) & (k <= np.asarray(end_step)[None, :]) & differs
    out = np.full(len(first), np.nan)
    hit = after.any(axis=0) & np.isfinite(first)
    out[hit] = (np.argmax(after[:, hit], axis=0) * dt - first[hit]) * 1e3
    return out


def healthy_spin_up(obs: np.ndarray, alive: np.ndarray, failure_time: np.ndarray, dt: float, rate: float = 5.0) -> np.ndarray:
    """Per episode (N,): the true yaw rate exceeded `rate` (rad/s) in healthy flight, before the
    first failure (`obs` (T, N, 26) the true observation after each step, `alive` (T, N))."""
    first = np.asarray(failure_time, dtype=np.float64).min(axis=1)
    t = (np.arange(len(obs)) + 1)[:, None] * dt
    healthy = alive & (t < first[None, :])
    return (healthy & (np.abs(obs[..., OBS["rates"]][..., 2]) > rate)).any(axis=0)
