"""The paper's experiments (Figs. 4-6) flown by the LQR baseline in the nonlinear simulation.

    python training/paper_experiments.py [--hz 1000] [--out results/paper_experiments]

Writes one figure per experiment (position vs time in the style of the paper's figures, plus the
body rates and forces), a JSON file with the numbers, and prints a markdown table of the states
while holding position next to the paper's (54)-(56) and (60)-(61).
"""

from __future__ import annotations

import argparse
import json
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import propfail
from propfail import OBS, STATE
from propfail.envs import QuadrocopterEnv
from propfail.policies import LqrPolicy, up_in_body


@dataclass
class Experiment:
    name: str
    title: str
    env: dict[str, Any]
    duration: float
    #: (time s, new setpoint m) events.
    setpoints: list[tuple[float, tuple[float, float, float]]] = field(default_factory=list)
    policy: dict[str, Any] = field(default_factory=dict)
    #: Time window (s) over which the "holding position" state is averaged.
    hold: tuple[float, float] = (0.0, 0.0)
    paper_hold: dict[str, list[float]] = field(default_factory=dict)


def experiments() -> list[Experiment]:
    weight = propfail.Vehicle.paper().weight
    # Fig. 6: doubled thrust limit, started on the periodic solution, 1 m horizontal and vertical offsets.
    fig6_env = {"lost": (2, 3, 4), "f_max": 7.6, "start": "periodic", "start_height": 5.0,
                "start_offset": (1.0, 0.0, 1.0), "setpoint": (0.0, 0.0, 5.0)}
    return [
        Experiment(
            "fig4_one_lost",
            "Fig. 4: propeller 4 lost at hover (2 m), 1 m shift at 7.7 s, land at 19.8 s",
            {"lost": (4,), "start_height": 2.0, "ground": "contact"},
            duration=25.0,
            setpoints=[(7.7, (1.0, 0.0, 2.0)), (19.8, (1.0, 0.0, 0.0))],
            hold=(14.0, 19.8),
            paper_hold={"forces": [2.2, 2.1, 0.8], "omega_body": [2.1, 3.7, 13.7], "primary_axis": [0.14, 0.26, 0.96]},
        ),
        Experiment(
            "fig5_two_lost",
            "Fig. 5: propellers 2 and 4 lost, from rest on the ground, 1 m shift at 5.6 s",
            {"lost": (2, 4), "start_height": 0.0, "ground": "contact", "setpoint": (0.0, 0.0, 2.0)},
            duration=15.0,
            setpoints=[(5.6, (1.0, 0.0, 2.0))],
            # Two lost from rest: spin up on the ground below the weight until the yaw rate
            # makes the reduced attitude controllable enough to take off.
            policy={"spin_up_thrust_max": 0.9 * weight},
            hold=(10.0, 15.0),
            paper_hold={"forces": [2.98, 3.10], "omega_body": [0.22, -0.72, 27.1]},
        ),
        Experiment(
            "fig5_two_lost_thrust_loss",
            # The paper gives no setpoint height; its 2.4 m error needs one above 2.4 m to fly at
            # all, so this run holds 5 m (the error does not depend on it).
            "Fig. 5 with thrust lost at high body rates (thrust_loss='paper': the measured 6.1 N hold), setpoint 5 m",
            {"lost": (2, 4), "start_height": 0.0, "ground": "contact", "setpoint": (0.0, 0.0, 5.0),
             "thrust_loss": "paper"},
            duration=20.0,
            setpoints=[(5.6, (1.0, 0.0, 5.0))],
            policy={"spin_up_thrust_max": 0.9 * weight},
            hold=(15.0, 20.0),
            paper_hold={"forces": [2.98, 3.10], "omega_body": [0.22, -0.72, 27.1]},
        ),
        Experiment(
            "fig6_three_lost",
            "Fig. 6: one propeller left (f_max 7.6 N), from the periodic solution, 1 m horizontal and vertical offsets",
            fig6_env,
            duration=20.0,
            hold=(15.0, 20.0),
        ),
        Experiment(
            "fig6_three_lost_unfiltered",
            "Fig. 6 without the orbit filter: the outer loop feeds back the raw position on the orbit",
            fig6_env,
            duration=20.0,
            policy={"orbit_filter": False},
            hold=(15.0, 20.0),
        ),
    ]


