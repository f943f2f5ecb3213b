"""Baseline vs learned: the LQR controller and each shipped policy on the same fixed, seeded,
randomised scenarios per task. The project's main job (`make evaluate`).

    python training/evaluate.py [--episodes 100] [--seed 2026] [--out results/evaluation]
                                [--tasks LoseOne-v0 LoseTwo-v0 LoseThree-v0 ...] [--policy ID=PATH]
                                [--env-kwargs '{"physics_dt": 0.0005}']

For every scenario, all episodes run in one native vector env (env i seeded with seed + i), so
both controllers see identical start states and vehicles. Metrics per episode:
- success: not terminated, and holding at the end (see `Scenario.success_radius` / the
  three-lost rule: descent arrested, |v_z| < 0.5 m/s and |v_xy| < 1 m/s over the last 2 s,
  at most 100 m lost);
- max altitude loss (m): start height minus lowest height;
- time to recover (s): from when on the episode stays "holding" (position error below the
  radius, or for three lost |v_z| < 0.5 m/s);
- position RMS after recovery (m); mean total thrust (N).
Writes `<out>/metrics.json`, `<out>/episodes.csv`, a table on stdout, trajectory plots and a bar
chart.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import time
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

import propfail
from propfail.baselines import LqrPolicy


@dataclass(frozen=True)
class Scenario:
    name: str
    env_id: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    #: Position error (m) within which the vehicle counts as holding (one/two lost).
    success_radius: float = 0.5
    #: Three lost: judge by arrested descent instead of distance to the setpoint.
    arrest_rule: bool = False
    max_altitude_loss: float = float("inf")


SCENARIOS = [
    Scenario("LoseOne-v0", "propfail/LoseOne-v0"),
    Scenario("LoseTwo-v0", "propfail/LoseTwo-v0"),
    Scenario("LoseThree-v0", "propfail/LoseThree-v0", arrest_rule=True, max_altitude_loss=100.0),
    Scenario("LoseThree-v0 r0 10-20", "propfail/LoseThree-v0", {"start_yaw_rate": (10.0, 20.0)}, arrest_rule=True, max_altitude_loss=100.0),
    Scenario("LoseThree-v0 r0 20-35", "propfail/LoseThree-v0", {"start_yaw_rate": (20.0, 35.0)}, arrest_rule=True, max_altitude_loss=100.0),
]


def run_scenario(sc: Scenario, policy: Any, episodes: int, seed: int, repeat: int = 1) -> dict[str, np.ndarray]:
    """Flies `episodes` episodes in one vector env; returns per-step logs (T, N, ...) and masks.
    With `repeat` > 1 the batch holds `repeat` copies of the same episodes one after the other
    (env c * episodes + j is seeded seed + j: common random numbers for a policy search)."""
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
    start_z = venv.batch.states()[:, 2].copy()
    alive = np.ones(n_envs, dtype=bool)
    terminated_any = np.zeros(n_envs, dtype=bool)
    steps = cfg.max_episode_steps
    log_obs = np.zeros((steps, n_envs, 26), dtype=np.float32)
    log_z = np.zeros((steps, n_envs))
    log_alive = np.zeros((steps, n_envs), dtype=bool)
    episode_start = np.ones(n_envs, dtype=bool)
    for k in range(steps):
        action, _ = policy.predict(obs, episode_start=episode_start, deterministic=True)
        episode_start[:] = False
        obs, _, term, trunc, _ = venv.step(np.asarray(action, dtype=np.float32))
        log_alive[k] = alive
        log_obs[k] = obs
        log_z[k] = venv.batch.states()[:, 2]
        terminated_any |= term & alive
        alive &= ~(term | trunc)
        if not alive.any():
            break
    venv.close()
    return {"obs": log_obs[: k + 1], "z": log_z[: k + 1], "alive": log_alive[: k + 1], "terminated": terminated_any,
            "start_z": start_z, "dt": np.array(cfg.control_dt)}


def metrics(sc: Scenario, log: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    obs, z, alive, dt = log["obs"], log["z"], log["alive"], float(log["dt"])
    t_len, n = alive.shape
    err = np.linalg.norm(obs[:, :, 0:3], axis=2)
    vz = obs[:, :, 5]
    vxy = np.linalg.norm(obs[:, :, 3:5], axis=2)
    thrust = obs[:, :, 18:22].sum(axis=2)
    z_masked = np.where(alive, z, np.inf)
    alt_loss = log["start_z"] - z_masked.min(axis=0)
    holding = (np.abs(vz) < 0.5) if sc.arrest_rule else (err < sc.success_radius)
    holding &= alive
    last = max(1, int(round(2.0 / dt)))
    success = np.zeros(n, dtype=bool)
    recover = np.full(n, np.nan)
    rms = np.full(n, np.nan)
    mean_thrust = np.zeros(n)
    for i in range(n):
        live = np.flatnonzero(alive[:, i])
        k_end = live[-1] + 1 if live.size else 0
        mean_thrust[i] = thrust[:k_end, i].mean() if k_end else 0.0
        if log["terminated"][i] or k_end < t_len:
            continue
        tail = slice(k_end - last, k_end)
        if sc.arrest_rule:
            ok = (np.abs(vz[tail, i]).max() < 0.5 and vxy[tail, i].max() < 1.0 and alt_loss[i] <= sc.max_altitude_loss)
        else:
            ok = err[tail, i].max() < sc.success_radius
        success[i] = ok
        not_holding = np.flatnonzero(~holding[:k_end, i])
        k_rec = 0 if not_holding.size == 0 else not_holding[-1] + 1
        if ok and k_rec < k_end:
            recover[i] = k_rec * dt
            rms[i] = float(np.sqrt(np.mean(err[k_rec:k_end, i] ** 2)))
    return {"success": success, "altitude_loss": alt_loss, "time_to_recover": recover, "rms_after_recovery": rms,
            "mean_thrust": mean_thrust, "terminated": log["terminated"]}


def summarise(m: dict[str, np.ndarray]) -> dict[str, Any]:
    def q(v, p):
        v = v[np.isfinite(v)]
        return float(np.percentile(v, p)) if v.size else None

    return {
        "episodes": int(m["success"].size),
        "success_rate": float(m["success"].mean()),
        "terminated_rate": float(m["terminated"].mean()),
        "altitude_loss_median_m": q(m["altitude_loss"], 50),
        "altitude_loss_p90_m": q(m["altitude_loss"], 90),
        "altitude_loss_max_m": q(m["altitude_loss"], 100),
        "altitude_loss_within_3m_rate": float((m["altitude_loss"] <= 3.0).mean()),
        "altitude_loss_within_100m_rate": float((m["altitude_loss"] <= 100.0).mean()),
        "time_to_recover_median_s": q(m["time_to_recover"], 50),
        "rms_after_recovery_median_m": q(m["rms_after_recovery"], 50),
        "mean_total_thrust_N": float(m["mean_thrust"].mean()),
    }


def load_learned(env_id: str, overrides: dict[str, str]):
    try:
        return propfail.load_policy(env_id, overrides.get(env_id))
    except (FileNotFoundError, ImportError) as e:
        print(f"  (no learned policy for {env_id}: {e})")
        return None


def plot_trajectories(sc: Scenario, logs: dict[str, dict[str, np.ndarray]], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(4, 1, figsize=(7, 8), sharex=True)
    for name, log in logs.items():
        alive = log["alive"][:, 0]
        k = np.flatnonzero(alive)[-1] + 1 if alive.any() else 0
        t = np.arange(1, k + 1) * float(log["dt"])
        o = log["obs"][:k, 0]
        for j, lab in enumerate(["x - x_sp [m]", "y - y_sp [m]", "z - z_sp [m]"]):
            ax[j].plot(t, o[:, j], label=name)
            ax[j].set_ylabel(lab)
        ax[3].plot(t, np.linalg.norm(o[:, 15:18], axis=1), label=name)
    ax[3].set_ylabel("|omega| [rad/s]")
    ax[3].set_xlabel("time [s]")
    ax[0].legend(fontsize=8)
    fig.suptitle(f"{sc.name}: episode 0 of the evaluation set", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_bars(results: dict[str, dict[str, dict[str, Any]]], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--out", default="results/evaluation")
    ap.add_argument("--tasks", nargs="*", default=None, help="scenario names (default: all)")
    ap.add_argument("--policy", action="append", default=[], help="ENV_ID=PATH to evaluate a run folder instead of the shipped policy")
    ap.add_argument("--no-learned", action="store_true", help="baseline only")
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--env-kwargs", default="{}", help='JSON env kwargs on top of every scenario\'s (e.g. \'{"physics_dt": 0.0005}\')')
    args = ap.parse_args()
    overrides = dict(p.split("=", 1) for p in args.policy)
    os.makedirs(args.out, exist_ok=True)
    extra = json.loads(args.env_kwargs)
    scenarios = [Scenario(s.name, s.env_id, {**s.env_kwargs, **extra}, s.success_radius, s.arrest_rule, s.max_altitude_loss)
                 for s in SCENARIOS if args.tasks is None or s.name in args.tasks]
    results: dict[str, dict[str, dict[str, Any]]] = {}
    rows = []
    for sc in scenarios:
        print(f"{sc.name}: {args.episodes} episodes, seed {args.seed}")
        probe = gym.make(sc.env_id, **sc.env_kwargs)
        policies: dict[str, Any] = {"LQR": LqrPolicy.for_env(probe)}
        if not args.no_learned:
            learned = load_learned(sc.env_id, overrides)
            if learned is not None:
                policies["learned"] = learned
        logs = {}
        results[sc.name] = {}
        for name, pol in policies.items():
            t0 = time.perf_counter()
            log = run_scenario(sc, pol, args.episodes, args.seed)
            m = metrics(sc, log)
            s = summarise(m)
            s["wall_s"] = round(time.perf_counter() - t0, 2)
            results[sc.name][name] = s
            logs[name] = log
            for i in range(args.episodes):
                rows.append({"scenario": sc.name, "policy": name, "episode": i, "seed": args.seed + i,
                             **{k: (float(v[i]) if v.dtype != bool else bool(v[i])) for k, v in m.items()}})
        if not args.no_plots:
            plot_trajectories(sc, logs, os.path.join(args.out, f"trajectory_{sc.name.replace(' ', '_')}.png"))
    if not args.no_plots:
        plot_bars(results, os.path.join(args.out, "baseline_vs_learned.png"))
    with open(os.path.join(args.out, "metrics.json"), "w") as f:
        json.dump({"seed": args.seed, "episodes": args.episodes, "results": results}, f, indent=2)
    with open(os.path.join(args.out, "episodes.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)

    fmt = lambda v, d=2: "-" if v is None else f"{v:.{d}f}"
    print()
    print("| scenario | policy | success | terminated | alt. loss median / p90 / max (m) | lost <= 3 m | recover median (s) | RMS after (m) | mean thrust (N) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for sc_name, per in results.items():
        for name, s in per.items():
            print(f"| {sc_name} | {name} | {s['success_rate']:.0%} | {s['terminated_rate']:.0%} | "
                  f"{fmt(s['altitude_loss_median_m'])} / {fmt(s['altitude_loss_p90_m'])} / {fmt(s['altitude_loss_max_m'])} | "
                  f"{s['altitude_loss_within_3m_rate']:.0%} | "
                  f"{fmt(s['time_to_recover_median_s'])} | {fmt(s['rms_after_recovery_median_m'], 3)} | {fmt(s['mean_total_thrust_N'])} |")


if __name__ == "__main__":
    main()
