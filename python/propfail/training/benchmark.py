"""The benchmark (`propfail benchmark`; protocol in `propfail.envs.protocol`, docs/benchmark.md):
train an algorithm from scratch on a task for the protocol's budget over N seeds (Ray Tune trials
of `train.py`, the sweep machinery: local by default, a cluster with `address`), score every run
by the protocol, and write the score table, the learning curves and rliable's interval plots.
`score_policy` scores any policy with SB3's `predict` the same way.

The aggregate is rliable's (Agarwal et al., NeurIPS 2021): the interquartile mean over runs with
a stratified-bootstrap 95 % interval (`interval_estimates`; the `benchmark` extra)."""

from __future__ import annotations

import csv
import json
import math
import warnings
from importlib import resources
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ..envs.protocol import EVAL_EPISODES, EVAL_SEED, TaskProtocol, budget_steps, iqm, task_protocol
from ..envs.scenario import Scenario
from ..envs.success import episode_metrics, summarise
from ..policies import load_policy
from . import sweep
from .evaluation import run_scenario
from .runs import env_name

__all__ = ["ALGOS", "hyperparams_file", "score_policy", "interval_estimates", "run_benchmark", "write_scores"]

#: The algorithms trained from scratch, each with its hyperparameter file (package data,
#: `benchmark_<algo>.yml`, keyed by task id as rl-baselines3-zoo's).
ALGOS = ("ppo", "sac", "td3", "recurrentppo")
#: Bootstrap replications of the intervals, and the seed that makes them reproducible.
BOOTSTRAP_REPS = 2000
BOOTSTRAP_SEED = 0


def hyperparams_file(algo: str) -> Path:
    """The benchmark's hyperparameter file of `algo`."""
    if algo not in ALGOS:
        raise ValueError(f"--algo: one of {', '.join(ALGOS)} (trained from scratch by the protocol), got {algo!r}")
    return Path(str(resources.files("propfail.training") / f"benchmark_{algo}.yml"))


def score_policy(env_id: str, policy: Any, episodes: int = EVAL_EPISODES, seed: int = EVAL_SEED) -> dict[str, Any]:
    """The protocol's score of `policy` (SB3's `predict`) on `env_id`: the success rate over
    `episodes` episodes seeded `seed + i` by the task's rule (on the true state in flight), with
    the evaluation table's other figures."""
    proto: TaskProtocol = task_protocol(env_id)
    sc = Scenario(env_id, env_id, {}, rule=proto.rule, in_flight=proto.in_flight)
    s = summarise(episode_metrics(proto.rule, run_scenario(sc, policy, episodes, seed)))
    return {"env_id": env_id, "score": s["success_rate"], "episodes": episodes, "seed": seed, **s}


