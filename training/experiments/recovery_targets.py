"""Measures the in-flight targets of `propfail.baselines.RecoveryController` (100 seeded episodes
each, seed 2026):

- `MidFlightOne-v0`, `MidFlightTwo-v0`: >= 95 % within 0.5 m of the setpoint over the last 2 s;
  median detection delay <= 50 ms with the right propellers identified;
- healthy 15 s hovers under "mocap" noise: no false alarm, position RMS <= 0.1 m;
- `LoseOne-v0` with `mass_scale=1.1`: >= 95 % by the 0.5 m rule.

and, not targets: `LqrPolicy` (the paper's PD cascade, told the lost set) on the same heavy
`LoseOne-v0` episodes for comparison, and the baseline column of the other new ids,
`MidFlightThree-v0` (the paper's three-lost LQR falls from a hover) and `Successive-v0`.

One table row per env: episodes, success (within 0.5 m over the last 2 s, not terminated),
median / p90 delay (ms) of every failure event's detection, identified (episodes whose detections
are the truth's cumulative lost sets, in order: the first loss, then the larger set after each
further one / episodes with a failure), episodes with a false alarm (a detection before its
failure, one too many, or any in a healthy flight), position RMS (m, over the whole episode,
median and max), largest deviation from the setpoint (m, median), mean height error over the
last 2 s (m, median; the mass-error offset shows here).

    python training/experiments/recovery_targets.py [--episodes 100] [--seed 2026] [--only mid-one,healthy,...]

The truth comes from the step `info` ("failure_time", "effectiveness"). Where the mid-flight
ids are not registered yet, the script builds them from the core's keywords (the issue's
definition: healthy hover at 10 m, `failures={"case": ..., "time": [1, 4]}`,
`observe_failure="none"`, `sensors="mocap"`, mass / inertia +-10 %, motor time constant +-20 %,
15 s; three lost and successive from 250 m with 7.6 N, 25 s) and marks the row with a `*`.
"""

from __future__ import annotations

import argparse
import math
import time
import warnings
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

import propfail
from propfail import OBS
from propfail.baselines import LqrPolicy, RecoveryController

#: The mid-flight ids as the issue defines them (used where they are not registered yet).
MID_FLIGHT = {"start_height": 10.0, "episode_seconds": 15.0, "observe_failure": "none", "sensors": "mocap", "mass_scale": (0.9, 1.1),
              "inertia_scale": (0.9, 1.1), "motor_time_scale": (0.8, 1.2), "random_yaw": True}
CASES = {"one": ("propfail/MidFlightOne-v0", "any-one"), "two": ("propfail/MidFlightTwo-v0", "any-opposing-pair"),
         "three": ("propfail/MidFlightThree-v0", "any-three"), "successive": ("propfail/Successive-v0", "successive")}
HIGH_START = {"f_max": 7.6, "start_height": 250.0, "bounds": (100.0, 100.0, 300.0), "episode_seconds": 25.0}
HIGH = {"three": HIGH_START, "successive": HIGH_START}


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
class Result:
    name: str
    episodes: int
    success: np.ndarray  # within 0.5 m over the last 2 s, not terminated
    delay_ms: list[float]  # every failure event's detection delay
    correct: np.ndarray  # the detections are the truth's cumulative lost sets, in order
    failed: np.ndarray  # episodes with a failure
    false_alarm: np.ndarray  # a detection before its failure, one too many, or in a healthy flight
    rms: np.ndarray
    max_dev: np.ndarray
    height_last: np.ndarray  # mean height error over the last 2 s (m)
    notes: list[str] = field(default_factory=list)


def events(failure_time: np.ndarray) -> list[tuple[float, tuple[int, ...]]]:
    """The failure events of one episode from its (4,) failure times: (time, cumulative lost set)."""
    times = sorted({float(t) for t in failure_time if math.isfinite(t)})
    return [(t, tuple(int(i) + 1 for i in np.flatnonzero(failure_time <= t))) for t in times]


