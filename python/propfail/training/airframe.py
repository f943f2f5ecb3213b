"""Bring your own airframe: the paper's analysis of a vehicle described in an airframe file
(`propfail._airframe`, docs/airframe.md), case by case, and the baselines designed for it.

`report(path)` answers, for one lost, two opposing lost and three lost, whether a relaxed-hover
(periodic) solution exists within the thrust limits, with its margin, spin rate, thrust split
and tilt, the controllability conditions (Section IV) and the LQR design (Section V);
`write_report(path, out)` writes `report.json`, `report.md` and the Fig. 3-style plot. The
command is `propfail airframe report` (`propfail.cli.airframe`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from .. import analysis as an
from .. import paper
from .._airframe import Airframe, read_airframe
from .._core import LqrController
from .._version import __version__
from ..envs.scenario import scenario
from ..envs.success import episode_metrics
from ..policies.paths import kind_dir
from ..policies.spinup import PlannedSpinUp, SpinUpPolicy, SpinUpSchedule
from .evaluation import run_scenario

__all__ = ["CASES", "report", "write_report", "case_report", "spin_up_report"]

#: The cases of the report: name -> the lost set the analysis takes (its symmetric images alike).
CASES: dict[str, tuple[int, ...]] = {"one": (4,), "two_opposing": (2, 4), "three": (2, 3, 4)}
#: The LQR design's control period (s): the envs' 100 Hz.
CONTROL_DT = 0.01


def _solution(v: Any, lost: tuple[int, ...]) -> Any:
    return an.periodic_solution(v, lost, an.PAPER_RHO) if len(lost) == 1 else an.periodic_solution(v, lost)


def case_report(v: Any, name: str) -> dict[str, Any]:
    """One case: the periodic solution (or why there is none), its margins, the controllability
    conditions, and the LQR design where the solution is feasible."""
    lost = CASES[name]
    out: dict[str, Any] = {"lost": list(lost)}
    try:
        s = _solution(v, lost)
    except ValueError as e:  # no periodic solution at all
        out.update(feasible=False, reason=f"no periodic solution: {e}")
        return out
    running = [i for i in range(4) if i + 1 not in lost]
    f = np.asarray(s.forces, dtype=np.float64)
    top, low = float(max(f[running])), float(min(f[running]))
    n = np.asarray(s.primary_axis, dtype=np.float64)
    out.update({
        "forces_N": f.tolist(), "rho": None if s.rho is None else float(s.rho),
        "thrust_margin_N": float(v.f_max - top), "thrust_margin_rel": float((v.f_max - top) / v.f_max),
        "low_margin_N": float(low - v.f_min), "within_limits": bool(s.within_limits),
        "omega_body_rad_s": np.asarray(s.omega_body).tolist(), "spin_rate_rad_s": float(s.omega_norm),
        "yaw_rate_rad_s": float(s.yaw_rate), "propeller_speeds_rad_s": np.asarray(s.propeller_speeds).tolist(),
        "primary_axis": n.tolist(), "tilt_deg": float(math.degrees(math.acos(max(-1.0, min(1.0, float(n[2])))))),
        "total_thrust_N": float(s.total_thrust), "period_s": float(s.period), "radius_m": float(s.radius),
    })
    cond = an.uncontrollable_conditions(v, s)
    out["controllability"] = {"controllable": bool(cond.controllable), "inputs": int(cond.inputs),
                              "n_z": float(cond.n_z), "a_bar": float(cond.a_bar), "r_bar": float(cond.r_bar),
                              "determinant_37": None if cond.determinant_37 is None else float(cond.determinant_37)}
    out["feasible"] = bool(s.within_limits and cond.controllable)
    if not s.within_limits:
        out["reason"] = (f"the thrusts {np.round(f[running], 4).tolist()} N leave [{v.f_min:g}, {v.f_max:g}] N"
                         + (f" (propeller {running[int(np.argmax(f[running]))] + 1} needs {top:.4g} N)" if top > v.f_max else ""))
    elif not cond.controllable:
        out["reason"] = "the reduced attitude is not controllable at the solution (Section IV)"
    if out["feasible"]:
        try:
            c = LqrController(v, list(lost), CONTROL_DT, 1)
            out["lqr"] = {"control_dt_s": CONTROL_DT, "gain": np.asarray(c.gain).tolist(), "options": c.options()}
        except ValueError as e:
            out["feasible"] = False
            out["reason"] = f"the LQR cannot be designed: {e}"
    if name == "one":
        rhos = np.linspace(0.02, 1.98, 99)
        ok = [float(r) for r, x in zip(rhos, an.rho_sweep(v, rhos, lost)) if x is not None and x.within_limits]
        out["feasible_rho"] = [min(ok), max(ok)] if ok else None
    return out


def spin_up_report(a: Airframe) -> dict[str, Any]:
    """Three lost, from a level hover of the nominal vehicle at its own f_max (LoseThree-v0's
    task, no spread): the altitude the shipped searched schedule and the online planner
    (`PlannedSpinUp`: the law planned for the vehicle it identifies) lose, and whether each
    arrests the fall by the task's rule (`ARREST`)."""
    sc = scenario("LoseThree-v0")
    sc = dataclasses.replace(sc, env_kwargs={**sc.env_kwargs, **NOMINAL_HOVER, "vehicle": str(a.path), "f_max": float(a.vehicle.f_max)})
    out: dict[str, Any] = {"start": "level hover, nominal vehicle, f_max as the file's", "rule": "arrest, <= 100 m"}
    with gym.make(sc.env_id, **sc.env_kwargs) as env:
        law = SpinUpSchedule.load(kind_dir("propfail/LoseThree-v0", "searched") / "policy.json")
        for name, pol in (("searched_schedule", SpinUpPolicy.for_env(law, env)), ("planner", PlannedSpinUp.for_env(env, law))):
            m = episode_metrics(sc.rule, run_scenario(sc, pol, 1, SPIN_UP_SEED))
            out[name] = {"altitude_lost_m": float(m["altitude_loss"][0]), "arrested": bool(m["success"][0])}
    return out


