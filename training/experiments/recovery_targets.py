"""Measures issue 11's targets of `propfail.baselines.RecoveryController` (100 seeded episodes
each, seed 2026):

- `MidFlightOne-v0`, `MidFlightTwo-v0`: >= 95 % within 0.5 m of the setpoint over the last 2 s;
  median detection delay <= 50 ms with the right propellers identified;
- healthy 15 s hovers under "mocap" noise: no false alarm, position RMS <= 0.1 m;
- `LoseOne-v0` with `mass_scale=1.1`: >= 95 % by the 0.5 m rule.

One table row per target: episodes, success (within 0.5 m over the last 2 s, not terminated),
median / p90 detection delay (ms), identification accuracy (first detection's set), episodes with
a false alarm (a detection before the failure or in a healthy flight), position RMS (m, over the
episode, median and max), largest deviation (m, median).

    python training/experiments/recovery_targets.py [--episodes 100] [--seed 2026] [--only mid-one,healthy]

The truth comes from the step `info` ("failure_time", "effectiveness"). Where the mid-flight
ids are not registered yet, the script builds them from the core's keywords (the issue's
definition: healthy hover at 10 m, `failures={"case": ..., "time": [1, 4]}`,
`observe_failure="none"`, `sensors="mocap"`, mass / inertia +-10 %, motor time constant +-20 %,
15 s) and marks the row with a `*`.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

import propfail
from propfail import OBS
from propfail.baselines import RecoveryController

#: The mid-flight ids as the issue defines them (used where they are not registered yet).
MID_FLIGHT = {"start_height": 10.0, "episode_seconds": 15.0, "observe_failure": "none", "sensors": "mocap", "mass_scale": (0.9, 1.1),
              "inertia_scale": (0.9, 1.1), "motor_time_scale": (0.8, 1.2), "random_yaw": True}
CASES = {"one": ("propfail/MidFlightOne-v0", "any-one"), "two": ("propfail/MidFlightTwo-v0", "any-opposing-pair")}


def has_env(env_id: str) -> bool:
    return env_id in gym.registry


def accepts(env_id: str, **kwargs: Any) -> bool:
    """Whether the env takes these keywords (feature detection of the core's new ones)."""
    try:
        gym.make(env_id, **kwargs).close()
        return True
    except (TypeError, ValueError):
        return False


@dataclass
class Group:
    """A vector env, with the failure it has where its `info` does not report one."""

    env: Any
    n: int
    failure_time: float = math.inf
    lost: tuple[int, ...] = ()
    obs: np.ndarray | None = None
    rows: slice = field(default_factory=lambda: slice(0, 0))


@dataclass
class Result:
    name: str
    episodes: int
    success: np.ndarray
    delay_ms: np.ndarray  # first detection after the failure, nan where none
    correct: np.ndarray  # first detection's set is the true set
    false_alarm: np.ndarray
    rms: np.ndarray
    max_dev: np.ndarray
    notes: list[str]


def run_groups(name: str, groups: list[Group], policy_kwargs: dict[str, Any], seed: int, notes: list[str]) -> Result:
    """Flies all groups with one RecoveryController over the concatenated batch."""
    total = sum(g.n for g in groups)
    k = 0
    for i, g in enumerate(groups):
        g.rows = slice(k, k + g.n)
        k += g.n
        obs, _ = g.env.reset(seed=seed + g.rows.start)
        g.obs = obs
    policy = RecoveryController.for_env(groups[0].env, **policy_kwargs)
    dt = propfail.policies.env_config(groups[0].env).control_dt
    steps = propfail.policies.env_config(groups[0].env).max_episode_steps
    errs = np.full((steps, total), np.nan)
    done = np.zeros(total, dtype=bool)
    terminated = np.zeros(total, dtype=bool)
    ftime = np.full(total, math.inf)
    truth: list[tuple[int, ...]] = [()] * total
    for g in groups:
        ftime[g.rows] = g.failure_time
        for j in range(g.rows.start, g.rows.stop):
            truth[j] = tuple(g.lost)
    first = True
    alarm_before = np.zeros(total, dtype=bool)
    for t in range(steps):
        obs = np.concatenate([g.obs for g in groups])
        actions, _ = policy.predict(obs, episode_start=np.full(total, first))
        first = False
        det = policy.detected_at
        # A detection at a step whose observation precedes the failure is a false alarm.
        alarm_before |= (det >= 0) & (det == t) & (t * dt < ftime)
        for g in groups:
            a = actions[g.rows]
            o, _, te, tr, info = g.env.step(a)
            live = ~done[g.rows]
            errs[t, g.rows] = np.where(live, np.linalg.norm(o[:, OBS["pos"]], axis=1), np.nan)
            terminated[g.rows] |= te & live
            done[g.rows] |= te | tr
            if "failure_time" in info:  # the core's truth, where reported
                ft = np.asarray(info["failure_time"], dtype=float)
                ftime[g.rows] = np.where(np.isfinite(ft).any(axis=1), np.where(np.isfinite(ft), ft, np.inf).min(axis=1), np.inf)
                for j, row in enumerate(range(g.rows.start, g.rows.stop)):
                    # the first failure's propellers (all of them for a simultaneous loss)
                    first_t = ft[j].min()
                    truth[row] = tuple(int(i) + 1 for i in np.flatnonzero(np.isfinite(ft[j]) & (ft[j] == first_t)))
            g.obs = o
        if done.all():
            break
    last = int(round(2.0 / dt))
    success = np.array([not terminated[j] and np.all(errs[-last:, j] <= 0.5) for j in range(total)])
    delay = np.full(total, np.nan)
    correct = np.zeros(total, dtype=bool)
    for j, dets in enumerate(policy.detections):
        after = [(s, p) for s, p in dets if s * dt >= ftime[j]]
        if after and math.isfinite(ftime[j]):
            s, p = after[0]
            delay[j] = (s * dt - ftime[j]) * 1e3
            # the first detection: the first-failed set (the whole truth for simultaneous losses)
            correct[j] = tuple(sorted(p)) == tuple(sorted(truth[j]))
        if not math.isfinite(ftime[j]) and dets:
            alarm_before[j] = True
    rms = np.sqrt(np.nanmean(errs**2, axis=0))
    return Result(name, total, success, delay, correct, alarm_before, rms, np.nanmax(errs, axis=0), notes)


def make_vec(env_id: str, n: int, **kwargs: Any):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode="disabled", **kwargs)


