"""The three-lost spin-up's optimum by optimal control (`propfail.training.optimal_control`:
multiple shooting with CasADi and IPOPT on the core's model), checked by flying each optimum's
commands open loop in the env (RESULTS.md section 6, "The optimum by optimal control").

    pip install -e ".[optimal,train]"
    # the nominal hover start, from the known 64.9 m trajectory, the trajectory search's best, the
    # shipped schedule and perturbations of the known, at horizons of 8 and 10 s
    python training/experiments/spinup_optimal_control.py nominal --out results/experiments/spinup_optimal
    # the trajectory map's grid of vehicles (mass x I_zz / I_xx), each from several guesses
    python training/experiments/spinup_optimal_control.py grid --out results/experiments/spinup_optimal/grid
    # vehicles drawn as MidFlightThree-v0 draws them (motors included), judged over 24 s
    python training/experiments/spinup_optimal_control.py vehicles --count 100 --seed 2026 \
        --out results/experiments/spinup_optimal/vehicles

Every solve starts from a guess of propeller 1's commands (the model flown open loop with them
gives the guess of the states) or a solution's states (`nominal-states`). An optimum counts
when IPOPT converges, its commands flown in the env lose what the model says (within 0.5 m) and
the paper's LQR, latched at the horizon, holds (the arrest rule over the last 2 s) by 10 s after
the episode's end (`env_held_late`); `env_held` says whether it holds by the end itself.
Each folder gets `summary.json` (every start: its guess, the optimum, the env's check, the wall
time) and the best trajectory per vehicle as `.npz`.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import propfail
from propfail.training import optimal_control as oc

REPO = Path(__file__).resolve().parents[2]
KNOWN = REPO / "data" / "spinup-best-nominal.npz"
SEARCH = REPO / "results" / "experiments" / "spinup_trajectory"
NOMINAL = propfail.Vehicle.paper(f_max=7.6)
#: The trajectory map's grid (RESULTS.md section 6): mass (kg), I_zz / I_xx as a fraction of the
#: nominal, and the trajectory search's folder there.
GRID = [(0.45, 0.85, "izz_0.85_m0.45"), (0.45, 0.90, "izz_0.90_m0.45"), (0.50, 0.85, "izz_0.85"),
        (0.50, 0.90, "izz_0.90"), (0.50, 0.95, "izz_0.95"), (0.50, 1.00, "stage2"), (0.55, 0.90, "izz_0.90_m0.55"),
        (0.55, 0.95, "izz_0.95_m0.55"), (0.55, 1.00, "izz_1.00_m0.55")]
AGREE_M = 0.5
#: The terminal set leaves the horizontal velocity free (the reduced model has no heading), so
#: the LQR may still be braking at the task's horizon: an optimum counts as a floor when the env
#: holds it this much later too, and `env_held` says whether it holds by the horizon itself.
LATE_S = 10.0


def search_best(folder: str, vehicle: propfail.Vehicle) -> tuple[np.ndarray, float] | None:
    """The trajectory search's best law for a grid point, flown on `vehicle`: its commands."""
    path = SEARCH / folder / "summary.json"
    if not path.exists():
        return None
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import spinup_trajectory_search as sts

    s = json.loads(path.read_text())
    fams = {k: v for k, v in s["families"].items() if v.get("best_params")}
    if not fams:
        return None
    best = min(fams.values(), key=lambda f: f["best_cost"])
    sts.START_VEHICLE.clear()
    sts.START_VEHICLE.update({"mass": vehicle.mass, "inertia_total": list(vehicle.inertia_total),
                              "sigma_mot": vehicle.sigma_mot})
    r = sts.fly([best["best_params"]], record=True)
    sts.START_VEHICLE.clear()
    return r["trajectory"]["action1"][:, 0].astype(np.float64), float(r["loss"][0])