def fly(exp: Experiment, hz: float) -> dict[str, Any]:
    env = QuadrocopterEnv(control_hz=hz, episode_seconds=exp.duration, bounds=(50.0, 50.0, 50.0), **exp.env)
    policy = LqrPolicy.for_env(env, **exp.policy)
    obs, _ = env.reset(seed=0)
    policy.reset()
    events = sorted(exp.setpoints)
    n = int(round(exp.duration * hz))
    t = np.arange(1, n + 1) / hz
    states = np.zeros((n, 17))
    obs_log = np.zeros((n, 26), dtype=np.float32)
    spin = np.zeros(n, dtype=bool)
    setpoint = np.zeros((n, 3))
    sp = np.array(env.config.setpoint)
    end = "time limit"
    landed_at = None
    for k in range(n):
        while events and events[0][0] <= k / hz:
            sp = np.array(events.pop(0)[1])
            env.batch.set_setpoint(list(sp))
            obs = env.batch.observe()[0]
        action, _ = policy.predict(obs)
        spin[k] = policy.spinning_up[0]
        obs, _, terminated, truncated, info = env.step(action)
        states[k] = env.batch.states()[0]
        obs_log[k] = obs
        setpoint[k] = sp
        if landed_at is None and sp[2] == 0.0 and env.batch.on_ground()[0]:
            landed_at = float(t[k])
        if terminated or truncated:
            end = info.get("termination", "time limit")
            n = k + 1
            break
    t, states, obs_log, spin, setpoint = t[:n], states[:n], obs_log[:n], spin[:n], setpoint[:n]
    handover = float(t[np.argmin(spin)]) if (spin[0] and not spin.all()) else (0.0 if not spin[0] else None)
    hold = (t >= exp.hold[0]) & (t < exp.hold[1])
    err = states[:, STATE["pos"]] - setpoint
    n_body = up_in_body(obs_log)  # R^T e_z: the inertial vertical in the body frame
    forces, rates = obs_log[:, OBS["thrust"]], obs_log[:, OBS["rates"]]
    lost = set(exp.env["lost"])
    running = [i for i in range(4) if i + 1 not in lost]
    out = {
        "name": exp.name,
        "title": exp.title,
        "control_hz": hz,
        "end": end,
        "duration_flown": float(t[-1]),
        "spin_up_handover_s": handover,
        "landed_at_s": landed_at,
        "min_height_m": float(states[:, STATE["pos"]][:, 2].min()),
        "hold_window_s": list(exp.hold),
        "hold_position_error_rms_m": [float(v) for v in np.sqrt(np.mean(err[hold] ** 2, axis=0))] if hold.any() else None,
        "hold_mean_error_m": [float(v) for v in err[hold].mean(axis=0)] if hold.any() else None,
        "hold_forces_N": [float(forces[hold, i].mean()) for i in running] if hold.any() else None,
        "hold_omega_body": [float(v) for v in rates[hold].mean(axis=0)] if hold.any() else None,
        "hold_primary_axis": [float(v) for v in n_body[hold].mean(axis=0)] if hold.any() else None,
        "paper_hold": exp.paper_hold,
    }
    return {"summary": out, "t": t, "states": states, "obs": obs_log, "setpoint": setpoint, "spin": spin}


def plot(run: dict[str, Any], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, x, sp, o = run["t"], run["states"], run["setpoint"], run["obs"]
    fig, ax = plt.subplots(5, 1, figsize=(7, 9), sharex=True)
    for i, lab in enumerate(["x [m]", "y [m]", "z [m]"]):
        ax[i].plot(t, x[:, STATE["pos"]][:, i], label="simulated")
        ax[i].plot(t, sp[:, i], "k--", lw=0.8, label="setpoint")
        ax[i].set_ylabel(lab)
    ax[0].legend(loc="upper left", fontsize=8)
    ax[3].plot(t, o[:, OBS["rates"]])
    ax[3].legend(["p", "q", "r"], fontsize=8, loc="upper left")
    ax[3].set_ylabel("rates [rad/s]")
    ax[4].plot(t, o[:, OBS["thrust"]])
    ax[4].legend(["f1", "f2", "f3", "f4"], fontsize=8, loc="upper left")
    ax[4].set_ylabel("thrust [N]")
    ax[4].set_xlabel("time [s]")
    s = run["summary"]
    if s["spin_up_handover_s"]:
        for a in ax:
            a.axvline(s["spin_up_handover_s"], color="grey", lw=0.6)
    fig.suptitle(s["title"] + f"\n(LQR baseline, {s['control_hz']:.0f} Hz, nonlinear simulation)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hz", type=float, default=1000.0, help="controller / env rate (paper: 1000 Hz)")
    ap.add_argument("--out", default="results/paper_experiments", help="output folder")
    ap.add_argument("--no-plots", action="store_true")
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    summaries = []
    for exp in experiments():
        run = fly(exp, args.hz)
        summaries.append(run["summary"])
        if not args.no_plots:
            plot(run, os.path.join(args.out, f"{exp.name}_{int(args.hz)}hz.png"))
    with open(os.path.join(args.out, f"summary_{int(args.hz)}hz.json"), "w") as f:
        json.dump(summaries, f, indent=2)
    print(f"| experiment ({args.hz:.0f} Hz) | end | handover (s) | min z (m) | hold error RMS (m) | hold forces (N) | hold omega_body (rad/s) | hold n | paper |")
    print("|---|---|---|---|---|---|---|---|---|")
    fmt = lambda v: "-" if v is None else ("(" + ", ".join(f"{x:.2f}" for x in v) + ")" if isinstance(v, list) else f"{v:.2f}")
    for s in summaries:
        print(f"| {s['name']} | {s['end']} | {fmt(s['spin_up_handover_s'])} | {s['min_height_m']:.2f} | "
              f"{fmt(s['hold_position_error_rms_m'])} | {fmt(s['hold_forces_N'])} | {fmt(s['hold_omega_body'])} | "
              f"{fmt(s['hold_primary_axis'])} | {json.dumps(s['paper_hold']) if s['paper_hold'] else '-'} |")


if __name__ == "__main__":
    main()
