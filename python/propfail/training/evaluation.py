"""Baseline vs learned on fixed, seeded, randomised scenarios (`propfail evaluate`,
`training/evaluate.py`; the command line is `propfail.cli.evaluate`).

For every scenario, all episodes run in one native vector env (env i seeded with seed + i), so
every policy sees identical start states and vehicles; `propfail.envs.success` judges them.
`write_results` keeps the deterministic figures (`metrics.json`, `episodes.csv`) apart from the
wall-clock timings (`timings.json`), so a rerun reproduces the tracked files byte for byte.

In-flight scenarios (`Scenario.in_flight`: the failure at an unknown moment, or never) fly the
`RecoveryController` and the `IndiController` as the baselines and are judged on the truth only: the true state
(`true_obs`) and `info["failure_time"]`, never the noisy or failure-hiding observation the
policy flew on; the detection figures compare that truth with the controller's `detections`.
"""

from __future__ import annotations

import csv
import json
import os
import dataclasses
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from .. import _core
from .._layout import OBS_DIM, STATE
from .._progress import ProgressLog, progress_bar
from ..envs.scenario import ANY, ONE_OR_TWO, SCENARIOS, Scenario, scenario
from ..envs.success import (detection_metrics, episode_metrics, healthy_spin_up, response_delay, summarise,
                      summarise_detections)
import gymnasium as gym
from ..policies import PolicyFolderError, IndiController, LqrPolicy, RecoveryController, env_config, load_policy, policy_dir, policy_root
from ..policies.spinup import DetectedSpinUp
from .plots import plot_bars, plot_trajectories

__all__ = ["Scenario", "SCENARIOS", "scenario", "run_scenario", "evaluate_policy", "evaluate_handovers", "evaluate",
           "MissingPolicyError", "progress_bar", "write_results", "markdown_table", "in_flight_table", "TIMING_KEYS",
           "learned_name", "ONE_OR_TWO", "ANY",
           "BASELINE", "INDI", "SPIN_UP_AFTER_DETECTION", "NO_LEARNED_IN_FLIGHT"]

#: Summary keys that hold wall-clock timings: `write_results` puts them in `timings.json`, not in
#: `metrics.json` (which stays the same from run to run).
TIMING_KEYS = ("wall_s",)


class MissingPolicyError(RuntimeError):
    """A learned policy the evaluation was asked for cannot be loaded (not shipped, not found
    under `$PROPFAIL_POLICIES`, or stable-baselines3 missing)."""


def learned_name(env_id: str) -> str:
    """The results' name of another task's learned policy on a scenario (`Scenario.also_learned`)."""
    return f"learned ({env_id.split('/')[-1]})"


#: The in-flight baseline's name in the results.
BASELINE = "RecoveryController"
#: The second baseline of the in-flight scenarios.
INDI = "INDI"
#: The spin-up schedule started at the RecoveryController's three-lost detection.
SPIN_UP_AFTER_DETECTION = "spin-up after detection"
#: The "learned" entry of an in-flight scenario without a shipped policy.
NO_LEARNED_IN_FLIGHT = "no learned policy ships for this in-flight task"