def attempt(solver: oc.Solver, vehicle, name: str, guess: np.ndarray, episode_seconds: float,
            states: np.ndarray | None = None, guess_loss: float | None = None) -> tuple[dict, oc.Solution]:
    sol = solver.solve(vehicle, guess, guess_states=states)
    flown = oc.fly_commands(vehicle, sol.actions.astype(np.float32), episode_seconds, judge_s=(episode_seconds + LATE_S,))
    late = flown["held_at"][episode_seconds + LATE_S]
    ok = sol.success and late and abs(flown["loss_m"] - sol.loss_m) <= AGREE_M
    row = {"guess": name, "guess_loss_m": None if guess_loss is None else round(guess_loss, 3),
           "status": sol.status, "iterations": sol.iterations, "wall_s": round(sol.wall_s, 1),
           "loss_m": round(sol.loss_m, 3), "env_loss_m": round(flown["loss_m"], 3), "env_held": flown["held"],
           "env_held_late": late,
           "counts": bool(ok)}
    print(json.dumps(row), flush=True)
    return row, sol


def best_of(rows: list[dict], sols: list[oc.Solution]) -> tuple[dict | None, oc.Solution | None]:
    good = [(r, s) for r, s in zip(rows, sols) if r["counts"]]
    if not good:
        return None, None
    return min(good, key=lambda rs: rs[0]["env_loss_m"])


def save_best(path: Path, vehicle, sol: oc.Solution, episode_seconds: float) -> None:
    flown = oc.fly_commands(vehicle, sol.actions.astype(np.float32), episode_seconds)
    np.savez_compressed(path, actions=sol.actions.astype(np.float32), states=sol.states.astype(np.float32),
                        loss_m=sol.loss_m, env_loss_m=flown["loss_m"], env_z=flown["z"].astype(np.float32),
                        state_names=np.array(oc.STATE_NAMES))


GUESSES = ("shipped", "planned", "search", "nominal-commands", "nominal-states")


def guesses(vehicle, folder: str | None, nominal: oc.Solution | None, episode_seconds: float,
            which: tuple[str, ...] = GUESSES) -> list[tuple]:
    """(name, actions, states, flown loss) of the starts for one vehicle."""
    out = []
    shipped = oc.record_policy(vehicle, propfail.load_policy("propfail/LoseThree-v0"), episode_seconds)
    out.append(("shipped schedule", shipped["actions"], None, shipped["loss_m"]))
    if "planned" in which:
        planned = oc.record_policy(vehicle, propfail.load_policy("propfail/LoseThree-v0", kind="planned"), episode_seconds)
        out.append(("planner", planned["actions"], None, planned["loss_m"]))
    if folder is not None and "search" in which:
        sb = search_best(folder, vehicle)
        if sb is not None:
            out.append((f"trajectory search ({folder})", sb[0], None, sb[1]))
    if nominal is not None and "nominal-commands" in which:
        out.append(("nominal optimum's commands", nominal.actions, None, None))
    if nominal is not None and "nominal-states" in which:
        out.append(("nominal optimum's states", nominal.actions, nominal.states, None))
    return out


def run_nominal(a) -> dict:
    known = np.load(KNOWN)
    starts = [("known 64.9 m trajectory", known["action1"].astype(np.float64), float(known["loss_m"]))]
    best_search = SEARCH / "best_trajectory.npz"
    if best_search.exists():
        b = np.load(best_search)
        starts.append(("trajectory search's best (lsteer)", b["action1"].astype(np.float64), float(b["loss_m"])))
    shipped = oc.record_policy(NOMINAL, propfail.load_policy("propfail/LoseThree-v0"))
    starts.append(("shipped schedule", shipped["actions"], shipped["loss_m"]))
    rng = np.random.default_rng(a.seed)
    for i in range(a.perturbations):
        # a smooth random change of the known commands (a 0.1 s moving average of N(0, 0.5))
        noise = np.convolve(rng.normal(0.0, 0.5, 2000), np.ones(10) / 10, mode="same")
        starts.append((f"known + perturbation {i}", np.clip(known["action1"] + noise, -1, 1), None))
    rows, best = [], None
    for horizon in a.horizons:
        pb = oc.SpinUpProblem(NOMINAL, horizon_s=horizon)
        t0 = time.perf_counter()
        solver = oc.Solver(pb, max_iter=a.max_iter, jit=not a.no_jit)
        build = time.perf_counter() - t0
        for name, act, loss in starts:
            row, sol = attempt(solver, NOMINAL, name, act, 20.0, guess_loss=loss)
            row["horizon_s"], row["build_s"] = horizon, round(build, 1)
            rows.append(row)
            if row["counts"] and (best is None or row["env_loss_m"] < best[0]["env_loss_m"]):
                best = (row, sol)
    out = {"rows": rows, "best": best[0] if best else None}
    if best:
        save_best(a.out / "nominal.npz", NOMINAL, best[1], 20.0)
        plot_nominal(a.out / "optimum_vs_known.png", best[1], known)
    return out


