"""The evaluation's figures: episode 0 of a scenario per policy, and the bar chart (matplotlib,
imported when drawing)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import OBS


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_trajectories(name: str, logs: dict[str, dict[str, np.ndarray]], path: str) -> None:
    """Position error and |omega| of episode 0 for each policy's log (`run_scenario`)."""
    plt = _pyplot()
    fig, ax = plt.subplots(4, 1, figsize=(7, 8), sharex=True)
    for policy, log in logs.items():
        alive = log["alive"][:, 0]
        k = np.flatnonzero(alive)[-1] + 1 if alive.any() else 0
        t = np.arange(1, k + 1) * float(log["dt"])
        o = log["obs"][:k, 0]
        pos = o[:, OBS["pos"]]
        for j, lab in enumerate(["x - x_sp [m]", "y - y_sp [m]", "z - z_sp [m]"]):
            ax[j].plot(t, pos[:, j], label=policy)
            ax[j].set_ylabel(lab)
        ax[3].plot(t, np.linalg.norm(o[:, OBS["rates"]], axis=1), label=policy)
    ax[3].set_ylabel("|omega| [rad/s]")
    ax[3].set_xlabel("time [s]")
    ax[0].legend(fontsize=8)
    fig.suptitle(f"{name}: episode 0 of the evaluation set", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_bars(results: dict[str, dict[str, dict[str, Any]]], path: str) -> None:
    """Success rate and median altitude loss per scenario and policy."""
    plt = _pyplot()
    names = list(results)
    policies = sorted({p for r in results.values() for p in r})
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    w = 0.8 / max(1, len(policies))
    for j, p in enumerate(policies):
        x = np.arange(len(names)) + j * w
        ax[0].bar(x, [results[s].get(p, {}).get("success_rate", 0) for s in names], w, label=p)
        ax[1].bar(x, [results[s].get(p, {}).get("altitude_loss_median_m") or 0 for s in names], w, label=p)
    for a, lab in zip(ax, ["success rate", "median altitude loss [m]"]):
        a.set_xticks(np.arange(len(names)) + 0.4 - w / 2, names, rotation=20, fontsize=8)
        a.set_ylabel(lab)
    ax[1].set_yscale("symlog", linthresh=1.0)
    ax[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
