"""Learning curves of training runs, or of a policy search (`--algo cmaes`, one panel column per
regime), from each run folder's `train_log.csv`. A PPO run folder written by `train.py` has SB3's
`progress.csv` (logger + `task/*` stats) instead, which is read when there is no `train_log.csv`;
the compact records kept in `results/runs/<run>/` hold its learning-curve columns as
`train_log.csv` (`propfail.training.runs.write_train_log`). The figures of `figures/`:

    python training/plot_curves.py results/runs/LoseOne-v0__ppo__0__residual results/runs/LoseTwo-v0__ppo__0__residual results/runs/LoseOne-v0__ppo__0__plain --out figures/curves_LoseOne_LoseTwo.png
    python training/plot_curves.py results/runs/LoseThree-v0__ppo__0__main --out figures/curves_LoseThree-v0.png
    python training/plot_curves.py results/runs/LoseThree-v0__cmaes__0 --out figures/search_LoseThree-v0.png
    python training/plot_curves.py results/runs/MidFlightOne-v0__dagger__0 results/runs/MidFlightTwo-v0__dagger__0 --out figures/curves_dagger.png

A DAgger run (`--algo dagger`, one row per round) gets its own panels against the round.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path


def log_file(run: Path) -> Path:
    """The run's learning-curve log: `train_log.csv`, else SB3's `progress.csv`."""
    for name in ("train_log.csv", "progress.csv"):
        if (run / name).exists():
            return run / name
    raise FileNotFoundError(f"{run}: neither train_log.csv nor progress.csv")


def is_search(run: Path) -> bool:
    """Whether the run is a policy search (its log has one row per regime and generation)."""
    with open(log_file(run), newline="") as f:
        return "regime" in next(csv.reader(f), [])


def read(run: Path) -> dict[str, list[float]]:
    with open(log_file(run)) as f:
        rows = list(csv.DictReader(f))
    cols: dict[str, list[float]] = {}
    for r in rows:
        if not r.get("time/total_timesteps"):
            continue
        for k, v in r.items():
            cols.setdefault(k, []).append(float(v) if v not in ("", None) else float("nan"))
    return cols


def is_dagger(run: Path) -> bool:
    """Whether the run is a DAgger run (its log has one row per round)."""
    with open(log_file(run), newline="") as f:
        return "round" in next(csv.reader(f), [])


def plot_dagger(runs: list[Path], out: str) -> None:
    """Per round: the student's success and crash rates in its own (noisy) rollouts, and the
    imitation loss on the aggregate, with the run's wall time in the legend."""
    import matplotlib.pyplot as plt

    logs = []
    for run in runs:
        with open(log_file(run)) as f:
            logs.append(list(csv.DictReader(f)))
    panels = [("student_success", "student success (own rollouts)"), ("student_crashes", "student crashes"),
              ("loss", "imitation loss (weighted MSE)")]
    if any("student_loss_median_m" in rows[0] for rows in logs):  # older logs lack it
        panels.append(("student_loss_median_m", "student altitude loss median (m)"))
    fig, ax = plt.subplots(len(panels), 1, figsize=(7, 2.2 * len(panels)), sharex=True)
    for i, (run, rows) in enumerate(zip(runs, logs)):
        r = [int(x["round"]) for x in rows]
        minutes = float(rows[-1]["wall_s"]) / 60.0
        for a, (key, label) in zip(ax, panels):
            if key in rows[0]:
                a.plot(r, [float(x[key]) for x in rows], marker=".", lw=1, color=f"C{i}", label=f"{run.name} ({minutes:.0f} min)")
            a.set_ylabel(label, fontsize=8)
    ax[2].set_yscale("log")
    ax[0].legend(fontsize=7)
    ax[-1].set_xlabel("DAgger round")
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")


def plot_search(run: Path, out: str) -> None:
    """Per regime: cost of the best candidate and of the population, the best candidate's
    success rate and median altitude loss, against the generation."""
    import matplotlib.pyplot as plt

    with open(run / "train_log.csv") as f:
        rows = list(csv.DictReader(f))
    regimes = list(dict.fromkeys(r["regime"] for r in rows))
    panels = [(("cost_mean_best", "cost_mean_population"), "cost (mean per episode)"), (("success_best",), "success, best candidate"),
              (("alt_loss_median_best",), "altitude loss median, best [m]")]
    fig, ax = plt.subplots(len(panels), len(regimes), figsize=(4 * len(regimes), 2.3 * len(panels)), sharex="col", squeeze=False)
    for j, name in enumerate(regimes):
        rs = [r for r in rows if r["regime"] == name]
        g = [int(r["generation"]) for r in rs]
        for i, (keys, label) in enumerate(panels):
            for k in keys:
                ax[i, j].plot(g, [float(r[k]) for r in rs], lw=1, label=k.replace("cost_mean_", ""))
            ax[i, 0].set_ylabel(label, fontsize=8)
        ax[0, j].set_title(f"{run.name}: {name}", fontsize=8)
        ax[0, j].set_yscale("log")
        ax[-1, j].set_xlabel("generation")
    ax[0, 0].legend(fontsize=7)
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if len(args.runs) == 1 and is_search(args.runs[0]):
        plot_search(args.runs[0], args.out)
        return
    if all(is_dagger(r) for r in args.runs):
        plot_dagger(args.runs, args.out)
        return

    panels = [
        ("rollout/ep_rew_mean", "episode return (normalised units)"),
        ("task/survival_rate", "survival (not terminated)"),
        ("task/alt_loss_median", "altitude loss, median [m]"),
        ("task/survival_r0_0_5", "survival, r0 < 5 rad/s"),
    ]
    fig, ax = plt.subplots(len(panels), 1, figsize=(7, 2.2 * len(panels)), sharex=True)
    for run in args.runs:
        c = read(run)
        x = [v / 1e6 for v in c["time/total_timesteps"]]
        for a, (key, label) in zip(ax, panels):
            if key in c:
                a.plot(x, c[key], label=run.name, lw=1)
            a.set_ylabel(label, fontsize=8)
    ax[0].legend(fontsize=7)
    ax[-1].set_xlabel("env steps [M]")
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