def _grid_vehicle(mass: float, ratio: float) -> propfail.Vehicle:
    return NOMINAL.replace(mass=mass, inertia_total=[0.0032, 0.0032, 0.0055 * ratio])


def run_vehicles(a, vehicles: list[tuple[str, propfail.Vehicle, str | None]], episode_seconds: float) -> dict:
    nominal = None
    nom_path = a.out.parent / "nominal.npz"
    if nom_path.exists():
        d = np.load(nom_path)
        nominal = oc.Solution(actions=d["actions"].astype(np.float64), states=d["states"], loss_m=float(d["loss_m"]),
                              status="", success=True, iterations=0, wall_s=0.0)
    pb = oc.SpinUpProblem(NOMINAL, horizon_s=a.horizon)
    t0 = time.perf_counter()
    solver = oc.Solver(pb, max_iter=a.max_iter, jit=not a.no_jit)
    out = {"build_s": round(time.perf_counter() - t0, 1), "horizon_s": a.horizon, "episode_seconds": episode_seconds,
           "vehicles": []}
    for label, veh, folder in vehicles:
        print(f"[{label}] {veh}", flush=True)
        rows, sols = [], []
        for name, act, states, loss in guesses(veh, folder, nominal, episode_seconds, tuple(a.guesses)):
            row, sol = attempt(solver, veh, name, act, episode_seconds, states=states, guess_loss=loss)
            rows.append(row)
            sols.append(sol)
        row, sol = best_of(rows, sols)
        rec = {"label": label, "vehicle": veh.to_dict(), "ratio": veh.inertia_total[2] / veh.inertia_total[0] / (0.0055 / 0.0032),
               "t_w": veh.f_max / (veh.mass * veh.gravity), "starts": rows,
               "floor_m": None if row is None else row["env_loss_m"]}
        out["vehicles"].append(rec)
        if sol is not None:
            save_best(a.out / f"{label}.npz", veh, sol, episode_seconds)
        (a.out / a.summary).write_text(json.dumps({"command": a.command, **out}, indent=1))
    return out


def plot_nominal(path: Path, sol: oc.Solution, known) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.arange(len(sol.states)) * 0.01
    fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    ax[0].plot(t, sol.states[:, oc.REDUCED["z"]], label=f"optimum ({sol.loss_m:.2f} m)")
    ax[0].plot(known["t"], known["z"], "--", label=f"known ({float(known['loss_m']):.2f} m)")
    ax[0].set_ylabel("height (m)")
    ax[0].legend()
    f = NOMINAL.kappa_f * sol.states[:, oc.REDUCED["s"]] ** 2
    ax[1].plot(t, f, label="optimum")
    ax[1].plot(known["t"], known["thrust1"], "--", label="known")
    ax[1].set_ylabel("propeller 1 thrust (N)")
    ax[2].plot(t, sol.states[:, oc.REDUCED["r"]], label="r, optimum")
    ax[2].plot(known["t"], known["rates"][:, 2], "--", label="r, known")
    ax[2].set_ylabel("yaw rate (rad/s)")
    ax[2].set_xlabel("time since the failure (s)")
    ax[2].set_xlim(0, t[-1])
    ax[2].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["nominal", "grid", "vehicles", "report"])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--horizons", type=float, nargs="+", default=[8.0, 10.0], help="nominal: horizons (s)")
    ap.add_argument("--horizon", type=float, default=10.0, help="grid, vehicles: the horizon (s)")
    ap.add_argument("--perturbations", type=int, default=4)
    ap.add_argument("--count", type=int, default=100)
    ap.add_argument("--first", type=int, default=0, help="vehicles: from this draw (to split a run over processes)")
    ap.add_argument("--last", type=int, default=None, help="vehicles: to this draw (exclusive)")
    ap.add_argument("--points", nargs="+", default=None, help="grid: only these points (labels m0.50_ratio0.90 ...)")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--max-iter", type=int, default=1500)
    ap.add_argument("--no-jit", action="store_true")
    ap.add_argument("--guesses", nargs="+", choices=GUESSES, default=list(GUESSES),
                    help="grid, vehicles: the starts (the shipped schedule always)")
    a = ap.parse_args(argv)
    a.command = "python training/experiments/spinup_optimal_control.py " + " ".join(argv if argv is not None else sys.argv[1:])
    a.out.mkdir(parents=True, exist_ok=True)
    split = a.what == "vehicles" and (a.first or a.last is not None)
    a.summary = f"summary_{a.first}-{a.last if a.last is not None else a.count}.json" if split else "summary.json"
    if a.what == "grid" and a.points:
        a.summary = f"summary_{a.points[0]}.json"
    t0 = time.perf_counter()
    if a.what == "report":
        report(a.out)
        return
    if a.what == "nominal":
        out = run_nominal(a)
    elif a.what == "grid":
        points = [(f"m{m:.2f}_ratio{r:.2f}", _grid_vehicle(m, r), f) for m, r, f in GRID]
        out = run_vehicles(a, [p for p in points if a.points is None or p[0] in a.points], 20.0)
    else:
        out = run_vehicles(a, drawn_vehicles(a.count, a.seed)[a.first:a.last], 24.0)
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    (a.out / a.summary).write_text(json.dumps({"command": a.command, **out}, indent=1))


