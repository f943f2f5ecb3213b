"""Learning curves of training runs from their `progress.csv` (SB3 logger + `task/*` stats).

    python training/plot_curves.py RUN_DIR [RUN_DIR ...] --out figures/curves_LoseThree.png
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path


def read(run: Path) -> dict[str, list[float]]:
    with open(run / "progress.csv") as f:
        rows = list(csv.DictReader(f))
    cols: dict[str, list[float]] = {}
    for r in rows:
        if not r.get("time/total_timesteps"):
            continue
        for k, v in r.items():
            cols.setdefault(k, []).append(float(v) if v not in ("", None) else float("nan"))
    return cols


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