def run_scenario(sc: Scenario, policy: Any, episodes: int, seed: int, repeat: int = 1, progress: Any = None,
                 log_actions: bool = False) -> dict[str, np.ndarray]:
    """Flies `episodes` episodes in one vector env; returns per-step logs (T, N, ...): `obs` after
    each step, heights `z` (m), `alive` before it; and per env `terminated`, `first_obs`,
    `start_z` (m), `failure_time` (N, 4; s, inf while intact, from `info`, as of the episode's
    last step), and the control period `dt` (s).
    An in-flight scenario (`sc.in_flight`) logs the truth instead (`true_obs`: the observation
    layout rebuilt from the true state, the mask zero) and adds per env `end_step` (the last control step of the episode) and, where
    the policy has them, its `detections`.
    With `repeat` > 1 the batch holds `repeat` copies of the same episodes one after the other
    (env c * episodes + j is seeded seed + j: common random numbers for a policy search).
    `progress` (a `progress_bar`, optional) gets its `total` (control steps) and one `update`
    per step; it changes nothing that is computed. `log_actions`: also `actions` (T, N, 4)."""
    n_envs = episodes * repeat
    venv = gym.make_vec(sc.env_id, num_envs=n_envs, vectorization_mode="vector_entry_point",
                        autoreset_mode=gym.vector.AutoresetMode.DISABLED, **sc.env_kwargs)
    cfg = venv.config
    venv.reset(seed=seed)
    for c in range(1, repeat):  # the core seeds env i with seed + i (wrapping u64)
        block = np.zeros(n_envs, dtype=bool)
        block[c * episodes:(c + 1) * episodes] = True
        venv.batch.reset(seed=(seed - c * episodes) % 2**64, mask=block)
    obs = venv.batch.observe()
    first_obs = obs.copy()
    start_z = venv.batch.states()[:, STATE["pos"]][:, 2].copy()
    alive = np.ones(n_envs, dtype=bool)
    terminated_any = np.zeros(n_envs, dtype=bool)
    steps = cfg.max_episode_steps
    log_obs = np.zeros((steps, n_envs, OBS_DIM), dtype=np.float32)
    log_z = np.zeros((steps, n_envs))
    log_alive = np.zeros((steps, n_envs), dtype=bool)
    log_act = np.zeros((steps if log_actions else 0, n_envs, 4), dtype=np.float32)
    episode_start = np.ones(n_envs, dtype=bool)
    truth = sc.in_flight
    failure_time = np.full((n_envs, 4), np.inf)
    if truth:
        setpoint, kappa_f = np.array(cfg.setpoint), float(cfg.vehicle.kappa_f)
        first_obs = true_obs(venv.batch.states(), setpoint, kappa_f, venv.batch.truth()[0])
    if progress is not None:
        progress.total = steps
        progress.refresh()
    state = None  # a recurrent policy's hidden state (SB3's), carried from step to step
    for k in range(steps):
        if state is None:  # (a policy without memory need not take a state at all)
            action, state = policy.predict(obs, episode_start=episode_start, deterministic=True)
        else:
            action, state = policy.predict(obs, state=state, episode_start=episode_start, deterministic=True)
        episode_start[:] = False
        if log_actions:
            log_act[k] = action
        obs, _, term, trunc, info = venv.step(np.asarray(action, dtype=np.float32))
        log_alive[k] = alive
        states = venv.batch.states()
        if truth:
            log_obs[k] = true_obs(states, setpoint, kappa_f, np.asarray(info["effectiveness"]))
        else:
            log_obs[k] = obs
        failure_time = np.where(alive[:, None], np.asarray(info["failure_time"], dtype=np.float64), failure_time)
        log_z[k] = states[:, STATE["pos"]][:, 2]
        terminated_any |= term & alive
        alive &= ~(term | trunc)
        if progress is not None:
            progress.update(1)
        if not alive.any():
            break
    venv.close()
    log = {"obs": log_obs[: k + 1], "z": log_z[: k + 1], "alive": log_alive[: k + 1], "terminated": terminated_any,
           "first_obs": first_obs, "start_z": start_z, "dt": np.array(cfg.control_dt), "failure_time": failure_time}
    if log_actions:
        log["actions"] = log_act[: k + 1]
    if truth:
        live = log["alive"]
        # control steps flown: the observation at step end_step (after the last one) is the episode's last
        log["end_step"] = np.where(live.any(axis=0), live.shape[0] - np.argmax(live[::-1], axis=0), 0)
        detections = getattr(policy, "detections", None)
        if detections is not None:
            log["detections"] = detections
    return log


def true_obs(states: np.ndarray, setpoint: np.ndarray, kappa_f: float, effectiveness: np.ndarray) -> np.ndarray:
    """The observation (N, 26) float32 of the true states (`batch.states()`) as an ideal sensor
    shows them, whatever the env's sensors and `observe_failure` hide: the core's `true_obs`."""
    return _core.true_obs(np.ascontiguousarray(states, dtype=np.float64), np.ascontiguousarray(setpoint, dtype=np.float64),
                          float(kappa_f), np.ascontiguousarray(effectiveness, dtype=np.float64))


