"""The evaluation's figures read at a glance: no value label of the bar charts overlaps another
or a scenario name, and the trajectory plots mark each failure the episode had."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from propfail.training.plots import bar_figure, trajectory_figure  # noqa: E402

POLICIES = ("LQR", "RecoveryController", "learned", "learned (MidFlightAny-v0)", "spin-up after detection")


def _results(n_scenarios: int) -> dict:
    """Many scenarios, some policies not flown, one not available, near-equal values side by
    side (the case that printed "100%100%99%")."""
    out = {}
    for i in range(n_scenarios):
        per = {}
        for j, p in enumerate(POLICIES):
            if (i + j) % 4 == 3:
                continue  # not flown here
            per[p] = {"success_rate": 1.0 - 0.01 * ((i + j) % 2), "altitude_loss_median_m": [0.0, 250.0, 0.06, 1.1][(i + j) % 4]}
        per["learned (MidFlightOneOrTwo-v0)"] = {"available": False, "note": "none ships"}
        out[f"scenario number {i} with a long name"] = per
    return out


def _boxes(fig):
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    values, names = [], []
    for a in fig.axes:
        values += [t.get_window_extent(r) for t in a.texts]
        names += [t.get_window_extent(r) for t in a.get_yticklabels() if t.get_text()]
    return values, names


def test_bar_labels_and_names_do_not_overlap():
    import matplotlib.pyplot as plt

    results = _results(10)
    fig = bar_figure(results)
    values, names = _boxes(fig)
    flown = sum(len(per) for per in results.values())
    assert len(values) == 2 * flown and len(names) == len(results)
    for a, b in itertools.combinations(values, 2):
        assert not a.overlaps(b), (a, b)
    for a, b in itertools.combinations(names, 2):
        assert not a.overlaps(b), (a, b)
    texts = {t.get_text() for a in fig.axes for t in a.texts}
    assert {"100%", "99%", "n/a", "250", "0"} <= texts
    plt.close(fig)


def _log(failure_time, steps=300):
    obs = np.zeros((steps, 1, 26), dtype=np.float32)
    return {"alive": np.ones((steps, 1), dtype=bool), "dt": np.array(0.01), "obs": obs, "terminated": np.array([False]),
            "failure_time": np.array([failure_time], dtype=np.float64)}


def test_trajectories_mark_each_failure():
    import matplotlib.pyplot as plt

    # one policy's episode saw both failures, the other ended before the second
    logs = {"a": _log([np.inf, 1.5, np.inf, 0.5]), "b": _log([np.inf, np.inf, np.inf, 0.5])}
    fig = trajectory_figure("Successive-v0", logs)
    assert sorted(t.get_text() for t in fig.axes[0].texts) == ["failure (2)", "failure (4)"]
    for a in fig.axes:
        xs = sorted(line.get_xdata()[0] for line in a.get_lines() if line.get_linestyle() == "--")
        assert xs == [0.5, 1.5]
    plt.close(fig)
    fig = trajectory_figure("healthy hover", {"a": _log([np.inf] * 4)})
    assert not fig.axes[0].texts
    plt.close(fig)
