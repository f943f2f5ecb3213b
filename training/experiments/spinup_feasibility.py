"""Which of a task's vehicles does the best trajectory we know of arrest in time?

`spinup_trajectory_search.py --vehicle ...` searches the three-lost spin-up of one vehicle (the
law sees that vehicle: a physical question, not a policy's) from a level hover. Run on a grid of
inertia ratios I_zz / I_xx and masses (f_max 7.6 N), it gives the least altitude found per grid
point. This script reads those searches and, for each task row, the share of its vehicle
distribution whose grid floor is within the row's bound:

- per mass, the floor is interpolated linearly in the inertia ratio, and the ratio where it
  crosses the bound, r*, is found (r* is below the grid if every point is within it);
- r* is interpolated linearly in the thrust-to-weight ratio T/W = f_max / (m g) between the
  masses, and extrapolated linearly beyond them (the spread's f_max 7-8 N is taken through T/W
  alone, an approximation: f_max also sets the torques);
- a row's vehicles are drawn as the env draws them (mass, I_xx = I_yy and I_zz each on its own
  uniform scale, f_max uniform), and the share with ratio >= r*(T/W) is the row's ceiling.

What the ceiling means: the share of the row's vehicles on which a trajectory we found, flown from
the level hover with the failure known at once and the vehicle known exactly, arrests and holds
within the bound. It is not a proof: a better search may find lower floors (the nominal search
took ~290 k episodes; a grid point here 36 k), and a policy that must sense the vehicle, or a
failure detected in flight, does worse. A row whose target is above its ceiling is beyond what
we know how to fly. Beside each ceiling, the one a search finding every floor 10 m lower would give.

    python training/experiments/spinup_feasibility.py --out results/experiments/spinup_trajectory/feasibility.json
    # with the optimal-control floors where they are lower (spinup_optimal_control.py grid)
    python training/experiments/spinup_feasibility.py --optimal results/experiments/spinup_optimal/grid \
        --out results/experiments/spinup_optimal/feasibility.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

import propfail

REPO = Path(__file__).resolve().parents[2]
SEARCHES = REPO / "results" / "experiments" / "spinup_trajectory"
#: The grid: each folder holds one `spinup_trajectory_search.py` summary (the command in it).
GRID = ("stage2", "izz_0.85", "izz_0.90", "izz_0.95", "izz_0.85_m0.45", "izz_0.90_m0.45",
        "izz_0.90_m0.55", "izz_0.95_m0.55", "izz_1.00_m0.55")
#: A check of the ratio as the variable: the ratio reached through I_xx (x 1.1) instead of I_zz.
CHECK = "ixx_1.10"
#: The sensitivity reported beside each ceiling: every floor this much lower (m).
LOWER_BY = 10.0
#: Task rows: (name, mass range, inertia scale range (each axis group its own draw), f_max range, bound m).
ROWS = (
    ("LoseThree-v0 hover", (0.95, 1.05), (0.95, 1.05), (7.6, 7.6), 100.0),
    ("LoseThree-v0 vehicle spread", (0.9, 1.1), (0.9, 1.1), (7.0, 8.0), 120.0),
    ("MidFlightThree-v0 / MidFlightAny-v0's three at once", (0.9, 1.1), (0.9, 1.1), (7.6, 7.6), 100.0),
)


def optimal_floors(folder: Path) -> dict[tuple[float, float], float]:
    """(mass kg, ratio x nominal rounded to 3) -> the optimal-control floor (m) of each grid point
    that has one (`spinup_optimal_control.py grid` summaries in `folder`)."""
    out = {}
    for f in sorted(folder.glob("summary*.json")):
        for v in json.loads(f.read_text())["vehicles"]:
            if v["floor_m"] is not None:
                out[(round(v["vehicle"]["mass"], 6), round(v["ratio"], 3))] = float(v["floor_m"])
    return out


def grid_points(folders: list[Path], optimal: dict[tuple[float, float], float] | None = None) -> list[dict]:
    """One record per search: its vehicle's inertia ratio (x nominal), T/W and floor (m); with
    `optimal`, the lower of the search's floor and the optimal-control one."""
    nominal = propfail.Vehicle.paper(f_max=7.6)
    ratio0 = nominal.inertia_total[2] / nominal.inertia_total[0]
    pts = []
    for f in folders:
        s = json.loads((f / "summary.json").read_text())
        v = nominal.replace(**s.get("start_vehicle", {})) if s.get("start_vehicle") else nominal
        fam = s["families"]
        floor = min(x["best_loss_m"] for x in fam.values() if x["best_loss_m"] is not None)
        ratio = round(v.inertia_total[2] / v.inertia_total[0] / ratio0, 6)
        oc = (optimal or {}).get((round(v.mass, 6), round(ratio, 3)))
        if oc is not None and oc < floor:
            floor = oc
        pts.append({"search": f.name, "ratio": ratio, "optimal_control_m": oc,
                    "mass_kg": v.mass, "t_w": round(v.f_max / (v.mass * v.gravity), 6), "floor_m": floor,
                    "held_within_100m": any(bool(x["best_success"]) for x in fam.values()) or (oc is not None and oc <= 100.0),
                    "evaluations": sum(x["evaluations"] for x in fam.values())})
    return pts


def _mass_row(pts: list[dict], mass_kg: float) -> np.ndarray:
    """(2, K): the inertia ratios and floors (m) of one mass's grid points, by ratio."""
    return np.array(sorted((p["ratio"], p["floor_m"]) for p in pts if p["mass_kg"] == mass_kg)).T


