"""The evaluation's figures: episode 0 of a scenario per policy, and the bar chart (matplotlib,
imported when drawing). `trajectory_figure` and `bar_figure` return the figure, the `plot_`
functions save it."""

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
    """Saves `trajectory_figure(name, logs)` to `path`."""
    plt = _pyplot()
    fig = trajectory_figure(name, logs)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def trajectory_figure(name: str, logs: dict[str, dict[str, np.ndarray]]) -> Any:
    """Position error and |omega| of episode 0 for each policy's log (`run_scenario`), with a
    dashed line at each failure the episode had, labelled with the propellers lost then. An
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
    for t_fail, props in _failures(logs):
        for a in ax:
            a.axvline(t_fail, color="0.3", linestyle="--", linewidth=1.0, zorder=0)
        ax[0].annotate(f"failure ({', '.join(map(str, props))})", (t_fail, 1.0), xycoords=("data", "axes fraction"),
                       xytext=(2, -3), textcoords="offset points", ha="left", va="top", rotation=90, fontsize=8,
                       color="0.2", bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.7, "pad": 0.5})
    for j, lab in enumerate(["x - x_sp [m]", "y - y_sp [m]", "z - z_sp [m]"]):
        ax[j].set_ylabel(lab)
    ax[3].set_ylabel("|omega| [rad/s]")
    ax[3].set_xlabel("time [s]")
    ax[0].legend(fontsize=8)
    note = " (X: the episode terminated)" if any_crashed else ""
    fig.suptitle(f"{name}: episode 0 of the evaluation set{note}", fontsize=10)
    fig.tight_layout()
    return fig


def _failures(logs: dict[str, dict[str, np.ndarray]]) -> list[tuple[float, tuple[int, ...]]]:
    """Episode 0's failures, [(time in s, the propellers (1..4) that fail then)], from every
    log's true failure times (the same episode under every policy; one that ended first saw
    fewer of them)."""
    times: dict[float, set[int]] = {}
    for log in logs.values():
        ft = np.asarray(log.get("failure_time", np.full((1, 4), np.inf)), dtype=np.float64)[0]
        for i in np.flatnonzero(np.isfinite(ft)):
            times.setdefault(float(ft[i]), set()).add(int(i) + 1)
    return [(t, tuple(sorted(p))) for t, p in sorted(times.items())]


def _metres(v: float) -> str:
    """A bar label in metres: whole metres from 10 m, one decimal from 1 m, else 2 digits."""
    return f"{v:.0f}" if v >= 10 else f"{v:.1f}" if v >= 1 else f"{v:.2g}"


#: Inches per bar: 17 px at the saved 100 dpi, so a 7.5 pt value label (~10 px) fits beside its bar.
_ROW_IN = 0.17


def bar_figure(results: dict[str, dict[str, dict[str, Any]]]) -> Any:
    """The figure of `plot_bars`: horizontal bars, one row per scenario and policy that ran on it
    (scenario names on the y axis, read across without running together), each row's value
    printed at the end of its bar; a policy that was asked for but is not there (`available`
    False) a grey "n/a" in its row; policies not flown on a scenario take no row."""
    plt = _pyplot()
    from matplotlib.ticker import PercentFormatter

    names = list(results)
    policies = sorted({p for r in results.values() for p in r})
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    color = {p: colors[j % len(colors)] for j, p in enumerate(policies)}
    # Rows from the top: each scenario's policies, then a gap of half a row.
    rows: list[tuple[float, str, str]] = []
    centres: list[float] = []
    y = 0.0
    for s in names:
        ran = [p for p in policies if p in results[s]]
        centres.append(y + (len(ran) - 1) / 2)
        rows += [(y + k, s, p) for k, p in enumerate(ran)]
        y += len(ran) + 0.6
    height = 1.3 + _ROW_IN * max(y, 2.0)
    fig, ax = plt.subplots(1, 2, figsize=(11, height), sharey=True)
    top = max([results[s][p].get("altitude_loss_median_m") or 0.0 for _, s, p in rows] + [1.0])
    panels = ((ax[0], "success_rate", "{:.0%}".format, 0.012), (ax[1], "altitude_loss_median_m", _metres, 0.03))
    for a, key, fmt, floor in panels:
        for yi, s, p in rows:
            entry = results[s][p]
            v = None if entry.get("available") is False else entry.get(key)
            if v is None:
                a.annotate("n/a", (0, yi), xytext=(3, 0), textcoords="offset points", va="center", fontsize=7.5,
                           color="0.45", style="italic")
                continue
            c = color[p]
            a.barh(yi, v, 0.8, color=c, edgecolor=c, linewidth=1.0)
            if v == 0:  # a thin outlined box, so that it reads "0", not "not run"
                a.barh(yi, floor, 0.8, facecolor="none", edgecolor=c, linewidth=1.2)
            a.annotate(fmt(v), (max(v, floor), yi), xytext=(3, 0), textcoords="offset points", va="center", fontsize=7.5)
        for edge in np.cumsum([sum(p in results[s] for p in policies) + 0.6 for s in names])[:-1]:
            a.axhline(edge - 0.8, color="0.85", linewidth=0.8)
    ax[0].set_xlim(0, 1.17)
    ax[0].xaxis.set_major_formatter(PercentFormatter(1.0))
    ax[0].set_xlabel("success rate")
    ax[1].set_xscale("symlog", linthresh=1.0)
    ax[1].set_xlim(0, top * 5)
    ax[1].set_xlabel("median altitude loss [m] (symmetric-log axis: linear below 1 m)")
    ax[0].set_yticks(centres, names, fontsize=8.5)
    ax[0].set_ylim(y - 0.6 + 0.2, -0.8)
    ax[0].tick_params(axis="y", length=0)
    handles = [plt.Rectangle((0, 0), 1, 1, color=color[p]) for p in policies]
    ncol = min(len(policies), 3 if len(policies) > 4 else 4)
    fig.legend(handles, policies, loc="upper center", ncol=ncol, fontsize=8.5, frameon=False)
    legend_rows = -(-len(policies) // ncol)
    fig.tight_layout(rect=(0, 0, 1, 1 - (0.12 + 0.2 * legend_rows) / height))
    return fig


def plot_bars(results: dict[str, dict[str, dict[str, Any]]], path: str) -> None:
    """Success rate and median altitude loss per scenario and policy (`bar_figure`), each bar
    labelled with its value: a 0 % success is an outlined bar with "0%" beside it, a policy
    asked for but not there "n/a"; the altitude axis is symmetric-log (linear below 1 m)."""
    plt = _pyplot()
    fig = bar_figure(results)
    fig.savefig(path, dpi=100)
    plt.close(fig)