def mid_flight(case: str, episodes: int, seed: int) -> Result:
    env_id, draw = CASES[case]
    name = env_id.split("/")[1]
    if has_env(env_id):
        return run_groups(name, [Group(make_vec(env_id, episodes), episodes)], {}, seed, [])
    env = make_vec("propfail/Quadrocopter-v0", episodes, failures={"case": draw, "time": [1.0, 4.0]}, **MID_FLIGHT)
    return run_groups(name + "*", [Group(env, episodes)], {}, seed,
                      [f"{env_id} not registered yet: built from keywords, Quadrocopter-v0 with {{'failures': {{'case': {draw!r}, 'time': [1, 4]}}, **{MID_FLIGHT}}}"])


def healthy(episodes: int, seed: int) -> Result:
    env_id = CASES["one"][0]
    if has_env(env_id):
        env = make_vec(env_id, episodes, failures=[])
        return run_groups(f"healthy ({env_id.split('/')[1]}, failures=[])", [Group(env, episodes)], {}, seed, [])
    env = make_vec("propfail/Quadrocopter-v0", episodes, **MID_FLIGHT)
    return run_groups("healthy 15 s, mocap*", [Group(env, episodes)], {}, seed, [])


def lose_one_heavy(episodes: int, seed: int) -> Result:
    env = make_vec("propfail/LoseOne-v0", episodes, mass_scale=1.1)
    return run_groups("LoseOne-v0 mass_scale=1.1", [Group(env, episodes, 0.0, (4,))], {}, seed, [])


def table(results: list[Result]) -> str:
    head = "| target | episodes | success (0.5 m, last 2 s) | delay median / p90 (ms) | identified | false alarms | RMS median / max (m) | largest deviation median (m) |"
    lines = [head, "|" + "---|" * 8]
    notes = []
    for r in results:
        d = r.delay_ms[np.isfinite(r.delay_ms)]
        delay = f"{np.median(d):.0f} / {np.percentile(d, 90):.0f}" if len(d) else "-"
        detected = np.isfinite(r.delay_ms)
        ident = f"{r.correct.sum()}/{detected.sum()}" if detected.any() else "-"
        lines.append(f"| {r.name} | {r.episodes} | {100 * r.success.mean():.0f} % | {delay} | {ident} | {int(r.false_alarm.sum())} | "
                     f"{np.median(r.rms):.3f} / {r.rms.max():.3f} | {np.median(r.max_dev):.2f} |")
        notes += r.notes
    return "\n".join(lines + [f"\n* {n}" for n in dict.fromkeys(notes)])


TARGETS = {"mid-one": lambda a: mid_flight("one", a.episodes, a.seed), "mid-two": lambda a: mid_flight("two", a.episodes, a.seed),
           "healthy": lambda a: healthy(a.episodes, a.seed), "lose-one-heavy": lambda a: lose_one_heavy(a.episodes, a.seed)}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--only", default=",".join(TARGETS), help=f"comma-separated subset of {','.join(TARGETS)}")
    args = ap.parse_args(argv)
    results = []
    for name in args.only.split(","):
        t0 = time.time()
        results.append(TARGETS[name](args))
        print(f"{name}: {time.time() - t0:.0f} s", flush=True)
    print(table(results))


if __name__ == "__main__":
    main()