def crossing(pts: list[dict], bound: float) -> list[tuple[float, float]]:
    """(T/W, r*) per mass: the inertia ratio where the floor crosses `bound`."""
    out = []
    for m in sorted({p["mass_kg"] for p in pts}):
        t_w = next(p["t_w"] for p in pts if p["mass_kg"] == m)
        r, fl = _mass_row(pts, m)
        if len(r) < 2:
            continue
        if fl.min() > bound:  # nowhere within: extrapolate from the two highest ratios
            i = len(r) - 2
        elif fl.max() <= bound:  # everywhere within: extrapolate from the two lowest
            i = 0
        else:
            i = int(np.nonzero((fl[:-1] > bound) & (fl[1:] <= bound))[0][0])
        out.append((t_w, float(r[i] + (bound - fl[i]) * (r[i + 1] - r[i]) / (fl[i + 1] - fl[i]))))
    return sorted(out)


def draw_vehicles(mass: tuple, inertia: tuple, f_max: tuple, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A row's vehicles as the env draws them: their inertia ratios (x nominal) and T/W."""
    rng = np.random.default_rng(seed)
    v = propfail.Vehicle.paper(f_max=7.6)
    m = v.mass * rng.uniform(*mass, n)
    ratio = rng.uniform(*inertia, n) / rng.uniform(*inertia, n)  # I_zz scale / I_xx scale
    return ratio, rng.uniform(*f_max, n) / (m * v.gravity)


def ceiling(cross: list[tuple[float, float]], ratio: np.ndarray, t_w: np.ndarray) -> float:
    """The share of the vehicles (`draw_vehicles`) with ratio >= r*(T/W), r* linear in T/W (extrapolated)."""
    tw, rs = np.array(cross).T
    slope = np.polyfit(tw, rs, 1)[0] if len(tw) > 1 else 0.0
    r_star = np.interp(t_w, tw, rs)
    r_star = np.where(t_w < tw[0], rs[0] + slope * (t_w - tw[0]), r_star)
    r_star = np.where(t_w > tw[-1], rs[-1] + slope * (t_w - tw[-1]), r_star)
    return float((ratio >= r_star).mean())


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--searches", nargs="*", default=[str(SEARCHES / g) for g in GRID], help="search folders")
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None, help="write the grid, crossings and ceilings here (JSON)")
    ap.add_argument("--optimal", default=None, help="also the optimal-control floors of this folder "
                    "(spinup_optimal_control.py grid), the lower of the two per grid point")
    args = ap.parse_args(argv)
    pts = grid_points([Path(f) for f in args.searches], optimal_floors(Path(args.optimal)) if args.optimal else None)
    print("grid (I_zz/I_xx x nominal, mass, T/W: least altitude lost found)")
    for p in sorted(pts, key=lambda p: (p["mass_kg"], p["ratio"])):
        print(f"  ratio {p['ratio']:.3f}  m {p['mass_kg']:.3f} kg  T/W {p['t_w']:.3f}: {p['floor_m']:6.1f} m"
              f"{'' if p['held_within_100m'] else '  (not held within 100 m)'}")
    check = None
    if (SEARCHES / CHECK / "summary.json").exists():
        c = grid_points([SEARCHES / CHECK])[0]
        pred = float(np.interp(c["ratio"], *_mass_row(pts, c["mass_kg"])))
        check = {**c, "interpolated_from_i_zz_row_m": round(pred, 2)}
        print(f"check, ratio {c['ratio']:.3f} through I_xx x 1.1: {c['floor_m']:.1f} m found; the I_zz row "
              f"interpolates {pred:.1f} m")
    rows = {}
    for name, mass, inertia, f_max, bound in ROWS:
        cross = crossing(pts, bound)
        ratio, t_w = draw_vehicles(mass, inertia, f_max, args.samples, args.seed)
        c = {"ceiling": ceiling(cross, ratio, t_w), "ratio_below_0.9": float((ratio < 0.9).mean()),
             "t_w_range": [float(t_w.min()), float(t_w.max())]}
        # how much the ceiling moves if a better search found floors LOWER_BY m lower everywhere
        lower = ceiling(crossing(pts, bound + LOWER_BY), ratio, t_w)
        rows[name] = {"bound_m": bound, "mass_scale": mass, "inertia_scale": inertia, "f_max_n": f_max,
                      "ratio_crossing_by_t_w": [[round(a, 4), round(b, 4)] for a, b in cross], **c,
                      f"ceiling_floors_{LOWER_BY:.0f}m_lower": lower}
        print(f"{name} (<= {bound:.0f} m): r* by T/W " + ", ".join(f"{a:.2f}: {b:.3f}" for a, b in cross)
              + f" -> ceiling {100 * c['ceiling']:.1f} % (ratio < 0.9: {100 * c['ratio_below_0.9']:.1f} %;"
              f" floors {LOWER_BY:.0f} m lower: {100 * lower:.1f} %)")
    if args.out:
        res = {"command": "python training/experiments/spinup_feasibility.py " + " ".join(
            argv if argv is not None else sys.argv[1:]), "samples": args.samples, "seed": args.seed,
            "grid": pts, "check": check, "rows": rows}
        Path(args.out).write_text(json.dumps(res, indent=1) + "\n")


if __name__ == "__main__":
    main()