def report(folder: Path, bound_m: float = 100.0) -> dict:
    """The vehicles' floors (every summary*.json in `folder`): the share within `bound_m` with a
    Wilson 95 % interval, beside the planner's and the schedule's losses on the same vehicles."""
    recs = {v["label"]: v for f in sorted(folder.glob("summary*.json")) for v in json.loads(f.read_text())["vehicles"]}
    recs = [recs[k] for k in sorted(recs)]
    n = len(recs)

    def share(k: int) -> dict:
        z = 1.96
        p = k / n
        c = (p + z * z / (2 * n)) / (1 + z * z / n)
        h = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
        return {"count": k, "share": round(p, 4), "wilson95": [round(c - h, 4), round(c + h, 4)]}

    def guess_loss(v, name):
        return next((r["guess_loss_m"] for r in v["starts"] if r["guess"] == name), None)

    floors = [v["floor_m"] for v in recs]
    out = {"vehicles": n, "bound_m": bound_m,
           "floor_within": share(sum(f is not None and f <= bound_m for f in floors)),
           "floor_within_held_at_horizon": share(sum(
               any(r["counts"] and r["env_held"] and r["env_loss_m"] <= bound_m for r in v["starts"]) for v in recs)),
           "no_floor": sum(f is None for f in floors),
           "median_floor_m": float(np.median([f for f in floors if f is not None])) if any(floors) else None}
    for name in ("planner", "shipped schedule"):
        losses = [guess_loss(v, name) for v in recs]
        out[f"{name} within"] = share(sum(x is not None and x <= bound_m for x in losses))
    (folder / "report.json").write_text(json.dumps(out, indent=1))
    print(json.dumps(out, indent=1))
    return out


def drawn_vehicles(count: int, seed: int) -> list[tuple[str, propfail.Vehicle, None]]:
    """Vehicles as MidFlightThree-v0 draws them: mass and both inertia scales x 0.9-1.1, motor time
    constant x 0.8-1.2, f_max 7.6 N (the env's own draws, episode seed + i)."""
    import gymnasium as gym

    venv = gym.make_vec("propfail/LoseThree-v0", num_envs=count, vectorization_mode="vector_entry_point",
                        num_threads=1, mass_scale=(0.9, 1.1), inertia_scale=(0.9, 1.1), motor_time_scale=(0.8, 1.2))
    venv.reset(seed=seed)
    vehicles = venv.batch.vehicles()
    venv.close()
    return [(f"vehicle_{i:03d}", v, None) for i, v in enumerate(vehicles)]


if __name__ == "__main__":
    main()