#: The nominal start of the report's spin-up (LoseThree-v0's, without its spread) and its seed.
NOMINAL_HOVER = {"mass_scale": 1.0, "inertia_scale": 1.0, "init_tilt_max": 0.0, "init_rate_max": 0.0, "init_vel_max": 0.0,
                 "random_yaw": False, "motor_time_scale": 1.0}
SPIN_UP_SEED = 2026


def report(airframe: str | os.PathLike | Airframe, spin_up: bool = True) -> dict[str, Any]:
    """The report of an airframe (a file, a preset's name, or one read): `report.json`'s content.
    `spin_up`: where three lost is feasible, fly the spin-up from a hover too (`spin_up_report`,
    about 10 s)."""
    a = airframe if isinstance(airframe, Airframe) else read_airframe(airframe)
    v = a.vehicle
    weight = v.mass * v.gravity
    cases = {name: case_report(v, name) for name in CASES}
    if spin_up and cases["three"]["feasible"] and a.path is not None:
        cases["three"]["spin_up"] = spin_up_report(a)
    return {
        "airframe": a.name, "file": a.path.name if a.path else None, "propfail_version": __version__,
        "vehicle": {k: (list(getattr(v, k)) if isinstance(getattr(v, k), tuple) else getattr(v, k)) for k in v.FIELDS},
        "frame": {"turn_deg": math.degrees(a.frame_turn), "rotor_order": list(a.rotor_order),
                  "dropped_product_of_inertia": a.dropped_product},
        "weight_N": weight, "thrust_to_weight": a.thrust_to_weight,
        # necessary thrust-to-weight ratios: two opposing rotors carry the weight, one rotor does
        "needs": {"two_opposing": 2.0, "three": 4.0, "hover": 1.0},
        "cases": cases, "sources": a.sources,
    }