def interval_estimates(scores: dict[str, Any], reps: int = BOOTSTRAP_REPS, seed: int = BOOTSTRAP_SEED,
                       ) -> dict[str, dict[str, float]]:
    """Per algorithm (`scores`: name -> (runs, tasks) scores): the IQM over runs and tasks and its
    stratified-bootstrap 95 % interval (rliable's `get_interval_estimates`, percentile method,
    `reps` replications from `seed`), and the mean."""
    try:
        from rliable import library as rly
        from rliable import metrics
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError('the benchmark\'s intervals need rliable: pip install "propfail[benchmark]"') from e
    mats = {k: np.atleast_2d(np.asarray(v, dtype=np.float64)) for k, v in scores.items()}
    if mats and any(m.ndim != 2 or m.shape[0] == 0 or not np.isfinite(m).all() for m in mats.values()):
        raise ValueError("scores: expected finite (runs, tasks) matrices with at least one run")
    # rliable's stratified resampling draws from numpy's global generator whatever `random_state`
    # says (arch 7 deprecates that argument): seeded here, and put back as it was.
    saved = np.random.get_state()
    try:
        np.random.seed(seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            points, intervals = rly.get_interval_estimates(mats, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=reps,
                                                           random_state=np.random.RandomState(seed))
    finally:
        np.random.set_state(saved)
    return {k: {"iqm": float(points[k][0]), "iqm_lo": float(intervals[k][0, 0]), "iqm_hi": float(intervals[k][1, 0]),
                "mean": float(mats[k].mean()), "runs": int(mats[k].shape[0]), "check_iqm": iqm(mats[k])} for k in mats}


def _load_run(env_id: str, folder: Path) -> Any:
    return load_policy(env_id, path=folder)


def _curve(folder: Path) -> tuple[np.ndarray, np.ndarray]:
    """A run's training success rate against env steps (its train_log.csv)."""
    steps, rate = [], []
    path = folder / "train_log.csv"
    if not path.is_file():  # a PPO / SAC run keeps SB3's progress.csv (the same columns)
        path = folder / "progress.csv"
    if path.is_file():
        with open(path) as f:
            for row in csv.DictReader(f):
                s, r = row.get("time/total_timesteps"), row.get("task/success_rate")
                if s and r:
                    steps.append(float(s))
                    rate.append(float(r))
    return np.array(steps), np.array(rate)


def write_scores(out: Path, algo: str, budget: str, rows: list[dict[str, Any]], curves: dict[str, list[tuple[np.ndarray, np.ndarray]]],
                 say: Callable[[str], None] = print) -> list[Path]:
    """`scores.csv` (a row per run), `table.md` (IQM and interval per task and over all tasks),
    `scores.json`, `curves.png` (the training success rate's mean and 95 % band against env
    steps) and `intervals.png` (rliable's interval estimates)."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    with open(out / "scores.csv", "w", newline="") as f:
        keys = ["algo", "env_id", "seed", "budget_steps", "score", "wall_s", "run"]
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k) for k in keys})
    written.append(out / "scores.csv")
    tasks = sorted({r["env_id"] for r in rows})
    seeds = sorted({r["seed"] for r in rows})
    per_task = {t: np.array([[r["score"] for r in rows if r["env_id"] == t]]).T for t in tasks}
    est = interval_estimates({t: m for t, m in per_task.items()})
    complete = [s for s in seeds if all(any(r["env_id"] == t and r["seed"] == s for r in rows) for t in tasks)]
    overall = None
    if len(tasks) > 1 and complete:
        mat = np.array([[next(r["score"] for r in rows if r["env_id"] == t and r["seed"] == s) for t in tasks] for s in complete])
        overall = interval_estimates({"all": mat})["all"]
    lines = [f"# {algo}, budget {budget} ({rows[0]['budget_steps'] if rows else 0:,} env steps)", "",
             "| task | runs | IQM | 95 % interval | mean | wall clock per run (s) |", "|---|---|---|---|---|---|"]
    for t in tasks:
        e = est[t]
        wall = np.median([r["wall_s"] for r in rows if r["env_id"] == t and r.get("wall_s") is not None] or [math.nan])
        lines.append(f"| {t} | {e['runs']} | {e['iqm']:.3f} | [{e['iqm_lo']:.3f}, {e['iqm_hi']:.3f}] | {e['mean']:.3f} | {wall:.0f} |")
    if overall is not None:
        lines.append(f"| all tasks | {overall['runs']} | {overall['iqm']:.3f} | [{overall['iqm_lo']:.3f}, {overall['iqm_hi']:.3f}] | "
                     f"{overall['mean']:.3f} | |")
    lines += ["", "Score: the protocol's success rate (docs/benchmark.md); IQM over runs with rliable's stratified bootstrap "
              "(2000 replications, seed 0)."]
    (out / "table.md").write_text("\n".join(lines) + "\n")
    written.append(out / "table.md")
    (out / "scores.json").write_text(json.dumps({"algo": algo, "budget": budget, "tasks": est, "all_tasks": overall,
                                                 "runs": rows}, indent=1, default=float) + "\n")
    written.append(out / "scores.json")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:  # pragma: no cover - plots need matplotlib
        say("matplotlib missing: no plots")
        return written
    fig, axes = plt.subplots(1, max(1, len(tasks)), figsize=(4.5 * max(1, len(tasks)), 3.2), squeeze=False)
    for ax, t in zip(axes[0], tasks):
        runs = [c for c in curves.get(t, []) if c[0].size]
        if runs:
            grid = np.linspace(0, max(c[0].max() for c in runs), 50)
            ys = np.array([np.interp(grid, c[0], c[1]) for c in runs])
            m, sd = ys.mean(axis=0), ys.std(axis=0)
            half = 1.96 * sd / math.sqrt(len(runs))
            ax.plot(grid, m, label=f"{algo} (mean of {len(runs)})")
            ax.fill_between(grid, np.clip(m - half, 0, 1), np.clip(m + half, 0, 1), alpha=0.3)
        ax.set_title(t.split("/")[-1])
        ax.set_xlabel("env steps")
        ax.set_ylabel("training success rate")
        ax.set_ylim(-0.02, 1.02)
    fig.tight_layout()
    fig.savefig(out / "curves.png", dpi=90)
    plt.close(fig)
    written.append(out / "curves.png")
    fig, ax = plt.subplots(figsize=(5, 0.6 + 0.45 * len(tasks)))
    names = tasks + (["all tasks"] if overall is not None else [])
    vals = [est[t] for t in tasks] + ([overall] if overall is not None else [])
    for i, (n, e) in enumerate(zip(names, vals)):
        ax.plot([e["iqm_lo"], e["iqm_hi"]], [i, i], lw=6, alpha=0.5, color="C0")
        ax.plot([e["iqm"]], [i], "k|", ms=12)
    ax.set_yticks(range(len(names)), [n.split("/")[-1] for n in names])
    ax.set_xlim(-0.02, 1.02)
    ax.set_xlabel(f"IQM of the score, {algo}, 95 % stratified-bootstrap interval")
    fig.tight_layout()
    fig.savefig(out / "intervals.png", dpi=90)
    plt.close(fig)
    written.append(out / "intervals.png")
    return written


def run_benchmark(algo: str, env_ids: Sequence[str], seeds: Sequence[int], budget: str, out: str | Path,
                  address: str | None = None, cpus: int | None = None, say: Callable[[str], None] = print) -> list[Path]:
    """Trains `algo` from scratch on every task of `env_ids` for `budget` over `seeds` (one Ray
    Tune trial per run, `propfail.training.sweep`; run folders `<out>/<EnvName>/seed<s>/`), scores
    each run by the protocol and writes the tables and plots into `out` (`write_scores`)."""
    steps = budget_steps(budget)
    hp = hyperparams_file(algo)
    try:  # the runs' records name it relative to the checkout they ran in, where they can
        hp = hp.resolve().relative_to(Path.cwd().resolve())
    except ValueError:
        pass
    for env_id in env_ids:
        task_protocol(env_id)
    out = Path(out)
    rows: list[dict[str, Any]] = []
    curves: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for env_id in env_ids:
        folder = out / env_name(env_id)
        say(f"[benchmark] {algo} on {env_id}: {len(seeds)} runs of {steps:,} env steps")
        sweep.run_sweep(env_id, algo, list(seeds), {}, folder, ["--total-steps", str(steps), "--hyperparams", str(hp)],
                        address=address, cpus=cpus, verbose=0)
        for s in seeds:
            run = folder / f"seed{s}"
            summary = json.loads((run / "summary.json").read_text()) if (run / "summary.json").is_file() else {}
            score = score_policy(env_id, _load_run(env_id, run))
            rows.append({"algo": algo, "env_id": env_id, "seed": int(s), "budget_steps": steps, "score": score["score"],
                         "wall_s": summary.get("learn_s") or summary.get("wall_s"), "run": str(run.relative_to(out))})
            curves.setdefault(env_id, []).append(_curve(run))
            say(f"[benchmark] {env_id} seed {s}: score {score['score']:.2f}")
    return write_scores(out, algo, str(budget), rows, curves, say)