def run(name: str, env: Any, seed: int, notes: list[str] | None = None, policy_class: Any = RecoveryController,
        **policy_kwargs: Any) -> Result:
    """Flies one vector env's episodes with one policy (a RecoveryController unless
    `policy_class` says otherwise); the truth from `info`."""
    obs, _ = env.reset(seed=seed)
    n = len(obs)
    cfg = propfail.policies.env_config(env)
    dt, steps = cfg.control_dt, cfg.max_episode_steps
    policy = policy_class.for_env(env, **policy_kwargs)
    errs = np.full((steps, n), np.nan)
    z = np.full((steps, n), np.nan)
    done = np.zeros(n, dtype=bool)
    terminated = np.zeros(n, dtype=bool)
    ftime = np.full((n, 4), math.inf)
    for t in range(steps):
        actions, _ = policy.predict(obs, episode_start=np.full(n, t == 0))
        obs, _, te, tr, info = env.step(actions)
        live = ~done
        errs[t] = np.where(live, np.linalg.norm(obs[:, OBS["pos"]], axis=1), np.nan)
        z[t] = np.where(live, obs[:, OBS["pos"]][:, 2], np.nan)
        terminated |= te & live
        if "failure_time" in info:
            ftime = np.where(live[:, None], np.asarray(info["failure_time"], dtype=float), ftime)
        elif cfg.lost:  # a core without the truth in `info`: the configured failure
            ftime[:, [p - 1 for p in cfg.lost]] = np.where(t * dt >= cfg.failure_time, cfg.failure_time, math.inf)
        done |= te | tr
        if done.all():
            break
    last = int(round(2.0 / dt))
    success = ~terminated & np.all(np.nan_to_num(errs[-last:], nan=np.inf) <= 0.5, axis=0)
    delays: list[float] = []
    correct = np.zeros(n, dtype=bool)
    false_alarm = np.zeros(n, dtype=bool)
    failed = np.zeros(n, dtype=bool)
    for j, dets in enumerate(getattr(policy, "detections", [[] for _ in range(n)])):
        truth = events(ftime[j])
        failed[j] = bool(truth)
        ok = len(dets) == len(truth)
        for i, (step, props) in enumerate(dets):
            if i >= len(truth) or step * dt < truth[i][0] - 1e-9:
                false_alarm[j] = True
                ok = False
                continue
            delays.append((step * dt - truth[i][0]) * 1e3)
            ok &= tuple(sorted(props)) == truth[i][1]
        correct[j] = ok and failed[j]
    rms = np.sqrt(np.nanmean(errs**2, axis=0))
    with warnings.catch_warnings():  # episodes that ended early have no last 2 s: nan
        warnings.simplefilter("ignore", RuntimeWarning)
        height = np.nanmean(z[-last:], axis=0)
    return Result(name, n, success, delays, correct, failed, false_alarm, rms, np.nanmax(errs, axis=0), height, notes or [])


def make_vec(env_id: str, n: int, **kwargs: Any):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode="disabled", **kwargs)


def new_id(key: str, episodes: int, seed: int) -> Result:
    env_id, draw = CASES[key]
    name = env_id.split("/")[1]
    if has_env(env_id):
        return run(name, make_vec(env_id, episodes), seed)
    kwargs = {**MID_FLIGHT, **HIGH.get(key, {})}
    env = make_vec("propfail/Quadrocopter-v0", episodes, failures={"case": draw, "time": [1.0, 4.0], "gap": [2.0, 4.0]}, **kwargs)
    return run(name + "*", env, seed, [f"{env_id} not registered yet: Quadrocopter-v0 with failures={{'case': {draw!r}, ...}} and {kwargs}"])


def healthy(episodes: int, seed: int) -> Result:
    env_id = CASES["one"][0]
    if has_env(env_id):
        return run(f"healthy 15 s ({env_id.split('/')[1]}, failures=[])", make_vec(env_id, episodes, failures=[]), seed)
    return run("healthy 15 s, mocap*", make_vec("propfail/Quadrocopter-v0", episodes, **MID_FLIGHT), seed)


def lose_one_heavy(episodes: int, seed: int) -> Result:
    return run("LoseOne-v0 mass_scale=1.1", make_vec("propfail/LoseOne-v0", episodes, mass_scale=1.1), seed)


def lose_one_heavy_lqr(episodes: int, seed: int) -> Result:
    """The paper's PD cascade on the same episodes, for comparison (it knows the lost set)."""
    r = run("LoseOne-v0 mass_scale=1.1, LqrPolicy", make_vec("propfail/LoseOne-v0", episodes, mass_scale=1.1), seed,
            policy_class=LqrPolicy)
    r.failed[:] = False  # it detects nothing: no identification column
    return r


def table(results: list[Result]) -> str:
    head = ("| env | episodes | success (0.5 m, last 2 s) | detection delay median / p90 (ms) | identified | false alarms "
            "| position RMS median / max (m) | largest deviation median (m) | height error last 2 s median (m) |")
    lines = [head, "|" + "---|" * 9]
    notes: list[str] = []
    for r in results:
        d = np.asarray(r.delay_ms)
        delay = f"{np.median(d):.0f} / {np.percentile(d, 90):.0f}" if len(d) else "-"
        ident = f"{int(r.correct.sum())}/{int(r.failed.sum())}" if r.failed.any() else "-"
        h = r.height_last[np.isfinite(r.height_last)]  # episodes that lasted
        height = f"{np.median(h):+.2f}" if len(h) else "-"
        lines.append(f"| {r.name} | {r.episodes} | {100 * r.success.mean():.0f} % | {delay} | {ident} | {int(r.false_alarm.sum())} | "
                     f"{np.median(r.rms):.3f} / {r.rms.max():.3f} | {np.median(r.max_dev):.2f} | {height} |")
        notes += r.notes
    return "\n".join(lines + [f"\n* {n}" for n in dict.fromkeys(notes)])


TARGETS = {
    "mid-one": lambda a: new_id("one", a.episodes, a.seed),
    "mid-two": lambda a: new_id("two", a.episodes, a.seed),
    "healthy": lambda a: healthy(a.episodes, a.seed),
    "lose-one-heavy": lambda a: lose_one_heavy(a.episodes, a.seed),
    "lose-one-heavy-lqr": lambda a: lose_one_heavy_lqr(a.episodes, a.seed),
    # Not targets: the baseline column of the other new ids (three lost falls from a hover).
    "mid-three": lambda a: new_id("three", a.episodes, a.seed),
    "successive": lambda a: new_id("successive", a.episodes, a.seed),
}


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