def in_flight_metrics(sc: Scenario, log: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """`episode_metrics` of an in-flight log, the time to recover after the first failure (s;
    0 where the vehicle never left the hold through it; NaN without a failure or a success),
    and, where the policy reported detections, `detection_metrics`."""
    m = episode_metrics(sc.rule, log)
    m["healthy_spin_up"] = healthy_spin_up(log["obs"], log["alive"], log["failure_time"], float(log["dt"]))
    first = log["failure_time"].min(axis=1)
    m["recover_after_failure"] = np.where(np.isfinite(first), np.maximum(m["time_to_recover"] - first, 0.0), np.nan)
    if "detections" in log:
        m.update(detection_metrics(log["detections"], log["failure_time"], float(log["dt"]), log["end_step"]))
    elif "unfailed_actions" in log:
        m["first_failure_s"] = first
        m["detection_delay_ms"] = response_delay(log["actions"], log["unfailed_actions"], log["failure_time"], float(log["dt"]),
                                                 log["end_step"])
    return m


def summarise_in_flight(m: dict[str, np.ndarray]) -> dict[str, Any]:
    """`summarise`, the median time to recover after the failure and, with detections,
    `summarise_detections`."""
    s = summarise(m)
    v = m["recover_after_failure"][np.isfinite(m["recover_after_failure"])]
    s["recover_after_failure_median_s"] = float(np.median(v)) if v.size else None
    s["healthy_spin_up_rate"] = float(np.mean(m["healthy_spin_up"]))
    if "false_alarm" in m:
        s.update(summarise_detections(m))
    elif "detection_delay_ms" in m:  # a network's response (`response_delay`)
        failed = np.isfinite(m["first_failure_s"])
        d = m["detection_delay_ms"][np.isfinite(m["detection_delay_ms"])]
        s["detection_delay_median_ms"] = float(np.percentile(d, 50)) if d.size else None
        s["detection_delay_p90_ms"] = float(np.percentile(d, 90)) if d.size else None
        s["missed_detection_rate"] = float(np.mean(~np.isfinite(m["detection_delay_ms"][failed]))) if failed.any() else None
    return s


def with_failure_deferred(sc: Scenario, env: Any) -> Scenario:
    """`sc` with its failures drawn as before but timed after the episode's end: the same
    episodes (the draws of the failure stream are the same), flown with no failure."""
    cfg = env_config(env)
    failures = cfg.kwargs().get("failures")
    if not isinstance(failures, dict):
        raise ValueError(f"{sc.name}: no drawn failures to defer")
    later = float(cfg.kwargs().get("episode_seconds", 0.0)) + 1000.0
    return dataclasses.replace(sc, env_kwargs={**sc.env_kwargs, "failures": {**failures, "time": (later, later)}})


def evaluate_policy(sc: Scenario, policy: Any, episodes: int, seed: int) -> dict[str, Any]:
    """`summarise` of one policy on one scenario."""
    return summarise(episode_metrics(sc.rule, run_scenario(sc, policy, episodes, seed)))


def evaluate_handovers(policy: Any, settings: Sequence[dict[str, float] | None], scenarios: Sequence[Scenario], episodes: int,
                       seed: int):
    """A residual policy (`LearnedPolicy`) with each hand-over setting (None: none) on each
    scenario: yields (setting, scenario, summary)."""
    for h in settings:
        for sc in scenarios:
            yield h, sc, evaluate_policy(sc, policy.with_handover(h), episodes, seed)


def load_learned(env_id: str, path: str | None = None, say: Callable[[str], None] = print):
    """The shipped (or `path`'s) learned policy, or None (said why) where there is none."""
    try:
        return load_policy(env_id, path)
    except (FileNotFoundError, ImportError, PolicyFolderError) as e:
        say(f"  (no learned policy for {env_id}: {e})")
        return None


def _load_all_learned(env_ids: Sequence[str], learned: dict[str, str], allow_missing: bool,
                      say: Callable[[str], None]) -> dict[str, Any]:
    """Each task's learned policy, loaded before anything is flown; raises `MissingPolicyError`
    naming every one that cannot be loaded (unless `allow_missing`: then they are skipped)."""
    found: dict[str, Any] = {}
    missing: list[str] = []
    for env_id in dict.fromkeys(env_ids):
        policy = load_learned(env_id, learned.get(env_id), say=missing.append if not allow_missing else say)
        if policy is not None:
            found[env_id] = policy
    if missing:
        raise MissingPolicyError(
            "learned policies were asked for but cannot be loaded:\n" + "\n".join(missing)
            + f"\n(policy root: {policy_root()}; PROPFAIL_POLICIES overrides it; --policy ENV_ID=PATH gives one "
              "folder; --no-learned evaluates the LQR alone; SB3 policies need the train extra)")
    return found


def evaluate(scenarios: Sequence[Scenario], episodes: int, seed: int, learned: dict[str, str] | None = None,
             plot_dir: str | None = None, say: Callable[[str], None] = print, progress: bool | None = None,
             allow_missing: bool = False) -> tuple[dict[str, dict[str, dict[str, Any]]], list[dict[str, Any]]]:
    """The LQR and (unless `learned` is None) the learned policy of each scenario's task
    (`learned` maps env ids to policy folders; others get the shipped one). Every learned
    policy is loaded first: one that cannot be raises `MissingPolicyError` before anything is
    flown (with `allow_missing`, its scenarios run with the LQR alone). Returns the summaries
    {scenario: {policy: summary (+ wall_s)}} and one row per episode; with `plot_dir`, one
    trajectory plot per scenario and the bar chart. `progress`: a bar per scenario and policy
    on stderr (None: when stderr is a terminal). `say` gets a first line and one per finished
    scenario (`ProgressLog`: episodes done, elapsed, time left), which a log file reads too.
    In-flight scenarios (module doc) fly the `RecoveryController` (`BASELINE`), the spin-up
    after detection (`Scenario.spin_up`), the LQR where the lost set is fixed and the learned
    policy where one loads (a shipped one missing is no error there: its entry is
    `{"available": False, "note": NO_LEARNED_IN_FLIGHT}`, "n/a" in the tables); with
    `plot_dir` their bar chart is `in_flight.png`."""
    # Not every in-flight task ships a learned policy: only one asked for by path must load.
    checked = [sc.learned_id for sc in scenarios if not sc.in_flight or (learned is not None and sc.learned_id in learned)]
    preloaded = {} if learned is None else _load_all_learned(checked, learned, allow_missing, say)
    available = set(preloaded)
    results: dict[str, dict[str, dict[str, Any]]] = {}
    rows: list[dict[str, Any]] = []
    say(f"{len(scenarios)} scenarios x {episodes} episodes, seed {seed}; a line as each one ends")
    log_lines = ProgressLog([_planned_work(sc, learned) for sc in scenarios], [episodes] * len(scenarios), say)
    for sc in scenarios:
        probe = gym.make(sc.env_id, **sc.env_kwargs)
        missing: dict[str, dict[str, Any]] = {}
        if sc.in_flight:
            policies = _in_flight_policies(sc, probe)
            if learned is not None:
                policy = preloaded.pop(sc.learned_id, None) if sc.learned_id in learned else None
                if policy is None:
                    policy = load_learned(sc.learned_id, learned.get(sc.learned_id), say)
                if policy is not None:
                    policies["learned"] = policy
                else:
                    missing["learned"] = {"available": False, "note": NO_LEARNED_IN_FLIGHT}
                for other in sc.also_learned:
                    policy = load_learned(other, learned.get(other), say)
                    if policy is not None:
                        policies[learned_name(other)] = policy
                    else:
                        missing[learned_name(other)] = {"available": False, "note": NO_LEARNED_IN_FLIGHT}
        else:
            policies = {"LQR": LqrPolicy.for_env(probe)}
            if learned is not None and sc.env_id in available:
                # A fresh policy per scenario (the first one's is the one the check loaded).
                policy = preloaded.pop(sc.env_id, None)
                if policy is None:
                    policy = load_learned(sc.env_id, learned.get(sc.env_id), say)
                if policy is not None:
                    policies["learned"] = policy
        deferred = with_failure_deferred(sc, probe) if sc.in_flight and isinstance(env_config(probe).kwargs().get("failures"), dict) else None
        probe.close()
        logs = {}
        results[sc.name] = {}
        for name, pol in policies.items():
            t0 = time.perf_counter()
            network = sc.in_flight and getattr(pol, "detections", None) is None and deferred is not None
            with progress_bar(f"{sc.name} / {name}", progress, unit="step") as bar:
                log = run_scenario(sc, pol, episodes, seed, progress=bar, log_actions=network)
            if network:  # its detection: where its actions part from those of the same flight unfailed
                log["unfailed_actions"] = run_scenario(deferred, pol, episodes, seed, log_actions=True)["actions"]
            if sc.in_flight:
                m = in_flight_metrics(sc, log)
                s = summarise_in_flight(m)
            else:
                m = episode_metrics(sc.rule, log)
                s = summarise(m)
            s["wall_s"] = round(time.perf_counter() - t0, 2)
            results[sc.name][name] = s
            logs[name] = log
            for i in range(episodes):
                rows.append({"scenario": sc.name, "policy": name, "episode": i, "seed": seed + i,
                             **{k: _cell(v[i]) for k, v in m.items()}})
        results[sc.name].update(missing)
        if plot_dir is not None:
            plot_trajectories(sc.name, logs, os.path.join(plot_dir, f"trajectory_{sc.name.replace(' ', '_')}.png"))
        log_lines.done(sc.name)
    if plot_dir is not None:
        first = {n: r for n, r in results.items() if not _is_in_flight(n, r)}
        later = {n: r for n, r in results.items() if _is_in_flight(n, r)}
        if first:
            plot_bars(first, os.path.join(plot_dir, "baseline_vs_learned.png"))
        if later:
            plot_bars(later, os.path.join(plot_dir, "in_flight.png"))
    return results, rows


#: A classical policy (LQR, RecoveryController, a spin-up law) against a network's cost per
#: simulated second in the time-left estimate (both in the core; about 1:4 in `propfail
#: evaluate`'s timings, the env's steps included).
_RUST_POLICY_COST = 0.25


def _is_network(env_id: str, path: str | None) -> bool:
    """Whether the learned policy of `env_id` (or the folder `path`) is a network (a saved SB3
    model, `*.zip`), whose steps cost more than a law's; read from the folder, not loaded."""
    folder = Path(path) if path is not None else policy_dir(env_id)
    try:
        return any(folder.glob("*.zip"))
    except OSError:
        return False


def _planned_work(sc: Scenario, learned: dict[str, str] | None) -> float:
    """A scenario's expected cost for the time-left estimate: simulated seconds per episode
    times the policies it flies, a network counting 1 (in flight 2: its unfailed rerun) and a
    Rust policy `_RUST_POLICY_COST`. Read from the registration and the policy folders, so
    nothing is built; only the estimate depends on it."""
    kwargs = {**gym.spec(sc.env_id).kwargs, **sc.env_kwargs}
    seconds = float(kwargs.get("episode_seconds") or 10.0)
    if sc.in_flight:
        laws, ids, runs = 1 + bool(kwargs.get("lost")) + sc.spin_up, (sc.learned_id, *sc.also_learned), 2
    else:
        laws, ids, runs = 1, (sc.env_id,), 1
    nets = 0
    for env_id in ids if learned is not None else ():
        if _is_network(env_id, learned.get(env_id)):
            nets += 1
        else:
            laws += 1
    return seconds * (runs * nets + _RUST_POLICY_COST * laws)


def _cell(v: Any) -> Any:
    """One episode's figure as a CSV cell: bool, int or float."""
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (np.integer, int)):
        return int(v)
    return float(v)


