"""The evaluation's figures: episode 0 of a scenario per policy, and the bar chart (matplotlib,
imported when drawing)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._layout import OBS


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_trajectories(name: str, logs: dict[str, dict[str, np.ndarray]], path: str) -> None:
    """Position error and |omega| of episode 0 for each policy's log (`run_scenario`). An
    episode that terminated (crash, bounds or divergence) ends in a cross on every panel and says
    so in the legend; one that ran to the time limit just ends."""
    plt = _pyplot()
    fig, ax = plt.subplots(4, 1, figsize=(7, 8), sharex=True)
    any_crashed = False
    for policy, log in logs.items():
        alive = log["alive"][:, 0]
        k = np.flatnonzero(alive)[-1] + 1 if alive.any() else 0
        t = np.arange(1, k + 1) * float(log["dt"])
        o = log["obs"][:k, 0]
        pos = o[:, OBS["pos"]]
        crashed = bool(log["terminated"][0]) and k > 0
        label = f"{policy} (terminated at {t[-1]:.2f} s)" if crashed else policy
        series = [pos[:, 0], pos[:, 1], pos[:, 2], np.linalg.norm(o[:, OBS["rates"]], axis=1)]
        for j, y in enumerate(series):
            (line,) = ax[j].plot(t, y, label=label)
            if crashed:
                ax[j].plot(t[-1], y[-1], marker="X", markersize=9, color=line.get_color(), markeredgecolor="k",
                           markeredgewidth=0.6, linestyle="none")
        any_crashed |= crashed
        if crashed:
            ax[2].annotate("terminated", (t[-1], pos[-1, 2]), xytext=(6, 0), textcoords="offset points",
                           fontsize=8, va="center", color=line.get_color())
    for j, lab in enumerate(["x - x_sp [m]", "y - y_sp [m]", "z - z_sp [m]"]):
        ax[j].set_ylabel(lab)
    ax[3].set_ylabel("|omega| [rad/s]")
    ax[3].set_xlabel("time [s]")
    ax[0].legend(fontsize=8)
    note = " (X: the episode terminated)" if any_crashed else ""
    fig.suptitle(f"{name}: episode 0 of the evaluation set{note}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _metres(v: float) -> str:
    """A bar label in metres: whole metres from 10 m, one decimal from 1 m, else 2 digits."""
    return f"{v:.0f}" if v >= 10 else f"{v:.1f}" if v >= 1 else f"{v:.2g}"


def plot_bars(results: dict[str, dict[str, dict[str, Any]]], path: str) -> None:
    """Success rate and median altitude loss per scenario and policy, each bar labelled with its
    value: a 0 % success is an outlined bar with "0%" over it, a policy not run on a scenario
    "n/a" (no bar); the altitude axis is symmetric-log (linear below 1 m)."""
    plt = _pyplot()
    from matplotlib.ticker import PercentFormatter

    names = list(results)
    policies = sorted({p for r in results.values() for p in r})
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.4))
    w = 0.8 / max(1, len(policies))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, p in enumerate(policies):
        x = np.arange(len(names)) + j * w
        c = colors[j % len(colors)]
        for a, key, fmt in ((ax[0], "success_rate", "{:.0%}".format), (ax[1], "altitude_loss_median_m", _metres)):
            vals = [results[s].get(p, {}).get(key) for s in names]
            heights = [0.0 if v is None else v for v in vals]
            bars = a.bar(x, heights, w, label=p, color=c, edgecolor=c, linewidth=1.0)
            # A zero-height bar is a thin outlined box, so that it reads "0", not "not run".
            zero = [xi for xi, v in zip(x, vals) if v == 0]
            if zero:
                floor = 0.012 if key == "success_rate" else 0.03
                a.bar(zero, [floor] * len(zero), w, facecolor="none", edgecolor=c, linewidth=1.2)
            labels = ["n/a" if v is None else fmt(v) for v in vals]
            a.bar_label(bars, labels=labels, fontsize=7, padding=2)
    ax[0].set_ylabel("success rate")
    ax[0].set_ylim(0, 1.12)
    ax[0].yaxis.set_major_formatter(PercentFormatter(1.0))
    ax[1].set_yscale("symlog", linthresh=1.0)
    top = max([results[s].get(p, {}).get("altitude_loss_median_m") or 0.0 for s in names for p in policies] + [1.0])
    ax[1].set_ylim(0, top * 3)
    ax[1].set_ylabel("median altitude loss [m]\n(symmetric-log axis: linear below 1 m)")
    for a in ax:
        a.set_xticks(np.arange(len(names)) + 0.4 - w / 2, names, rotation=20, fontsize=8)
    handles, labels = ax[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(policies), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    fig.savefig(path, dpi=100)
    plt.close(fig)