def _spin_up_line(c: dict[str, Any]) -> str:
    s = c.get("spin_up")
    if s is None:
        return "Three lost: no spin-up flown (not feasible, or not asked for)."
    parts = [f"{name.replace('_', ' ')} {x['altitude_lost_m']:.1f} m ({'arrested' if x['arrested'] else 'not arrested'})"
             for name, x in s.items() if isinstance(x, dict)]
    return f"Three lost, the spin-up from a level hover of the nominal vehicle (LoseThree-v0): {'; '.join(parts)}."


def _markdown(r: dict[str, Any]) -> str:
    rows = []
    for name, c in r["cases"].items():
        if "forces_N" not in c:
            rows.append(f"| {name} | {c['lost']} | no | - | - | - | - | - | {c.get('reason', '')} |")
            continue
        running = [f for i, f in enumerate(c["forces_N"]) if i + 1 not in c["lost"]]
        rows.append(f"| {name} | {c['lost']} | {'yes' if c['feasible'] else 'no'} | {', '.join(f'{x:.3f}' for x in running)} | "
                    f"{c['thrust_margin_N']:+.3f} ({100 * c['thrust_margin_rel']:+.0f} %) | {c['spin_rate_rad_s']:.1f} | "
                    f"{c['tilt_deg']:.1f} | {'yes' if c['controllability']['controllable'] else 'no'} | {c.get('reason', '')} |")
    one = r["cases"]["one"].get("feasible_rho")
    v = r["vehicle"]
    return f"""# {r['airframe']}: what it survives

The paper's analysis (Sections III-V) of the airframe `{r['file']}`: per case, the relaxed-hover
(periodic) solution within the thrust limits [{v['f_min']:g}, {v['f_max']:g}] N, its margin, spin
rate and tilt, the controllability at it, and the LQR design (in `report.json`).

Weight {r['weight_N']:.4g} N, thrust-to-weight {r['thrust_to_weight']:.3f} (four rotors at f_max);
two opposing rotors must carry the weight (thrust-to-weight >= 2) and one rotor must (>= 4).

| case | lost | feasible | thrusts of the running rotors (N) | margin to f_max | spin rate (rad/s) | tilt of n (deg) | controllable | why not |
|---|---|---|---|---|---|---|---|---|
{chr(10).join(rows)}

{_spin_up_line(r['cases']['three'])}

One lost, the thrust ratio rho = f2 / f1 (the paper's 0.5 above) within the limits:
{'none' if not one else f'{one[0]:.2f} to {one[1]:.2f}'} (`fig3.png`: the Fig. 3 plot for this vehicle).

Frame: turned {r['frame']['turn_deg']:.1f} deg onto the rotors (the file's rotors {r['frame']['rotor_order']} are
the core's 1-4); product of inertia dropped: {r['frame']['dropped_product_of_inertia']:.3g} kg m^2.
Made by propfail {r['propfail_version']} (`propfail airframe report`).
"""


def write_report(airframe: str | os.PathLike | Airframe, out: str | os.PathLike, plot: bool = True,
                 spin_up: bool = True) -> dict[str, Any]:
    """`report.json`, `report.md` and `fig3.png` (matplotlib) in the folder `out` (written beside
    it and moved there at the end: a failure leaves nothing)."""
    a = airframe if isinstance(airframe, Airframe) else read_airframe(airframe)
    r = report(a, spin_up=spin_up)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        (tmp / "report.json").write_text(json.dumps(r, indent=1) + "\n")
        (tmp / "report.md").write_text(_markdown(r))
        if plot:
            paper.plot_fig3(a.vehicle, str(tmp / "fig3.png"), title=f"{r['airframe']}: propeller 4 lost (f1 = f3)",
                            force_max=2.1 * a.vehicle.f_max)
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return r
