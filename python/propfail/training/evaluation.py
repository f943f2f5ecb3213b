"""Baseline vs learned on fixed, seeded, randomised scenarios (`propfail evaluate`,
`training/evaluate.py`; the command line is `propfail.training.evaluate_cli`).

For every scenario, all episodes run in one native vector env (env i seeded with seed + i), so
every policy sees identical start states and vehicles; `propfail.training.metrics` judges them.
`write_results` keeps the deterministic figures (`metrics.json`, `episodes.csv`) apart from the
wall-clock timings (`timings.json`), so a rerun reproduces the tracked files byte for byte.
"""

from __future__ import annotations

import csv
import json
import os
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from .. import OBS_DIM
from .._progress import progress_bar
from .metrics import ARREST, HOLD, SuccessRule, episode_metrics, summarise

__all__ = ["Scenario", "SCENARIOS", "scenario", "run_scenario", "evaluate_policy", "evaluate_handovers", "evaluate",
           "MissingPolicyError", "progress_bar", "write_results", "markdown_table", "TIMING_KEYS"]

#: Summary keys that hold wall-clock timings: `write_results` puts them in `timings.json`, not in
#: `metrics.json` (which stays the same from run to run).
TIMING_KEYS = ("wall_s",)


class MissingPolicyError(RuntimeError):
    """A learned policy the evaluation was asked for cannot be loaded (not shipped, not found
    under `$PROPFAIL_POLICIES`, or stable-baselines3 missing)."""


@dataclass(frozen=True)
class Scenario:
    """A named start distribution (env id and kwargs) and the rule that judges its episodes."""

    name: str
    env_id: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    rule: SuccessRule = HOLD


#: The evaluation set (RESULTS.md).
SCENARIOS = (
    Scenario("LoseOne-v0", "propfail/LoseOne-v0"),
    Scenario("LoseTwo-v0", "propfail/LoseTwo-v0"),
    Scenario("LoseThree-v0", "propfail/LoseThree-v0", rule=ARREST),
    Scenario("LoseThree-v0 r0 10-20", "propfail/LoseThree-v0", {"start_yaw_rate": (10.0, 20.0)}, rule=ARREST),
    Scenario("LoseThree-v0 r0 20-35", "propfail/LoseThree-v0", {"start_yaw_rate": (20.0, 35.0)}, rule=ARREST),
)


def scenario(name: str) -> Scenario:
    """The evaluation scenario called `name`."""
    for sc in SCENARIOS:
        if sc.name == name:
            return sc
    raise ValueError(f"scenario: unknown {name!r}; known: {[s.name for s in SCENARIOS]}")


def run_scenario(sc: Scenario, policy: Any, episodes: int, seed: int, repeat: int = 1, progress: Any = None) -> dict[str, np.ndarray]:
    """Flies `episodes` episodes in one vector env; returns per-step logs (T, N, ...): `obs` after
    each step, heights `z` (m), `alive` before it; and per env `terminated`, `first_obs`,
    `start_z` (m), and the control period `dt` (s).
    With `repeat` > 1 the batch holds `repeat` copies of the same episodes one after the other
    (env c * episodes + j is seeded seed + j: common random numbers for a policy search).
    `progress` (a `progress_bar`, optional) gets its `total` (control steps) and one `update`
    per step; it changes nothing that is computed."""
    import gymnasium as gym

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
    start_z = venv.batch.states()[:, 2].copy()
    alive = np.ones(n_envs, dtype=bool)
    terminated_any = np.zeros(n_envs, dtype=bool)
    steps = cfg.max_episode_steps
    log_obs = np.zeros((steps, n_envs, OBS_DIM), dtype=np.float32)
    log_z = np.zeros((steps, n_envs))
    log_alive = np.zeros((steps, n_envs), dtype=bool)
    episode_start = np.ones(n_envs, dtype=bool)
    if progress is not None:
        progress.total = steps
        progress.refresh()
    for k in range(steps):
        action, _ = policy.predict(obs, episode_start=episode_start, deterministic=True)
        episode_start[:] = False
        obs, _, term, trunc, _ = venv.step(np.asarray(action, dtype=np.float32))
        log_alive[k] = alive
        log_obs[k] = obs
        log_z[k] = venv.batch.states()[:, 2]
        terminated_any |= term & alive
        alive &= ~(term | trunc)
        if progress is not None:
            progress.update(1)
        if not alive.any():
            break
    venv.close()
    return {"obs": log_obs[: k + 1], "z": log_z[: k + 1], "alive": log_alive[: k + 1], "terminated": terminated_any,
            "first_obs": first_obs, "start_z": start_z, "dt": np.array(cfg.control_dt)}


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
    import propfail

    try:
        return propfail.load_policy(env_id, path)
    except (FileNotFoundError, ImportError) as e:
        say(f"  (no learned policy for {env_id}: {e})")
        return None


