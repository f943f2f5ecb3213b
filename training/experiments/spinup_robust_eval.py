"""The three-lost robustness rows of a spin-up schedule (RESULTS.md section 6).

The schedule is a run or policy folder, or a saved law/schedule json. Rows: the level hover
(`LoseThree-v0`, <= 100 m), the randomised vehicle (mass and inertia x 0.9-1.1, f_max 7.0-8.0 N;
its own bound, <= 120 m), the yawing start r0 20-35 (within 3 m), and with --corners the
single-factor rows. Evaluation seeds 2026 + i, as `training/evaluate.py`; the policy flies on the
nominal vehicle as `load_policy` builds it.

    python training/experiments/spinup_robust_eval.py python/propfail/policies/shipped/LoseThree-v0 [--corners]
    python training/experiments/spinup_robust_eval.py RUN --hover-law checkpoints/hover_gen0100.json  (with RUN's yawing laws)
    python training/experiments/spinup_robust_eval.py python/propfail/policies/shipped/LoseThree-v0 --hold arrest --handover arrest
    python training/experiments/spinup_robust_eval.py RUN --in-flight [--in-flight-fixed]
    python training/experiments/spinup_robust_eval.py RUN --split --episodes 300 --seed 777
    python training/experiments/spinup_robust_eval.py python/propfail/policies/shipped/LoseThree-v0 --planned '{}' --only-robust
    python training/experiments/spinup_robust_eval.py python/propfail/policies/shipped/LoseThree-v0 --planned '{}' --only-midflight-vehicles

With --split, the vehicle-spread row's success and median loss by the vehicle's thrust-to-weight
ratio and its inertia ratio I_zz / I_xx (against the nominal's), from the episodes' drawn vehicles
(with --in-flight, that row's too). With --successive, Successive-v0 with the shipped schedule
taking the third loss after detection, and with the RecoveryController keeping it.
With --in-flight, also `MidFlightThree-v0` flown by the schedule after the RecoveryController's
detection (`DetectedSpinUp`, the evaluation's "spin-up after detection" row: its T/W shift
dropped, its inertia shift kept; --in-flight-fixed drops that too).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import propfail  # noqa: F401
from propfail.policies.spinup.law import HANDOVERS, HOLDS, SpinUpLaw, SpinUpPolicy, SpinUpSchedule
from propfail.training.evaluation import Scenario, run_scenario
from propfail.envs.success import SuccessRule, episode_metrics

ENV = "propfail/LoseThree-v0"
ROBUST = {"mass_scale": (0.9, 1.1), "inertia_scale": (0.9, 1.1), "f_max": (7.0, 8.0)}
ROWS = [
    ("hover", {}, 100.0),
    ("vehicle 0.9-1.1, f_max 7-8", ROBUST, 120.0),
    ("r0 20-35", {"start_yaw_rate": (20.0, 35.0)}, 100.0),
]
#: MidFlightThree-v0's vehicles (mass and both inertia scales x 0.9-1.1, motor time constant
#: x 0.8-1.2, 7.6 N) failing at once from LoseThree-v0's hover, seen exactly: that task without
#: its detection, its sensors and its hidden failure (an upper reference for it).
MIDFLIGHT_VEHICLES = [("MidFlightThree-v0's vehicles, failure at once",
                       {"mass_scale": (0.9, 1.1), "inertia_scale": (0.9, 1.1), "motor_time_scale": (0.8, 1.2)}, 100.0)]
CORNERS = [
    ("mass x1.10", {"mass_scale": 1.1}, 100.0),
    ("mass x0.90", {"mass_scale": 0.9}, 100.0),
    ("mass, inertia x1.10", {"mass_scale": 1.1, "inertia_scale": 1.1}, 100.0),
    ("inertia x1.10 (every axis)", {"inertia_scale": 1.1}, 100.0),
    ("f_max 7.0", {"f_max": 7.0}, 100.0),
    ("f_max 8.0", {"f_max": 8.0}, 100.0),
    ("mass x1.1, f_max 7.0", {"mass_scale": 1.1, "f_max": 7.0}, 120.0),
]


def load_schedule(path: str, hover_law: str | None) -> SpinUpSchedule:
    p = Path(path)
    sched = SpinUpSchedule.load(p / "policy.json" if p.is_dir() else p)
    if hover_law:
        law = SpinUpLaw.load(hover_law)
        sched = SpinUpSchedule(((sched.regimes[0][0], law), *sched.regimes[1:]))
    return sched


TW_BINS = (0.0, 1.45, 1.55, 1.65, math.inf)
RATIO_BINS = (0.0, 0.9, 0.97, 1.03, 1.1, math.inf)


def print_split(m: dict, episodes: int, seed: int, nominal, env_id: str = ENV, env_kwargs: dict | None = None) -> dict:
    """Success / median loss / count of a row (the spread row by default) by T/W (rows) and
    I_zz / I_xx (columns, against the `nominal` vehicle's)."""
    env_kwargs = ROBUST if env_kwargs is None else env_kwargs
    venv = gym.make_vec(env_id, num_envs=episodes, **env_kwargs)  # env i seeded seed + i, as run_scenario's
    venv.reset(seed=seed)
    vehicles = venv.unwrapped.batch.vehicles()
    venv.close()
    tw = np.array([v.f_max / v.weight for v in vehicles])
    ratio = np.array([v.inertia_total[2] / v.inertia_total[0] for v in vehicles]) / (nominal.inertia_total[2] / nominal.inertia_total[0])
    s, a = m["success"], m["altitude_loss"]
    cells = {}
    print("T/W \\ I_zz/I_xx (x nominal): " + "  ".join(f"{lo:.2f}-{hi:.2f}" for lo, hi in zip(RATIO_BINS, RATIO_BINS[1:])))
    for tlo, thi in zip(TW_BINS, TW_BINS[1:]):
        line = []
        for rlo, rhi in zip(RATIO_BINS, RATIO_BINS[1:]):
            k = (tw >= tlo) & (tw < thi) & (ratio >= rlo) & (ratio < rhi)
            cells[f"tw {tlo}-{thi}, ratio {rlo}-{rhi}"] = {"n": int(k.sum()), "success": float(s[k].mean()) if k.any() else None,
                                                           "alt_median_m": float(np.median(a[k])) if k.any() else None}
            line.append(f"{100 * s[k].mean():3.0f} % {np.median(a[k]):4.0f} m ({k.sum():2d})" if k.any() else "      -        ")
        print(f"{tlo:.2f}-{thi:.2f}: " + "  ".join(line), flush=True)
    return cells


def evaluate(sched: SpinUpSchedule, rows, episodes: int, seed: int, hold: str = "position", handover: str = "orbit",
             split: bool = False, plan: dict | None = None) -> dict:
    """With `plan` (PlanConfig fields), `propfail.policies.spinup.planner.PlannedSpinUp` over the schedule flies instead."""
    probe = gym.make(ENV)  # the nominal vehicle, as load_policy builds it (the run's env kwargs: the task's)
    out = {}
    for name, kw, bound in rows:
        sc = Scenario(name, ENV, kw, rule=SuccessRule(arrest=True, max_altitude_loss=bound))
        if plan is None:
            policy = SpinUpPolicy.for_env(sched, probe, hold=hold, handover=handover)
        else:
            from propfail.policies.spinup.planner import PlanConfig, PlannedSpinUp

            policy = PlannedSpinUp.for_env(probe, sched, PlanConfig(**plan))
        t0 = time.perf_counter()
        log = run_scenario(sc, policy, episodes, seed)
        m = episode_metrics(sc.rule, log)
        if split and kw is ROBUST:
            out["split"] = print_split(m, episodes, seed, probe.unwrapped.config.vehicle)
        a = m["altitude_loss"]
        out[name] = {"episodes": episodes, "bound_m": bound, "success": float(m["success"].mean()),
                     "success_100m": float((m["success"] & (a <= 100.0)).mean()),
                     "terminated": float(m["terminated"].mean()), "alt_median_m": float(np.median(a)),
                     "alt_p90_m": float(np.percentile(a, 90)), "alt_min_m": float(a.min()),
                     "within_3m": float((m["success"] & (a <= 3.0)).mean())}
        r = out[name]
        if plan is not None:
            r["wall_s_per_episode"] = round((time.perf_counter() - t0) / episodes, 2)
        print(f"{name:28s} success {100 * r['success']:5.1f} % (<= {bound:.0f} m; <= 100 m: {100 * r['success_100m']:5.1f} %)  "
              f"term {100 * r['terminated']:4.1f} %  alt median {r['alt_median_m']:6.2f}  p90 {r['alt_p90_m']:6.2f}  "
              f"min {r['alt_min_m']:6.2f}  within 3 m {100 * r['within_3m']:5.1f} %", flush=True)
    probe.close()
    return out


def evaluate_in_flight(sched: SpinUpSchedule, episodes: int, seed: int, fixed: bool, split: bool = False) -> dict:
    """The evaluation's MidFlightThree-v0 "spin-up after detection" row with this schedule (with
    `split`, also by the vehicle's T/W and inertia ratio)."""
    from propfail.policies.spinup.detected import DetectedSpinUp
    from propfail.training.evaluation import in_flight_metrics, scenario

    sc = scenario("MidFlightThree-v0")
    probe, lose_three = gym.make(sc.env_id, **sc.env_kwargs), gym.make(ENV)
    spin_up = SpinUpPolicy.for_env(sched, lose_three)
    lose_three.close()
    policy = DetectedSpinUp.for_env(probe, spin_up=spin_up.without_adaptation() if fixed else spin_up)
    m = in_flight_metrics(sc, run_scenario(sc, policy, episodes, seed))
    cells = print_split(m, episodes, seed, probe.unwrapped.config.vehicle, sc.env_id, sc.env_kwargs) if split else None
    a = m["altitude_loss"]
    r = {"episodes": episodes, "bound_m": 100.0, "success": float(m["success"].mean()), "terminated": float(m["terminated"].mean()),
         "alt_median_m": float(np.median(a)), "alt_p90_m": float(np.percentile(a, 90)), "alt_min_m": float(a.min())}
    print(f"{'MidFlightThree-v0 (detected)':28s} success {100 * r['success']:5.1f} % (<= 100 m)  term {100 * r['terminated']:4.1f} %  "
          f"alt median {r['alt_median_m']:6.2f}  p90 {r['alt_p90_m']:6.2f}  min {r['alt_min_m']:6.2f}", flush=True)
    probe.close()
    return {"MidFlightThree-v0 spin-up after detection": r, **({"in-flight split": cells} if split else {})}


def evaluate_successive(episodes: int, seed: int) -> dict:
    """Successive-v0 (the third loss while spinning on an opposing pair): the shipped schedule
    taking the third loss (`DetectedSpinUp`, its yawing regimes) against the RecoveryController's
    three-lost LQR keeping it (`after_pair=False`, which flies as the RecoveryController)."""
    from propfail.policies.spinup.detected import DetectedSpinUp
    from propfail.training.evaluation import in_flight_metrics, scenario, summarise_in_flight

    sc = scenario("Successive-v0")
    probe = gym.make(sc.env_id, **sc.env_kwargs)
    out = {}
    for name, after_pair in (("schedule takes the third loss", True), ("RecoveryController keeps it", False)):
        s = summarise_in_flight(in_flight_metrics(sc, run_scenario(sc, DetectedSpinUp.for_env(probe, after_pair=after_pair),
                                                                   episodes, seed)))
        out[f"Successive-v0, {name}"] = r = {k: s[k] for k in ("episodes", "success_rate", "terminated_rate", "altitude_loss_median_m")}
        print(f"Successive-v0, {name:30s} success {100 * r['success_rate']:5.1f} %  term {100 * r['terminated_rate']:4.1f} %  "
              f"alt median {r['altitude_loss_median_m']:6.2f}", flush=True)
    probe.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("policy", help="run/policy folder or schedule/law json")
    ap.add_argument("--hover-law", default=None, help="a law json replacing the schedule's first (hover) regime")
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--corners", action="store_true", help="also the single-factor rows")
    ap.add_argument("--only-robust", action="store_true", help="hover and robust rows only")
    ap.add_argument("--hold", default="position", choices=HOLDS, help="what the LQR holds after the hand-over")
    ap.add_argument("--handover", default="orbit", choices=HANDOVERS, help="when the LQR takes over")
    ap.add_argument("--split", action="store_true", help="the spread row by thrust-to-weight and inertia ratio")
    ap.add_argument("--midflight-vehicles", action="store_true",
                    help="also MidFlightThree-v0's vehicles (and motors) failing at once from a hover, seen exactly")
    ap.add_argument("--only-midflight-vehicles", action="store_true", help="that row alone")
    ap.add_argument("--in-flight", action="store_true", help="also MidFlightThree-v0, the schedule after the detection")
    ap.add_argument("--in-flight-fixed", action="store_true", help="--in-flight without the inertia shift")
    ap.add_argument("--successive", action="store_true",
                    help="also Successive-v0 with the schedule taking the third loss, and with the RecoveryController keeping it")
    ap.add_argument("--planned", default=None, metavar="JSON",
                    help="fly propfail.policies.spinup.planner.PlannedSpinUp over the schedule instead, with these PlanConfig fields ('{}': the defaults)")
    ap.add_argument("--json", default=None, help="write the figures here")
    a = ap.parse_args()
    if a.planned is not None and (a.hold != "position" or a.handover != "orbit" or a.in_flight or a.in_flight_fixed):
        ap.error("--planned flies the schedule's own hold and hand-over on LoseThree-v0's rows: no --hold, --handover "
                 "or --in-flight with it (their rows would fly the schedule without the plan)")
    rows = ROWS[:2] if a.only_robust else ROWS
    sched = load_schedule(a.policy, a.hover_law)
    plan = None if a.planned is None else json.loads(a.planned)
    rows = rows + (CORNERS if a.corners else []) + (MIDFLIGHT_VEHICLES if a.midflight_vehicles else [])
    if a.only_midflight_vehicles:
        rows = MIDFLIGHT_VEHICLES
    out = evaluate(sched, rows, a.episodes, a.seed, a.hold, a.handover, a.split, plan)
    if plan is not None:
        from propfail.policies.spinup.planner import PlanConfig

        out["plan"] = dataclasses.asdict(PlanConfig(**plan))  # (resolved: the defaults it ran with too)
    if a.in_flight or a.in_flight_fixed:
        out.update(evaluate_in_flight(sched, a.episodes, a.seed, a.in_flight_fixed, a.split))
    if a.successive:
        out.update(evaluate_successive(a.episodes, a.seed))
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