def _in_flight_policies(sc: Scenario, env: Any) -> dict[str, Any]:
    """The baselines of an in-flight scenario: the RecoveryController and INDI; with `spin_up`, the
    spin-up schedule after its detection; where the env's lost set is fixed, the paper's LQR."""
    policies: dict[str, Any] = {BASELINE: RecoveryController.for_env(env), INDI: IndiController.for_env(env)}
    if env_config(env).lost:
        policies["LQR"] = LqrPolicy.for_env(env)
    if sc.spin_up:
        policies[SPIN_UP_AFTER_DETECTION] = DetectedSpinUp.for_env(env, after_pair=sc.spin_up_after_pair)
    return policies


def _is_in_flight(name: str, per: dict[str, dict[str, Any]]) -> bool:
    """Whether a result belongs to an in-flight scenario: by its name in `SCENARIOS`, else by
    its figures (a summary with detection or truth-only figures)."""
    for sc in SCENARIOS:
        if sc.name == name:
            return sc.in_flight
    return any("recover_after_failure_median_s" in s or s.get("available") is False for s in per.values())


def write_results(out: str, seed: int, episodes: int, results: dict[str, Any], rows: list[dict[str, Any]]) -> list[str]:
    """`<out>/metrics.json` (the summaries, deterministic: the same seed gives the same file),
    `<out>/episodes.csv` (one row per episode) and `<out>/timings.json` (the wall-clock seconds
    per scenario and policy, `TIMING_KEYS`; git-ignored). Returns the paths written."""
    figures = {sc: {p: {k: v for k, v in s.items() if k not in TIMING_KEYS} for p, s in per.items()} for sc, per in results.items()}
    timings = {sc: {p: {k: s[k] for k in TIMING_KEYS if k in s} for p, s in per.items()} for sc, per in results.items()}
    paths = [os.path.join(out, n) for n in ("metrics.json", "episodes.csv", "timings.json")]
    with open(paths[0], "w") as f:
        json.dump({"seed": seed, "episodes": episodes, "results": figures}, f, indent=2)
    with open(paths[1], "w", newline="") as f:
        # the first rows' columns first (the original scenarios' rows unchanged), then what the
        # in-flight ones add (empty where a row has none)
        w = csv.DictWriter(f, fieldnames=list(dict.fromkeys(k for r in rows for k in r)), restval="")
        w.writeheader()
        w.writerows(rows)
    with open(paths[2], "w") as f:
        total = sum(t.get("wall_s", 0.0) for per in timings.values() for t in per.values())
        json.dump({"seed": seed, "episodes": episodes, "total_wall_s": round(total, 2), "results": timings}, f, indent=2)
        f.write("\n")
    return paths