def _load_all_learned(env_ids: Sequence[str], learned: dict[str, str], allow_missing: bool,
                      say: Callable[[str], None]) -> dict[str, Any]:
    """Each task's learned policy, loaded before anything is flown; raises `MissingPolicyError`
    naming every one that cannot be loaded (unless `allow_missing`: then they are skipped)."""
    from ..policies import policy_root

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
    on stderr (None: when stderr is a terminal)."""
    import gymnasium as gym

    from ..policies import LqrPolicy

    preloaded = {} if learned is None else _load_all_learned([sc.env_id for sc in scenarios], learned, allow_missing, say)
    available = set(preloaded)
    results: dict[str, dict[str, dict[str, Any]]] = {}
    rows: list[dict[str, Any]] = []
    for sc in scenarios:
        say(f"{sc.name}: {episodes} episodes, seed {seed}")
        probe = gym.make(sc.env_id, **sc.env_kwargs)
        policies: dict[str, Any] = {"LQR": LqrPolicy.for_env(probe)}
        if learned is not None and sc.env_id in available:
            # A fresh policy per scenario (the first one's is the one the check loaded).
            policy = preloaded.pop(sc.env_id, None)
            if policy is None:
                policy = load_learned(sc.env_id, learned.get(sc.env_id), say)
            if policy is not None:
                policies["learned"] = policy
        logs = {}
        results[sc.name] = {}
        for name, pol in policies.items():
            t0 = time.perf_counter()
            with progress_bar(f"{sc.name} / {name}", progress, unit="step") as bar:
                log = run_scenario(sc, pol, episodes, seed, progress=bar)
            m = episode_metrics(sc.rule, log)
            s = summarise(m)
            s["wall_s"] = round(time.perf_counter() - t0, 2)
            results[sc.name][name] = s
            logs[name] = log
            for i in range(episodes):
                rows.append({"scenario": sc.name, "policy": name, "episode": i, "seed": seed + i,
                             **{k: (float(v[i]) if v.dtype != bool else bool(v[i])) for k, v in m.items()}})
        if plot_dir is not None:
            from .plots import plot_trajectories

            plot_trajectories(sc.name, logs, os.path.join(plot_dir, f"trajectory_{sc.name.replace(' ', '_')}.png"))
    if plot_dir is not None:
        from .plots import plot_bars

        plot_bars(results, os.path.join(plot_dir, "baseline_vs_learned.png"))
    return results, rows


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
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    with open(paths[2], "w") as f:
        total = sum(t.get("wall_s", 0.0) for per in timings.values() for t in per.values())
        json.dump({"seed": seed, "episodes": episodes, "total_wall_s": round(total, 2), "results": timings}, f, indent=2)
        f.write("\n")
    return paths


def markdown_table(results: dict[str, dict[str, dict[str, Any]]]) -> str:
    """The evaluation table of RESULTS.md."""
    fmt = lambda v, d=2: "-" if v is None else f"{v:.{d}f}"  # noqa: E731
    lines = ["| scenario | policy | success | terminated | alt. loss median / p90 / max (m) | lost <= 3 m | recover median (s) | RMS after (m) | mean thrust (N) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for sc_name, per in results.items():
        for name, s in per.items():
            lines.append(f"| {sc_name} | {name} | {s['success_rate']:.0%} | {s['terminated_rate']:.0%} | "
                         f"{fmt(s['altitude_loss_median_m'])} / {fmt(s['altitude_loss_p90_m'])} / {fmt(s['altitude_loss_max_m'])} | "
                         f"{s['altitude_loss_within_3m_rate']:.0%} | "
                         f"{fmt(s['time_to_recover_median_s'])} | {fmt(s['rms_after_recovery_median_m'], 3)} | {fmt(s['mean_total_thrust_N'])} |")
    return "\n".join(lines)