def markdown_table(results: dict[str, dict[str, dict[str, Any]]]) -> str:
    """The evaluation table of RESULTS.md (the original scenarios; `in_flight_table` has the
    in-flight ones)."""
    fmt = lambda v, d=2: "-" if v is None else f"{v:.{d}f}"  # noqa: E731
    lines = ["| scenario | policy | success | terminated | alt. loss median / p90 / max (m) | lost <= 3 m | recover median (s) | RMS after (m) | mean thrust (N) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for sc_name, per in results.items():
        if _is_in_flight(sc_name, per):
            continue
        for name, s in per.items():
            lines.append(f"| {sc_name} | {name} | {s['success_rate']:.0%} | {s['terminated_rate']:.0%} | "
                         f"{fmt(s['altitude_loss_median_m'])} / {fmt(s['altitude_loss_p90_m'])} / {fmt(s['altitude_loss_max_m'])} | "
                         f"{s['altitude_loss_within_3m_rate']:.0%} | "
                         f"{fmt(s['time_to_recover_median_s'])} | {fmt(s['rms_after_recovery_median_m'], 3)} | {fmt(s['mean_total_thrust_N'])} |")
    return "\n".join(lines)


def in_flight_table(results: dict[str, dict[str, dict[str, Any]]]) -> str:
    """The in-flight scenarios' table (truth-based figures; "-" where a figure does not apply,
    "n/a" for a policy that is not there). False alarms: episodes whose controller left its
    healthy mode before the first failure (with no failure: at all). A network's detection is its
    response (`propfail.envs.success.response_delay`). Healthy spin-ups: |r| > 5 rad/s before
    the first failure."""
    fmt = lambda v, d=2: "-" if v is None else f"{v:.{d}f}"  # noqa: E731
    pct = lambda v: "-" if v is None else f"{v:.0%}"  # noqa: E731
    lines = ["| scenario | policy | success | terminated | alt. loss median / max (m) | RMS after (m) | recover after failure median (s) "
             "| detection delay median / p90 (ms) | missed | identification errors | false alarms | healthy spin-ups |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for sc_name, per in results.items():
        if not _is_in_flight(sc_name, per):
            continue
        for name, s in per.items():
            if s.get("available") is False:
                lines.append(f"| {sc_name} | {name} | n/a | n/a | n/a | n/a | n/a | n/a | n/a | n/a | n/a | n/a |")
                continue
            delay = "-" if s.get("detection_delay_median_ms") is None else \
                f"{s['detection_delay_median_ms']:.0f} / {s['detection_delay_p90_ms']:.0f}"
            fa = "-" if "false_alarm_rate" not in s else f"{s['false_alarm_rate']:.0%}"
            lines.append(f"| {sc_name} | {name} | {s['success_rate']:.0%} | {s['terminated_rate']:.0%} | "
                         f"{fmt(s['altitude_loss_median_m'])} / {fmt(s['altitude_loss_max_m'])} | "
                         f"{fmt(s['rms_after_recovery_median_m'], 3)} | {fmt(s.get('recover_after_failure_median_s'))} | {delay} | "
                         f"{pct(s.get('missed_detection_rate'))} | {pct(s.get('identification_error_rate'))} | {fa} | "
                         f"{pct(s.get('healthy_spin_up_rate'))} |")
    return "\n".join(lines)
