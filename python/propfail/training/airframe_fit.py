"""`propfail airframe fit`: the controllers of an airframe file, designed, trained and evaluated
for that vehicle in one run (docs/airframe.md).

Stages, for the cases the report (`propfail.training.airframe.report`) finds feasible:

1. **report**: `report/` (report.json, report.md, fig3.png).
2. **RecoveryController**: the settings that carry the vehicle's scale, chosen on the
   selection seeds (777 + i) of the in-flight rows by a coordinate search, each knob from the
   shipped value: the detector's thresholds (tuned on the paper's 4.9 N vehicle: scaled by the
   weight, then x 0.5 / 1 / 2), one lost the spin-up rate the LQR takes over at (the shipped
   15 rad/s, the paper's 10, and fractions of the vehicle's periodic spin rate), two lost the axis
   weights and the recovering outer loop's omega_n. The paper's LQR for each lost set is
   designed from the vehicle's own linearisation in every candidate. `RecoveryController/`.
3. **networks**: DAgger by the shipped recipe (`hyperparams.yml`'s `dagger` entry of
   MidFlightOne-v0 / MidFlightTwo-v0), taught by the fitted RecoveryController told the truth,
   on the vehicle with the in-flight spread. `MidFlightOne-v0/`, `MidFlightTwo-v0/`.
4. **spin-up** (three lost feasible): the CMA-ES search of the spin-up law
   (`propfail.training.search`, the shipped recipe's regimes at `spin_up_generations`, from the
   shipped schedule) on LoseThree-v0 with the vehicle's own f_max. `LoseThree-v0/`.
5. **evaluation**: every fitted controller and the shipped RecoveryController / IndiController
   (tuned on the paper's vehicle) on the evaluation's rows for the vehicle (seeds 2026 + i):
   `evaluation.json`, `evaluation.md`.

Each folder loads with `propfail.load_policy(env_id, path=DIR/<folder>)` and flies in
`propfail evaluate --policy ID=DIR/<folder> --env-kwargs '{"vehicle": "DIR/airframe.yml"}'`;
the folders name the copied `airframe.yml` relatively, so DIR can move. Progress: one line per
step with the time spent and an estimate of the time left.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import os
import shutil
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Callable

import gymnasium as gym
import numpy as np

from .. import _arguments as arguments
from .._airframe import Airframe, read_airframe
from .._progress import duration
from ..envs.scenario import Scenario, scenario
from ..envs.success import ARREST, episode_metrics
from ..policies import IndiController, LqrPolicy, RecoveryController, load_policy
from ..policies.recovery import DEFAULT_CASE_OPTIONS
from ..policies.paths import policy_dir, read_yaml
from ..policies.recovery import folder as recovery_folder
from . import search
from .airframe import write_report
from .evaluation import run_scenario
from .imitation import DaggerConfig, dagger
from .hyperparams import DEFAULT_HYPERPARAMS, load_hyperparams
from .runs import to_yaml_data, write_json, write_yaml

__all__ = ["FitConfig", "fit", "FIT_ROWS", "PAPER_WEIGHT_N", "PAPER_ONE_LOST_SPIN"]

#: The in-flight row of each case, and the fixed-lost-set row its LQR flies.
FIT_ROWS: dict[str, tuple[str, str]] = {"one": ("MidFlightOne-v0", "LoseOne-v0"), "two_opposing": ("MidFlightTwo-v0", "LoseTwo-v0")}
#: The paper's vehicle: the weight (N) the detector's shipped thresholds were tuned at, and its
#: one-lost spin rate (rad/s) the shipped hand-over rate (15 rad/s) is a fraction of.
PAPER_WEIGHT_N = 0.5 * 9.81
PAPER_ONE_LOST_SPIN = 19.6
#: The healthy flight the detector's thresholds are judged on too (a false alarm spins it up).
HEALTHY_ROW = "healthy hover mocap"
#: Rough costs (s on the 2-core machine) of the pieces, for the estimate of the time left: one
#: selection row of 100 episodes, one CMA-ES generation of 24 x 32 episodes, one evaluation
#: row of 100 episodes.
COST_ROW_S, COST_GENERATION_S, COST_EVAL_S = 0.3, 3.7, 3.0
#: A DAgger round r (1, 2, ...) of 128 envs: its rollouts, and the training on all r rounds' data.
COST_ROLLOUT_S, COST_EPOCH_ROUND_S = 8.0, 1.75
#: The name of the copied airframe file in the output folder.
AIRFRAME_FILE = "airframe.yml"


@dataclasses.dataclass(frozen=True)
class FitConfig:
    """What a fit flies. The defaults are the shipped recipes; the test flies a tiny one."""

    #: DAgger rounds per network and envs per round (None: the recipe's), and training epochs
    #: per round: 2, not the recipe's 4, so that both networks fit the hour (on the paper's
    #: vehicle 2 epochs gave 99 % in 12.8 min against the shipped 100 % in 40 min, RESULTS.md).
    rounds: int | None = None
    num_envs: int | None = None
    epochs: int | None = 2
    #: DAgger's exploration noise on the action (None: the recipe's 0.1). On the Hummingbird
    #: (10:1) 0.1 is half the hover thrust; scaled to the paper's share (0.03) its networks held
    #: fewer episodes (RESULTS.md section 11), so the recipe's stays.
    action_noise: float | None = None
    #: Train the networks (needs the `train` extra: torch, stable-baselines3).
    networks: bool = True
    #: Generations of each spin-up regime (0: no search), population, episodes per candidate.
    spin_up_generations: int = 40
    spin_up_popsize: int = 24
    spin_up_episodes: int = 32
    #: Episodes and seed of the baseline selection, and of the evaluation.
    selection_episodes: int = 100
    selection_seed: int = 777
    episodes: int = 100
    seed: int = 2026
    network_seed: int = 0

    def __post_init__(self) -> None:
        for name in ("selection_episodes", "episodes", "spin_up_popsize", "spin_up_episodes"):
            arguments.integer(name, getattr(self, name), 1, 100_000)
        for name in ("rounds", "num_envs", "epochs"):
            if getattr(self, name) is not None:
                arguments.integer(name, getattr(self, name), 1, 100_000)
        arguments.integer("spin_up_generations", self.spin_up_generations, 0, 100_000)
        if self.action_noise is not None and not (isinstance(self.action_noise, (int, float)) and 0 <= self.action_noise <= 1):
            raise ValueError(f"action_noise: must be None or a number in [0, 1], got {self.action_noise!r}")


class _Clock:
    """Progress lines with the time spent and an estimate of the time left (work in units)."""

    def __init__(self, plan: dict[str, float], say: Callable[[str], None]):
        self.plan, self.done, self.say, self.t0 = dict(plan), 0.0, say, time.perf_counter()

    def step(self, stage: str, what: str, units: float = 0.0) -> None:
        self.done += units
        spent = time.perf_counter() - self.t0
        total = sum(self.plan.values())
        left = spent * (total - self.done) / self.done if self.done > 0 else math.nan
        est = "" if not math.isfinite(left) else f", about {duration(left)} left"
        self.say(f"[fit] {stage}: {what} ({duration(spent)}{est})")


def _row(name: str, vehicle_file: Path, **extra: Any) -> Scenario:
    sc = scenario(name)
    return dataclasses.replace(sc, env_kwargs={**sc.env_kwargs, "vehicle": str(vehicle_file), **extra})


def _score(m: dict[str, np.ndarray]) -> tuple[float, float, float]:
    """Larger is better: success, then fewer terminated, then less altitude lost."""
    return (float(m["success"].mean()), -float(m["terminated"].mean()), -float(np.median(m["altitude_loss"])))


def _options_for(base: dict[str, Any], knob: str, value: Any) -> dict[str, Any]:
    o = copy.deepcopy(base)
    if knob == "thresholds":
        o["threshold"], o["threshold_recovering"] = value
    else:
        case, key = knob.split(".", 1)
        o.setdefault("case_options", {}).setdefault(int(case), {})[key] = value
    return o


def _recovery_candidates(rep: dict[str, Any], weight_n: float) -> list[tuple[str, list[Any], list[str]]]:
    """(knob, values with the starting one first, the cases whose rows judge it)."""
    s = weight_n / PAPER_WEIGHT_N
    feasible = [c for c in FIT_ROWS if rep["cases"][c]["feasible"]]
    out: list[tuple[str, list[Any], list[str]]] = [
        ("thresholds", [(0.4 * s * k, 0.8 * s * k) for k in (1.0, 0.5, 2.0)], [*feasible, "healthy"])]
    if "one" in feasible:
        spin = float(rep["cases"]["one"]["spin_rate_rad_s"])
        # the shipped 15 rad/s, the paper's 10 (Section V-D), and fractions of the vehicle's spin
        rates = [15.0, 10.0] + [round(spin * f, 3) for f in (15.0 / PAPER_ONE_LOST_SPIN, 0.5, 0.9)]
        out.append(("1.spin_up_rate", list(dict.fromkeys(r for r in rates if r < spin)), ["one"]))
    if "two_opposing" in feasible:
        out.append(("2.q_axis", [[20.0, 20.0], [5.0, 5.0], [100.0, 100.0], [1000.0, 2.0]], ["two_opposing"]))
        out.append(("2.omega_n", [1.0, 0.7, 1.5], ["two_opposing"]))
    return out


def _fit_recovery(rep: dict[str, Any], vehicle_file: Path, weight_n: float, cfg: FitConfig, clock: _Clock) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The coordinate search of the RecoveryController's settings; returns them and the log."""
    options: dict[str, Any] = {"case_options": copy.deepcopy(DEFAULT_CASE_OPTIONS)}
    rows = {c: _row(FIT_ROWS[c][0], vehicle_file) for c in FIT_ROWS if rep["cases"][c]["feasible"]}
    rows["healthy"] = _row(HEALTHY_ROW, vehicle_file)  # the thresholds must not raise false alarms
    envs = {c: gym.make(sc.env_id, **sc.env_kwargs) for c, sc in rows.items()}
    cache: dict[str, dict[str, tuple[float, float, float]]] = {}
    log: list[dict[str, Any]] = []

    def judge(o: dict[str, Any], cases: list[str]) -> tuple[float, float, float]:
        key = json.dumps(o, sort_keys=True)
        scores = cache.setdefault(key, {})
        for c in cases:
            if c not in scores:
                pol = RecoveryController.for_env(envs[c], **o)
                scores[c] = _score(episode_metrics(rows[c].rule, run_scenario(rows[c], pol, cfg.selection_episodes, cfg.selection_seed)))
        return tuple(float(np.mean([scores[c][i] for c in cases])) for i in range(3))  # type: ignore[return-value]

    try:
        for knob, values, cases in _recovery_candidates(rep, weight_n):
            best, best_score = None, None
            for v in values:
                o = _options_for(options, knob, v)
                try:
                    sc = judge(o, cases)
                except ValueError as e:  # a design the vehicle does not admit (an LQR without a gain)
                    log.append({"knob": knob, "value": to_yaml_data(v), "error": str(e)})
                    continue
                log.append({"knob": knob, "value": to_yaml_data(v), "success": sc[0], "terminated": -sc[1], "altitude_loss_median_m": -sc[2]})
                clock.step("RecoveryController", f"{knob} = {v}: success {100 * sc[0]:.0f} % on {', '.join(cases)}",
                           COST_ROW_S * len(cases) * cfg.selection_episodes / 100)
                # the shipped value is judged first and stays unless beaten: on success, or at the same
                # success (not none) on fewer terminated, then less altitude lost
                if best_score is None or sc[0] > best_score[0] or (sc[0] == best_score[0] > 0 and sc > best_score):
                    best, best_score = o, sc
            if best is not None:
                options = best
    finally:
        for e in envs.values():
            e.close()
    return options, log


def _relative(data: Any, absolute: str, relative: str) -> Any:
    """`data` with every string `absolute` replaced by `relative` (the folders name the copied airframe)."""
    if isinstance(data, dict):
        return {k: _relative(v, absolute, relative) for k, v in data.items()}
    if isinstance(data, list):
        return [_relative(v, absolute, relative) for v in data]
    return relative if data == absolute else data


def _train_network(env_name: str, vehicle_file: Path, expert_options: dict[str, Any], out: Path, cfg: FitConfig,
                   clock: _Clock) -> Path:
    env_id = f"propfail/{env_name}"
    hp = load_hyperparams(DEFAULT_HYPERPARAMS, env_id, "dagger")
    features = hp.pop("features", {})
    fields = {f.name for f in dataclasses.fields(DaggerConfig)}
    hp = {k: v for k, v in hp.items() if k in fields}
    if cfg.rounds is not None:
        hp["rounds"] = cfg.rounds
    if cfg.num_envs is not None:
        hp["num_envs"] = cfg.num_envs
    if cfg.epochs is not None:
        hp["epochs"] = cfg.epochs
    if cfg.action_noise is not None:
        hp["action_noise"] = cfg.action_noise
    teacher = {k: v for k, v in expert_options.items() if k not in ("threshold", "threshold_recovering")}
    dc = DaggerConfig(env_id=env_id, env_kwargs={"vehicle": str(vehicle_file)}, expert_options=teacher, features=features,
                      seed=cfg.network_seed, **hp)
    rounds = dc.rounds

    def say(line: str) -> None:
        try:
            row = json.loads(line)
        except ValueError:
            return
        clock.step(f"{env_name} network", f"DAgger round {row['round'] + 1}/{rounds}, student success "
                   f"{row['student_success']:.2f}", _round_cost(row["round"] + 1, dc.epochs, dc.num_envs))

    dagger(dc, out, say=say)
    (out / "vecnormalize.pkl").unlink(missing_ok=True)  # the .npz holds the statistics; a pickle runs code
    config = read_yaml(out / "config.yml")
    write_yaml(out / "config.yml", _relative(config, str(vehicle_file), f"../{AIRFRAME_FILE}"))
    return out


def _search_spin_up(vehicle_file: Path, f_max: float, out: Path, cfg: FitConfig, clock: _Clock) -> Path:
    env_id = "propfail/LoseThree-v0"
    hp = copy.deepcopy(load_hyperparams(DEFAULT_HYPERPARAMS, env_id, "cmaes"))
    hp.update(popsize=cfg.spin_up_popsize, episodes=cfg.spin_up_episodes)
    for r in hp["regimes"]:
        r["generations"] = cfg.spin_up_generations
    # from the shipped schedule (a level hover's spin-up that holds the fall to metres on other
    # vehicles too), not from the search's blank start (every fall a crash)
    args = SimpleNamespace(env_id=env_id, num_envs=None, total_steps=None, trained_agent=str(policy_dir(env_id)), seed=cfg.network_seed,
                           env_kwargs=json.dumps({"vehicle": str(vehicle_file), "f_max": f_max}), checkpoint_steps=0,
                           progress_bar=False, verbose=0)
    out.mkdir(parents=True, exist_ok=True)
    search.train(args, hp, out)
    shutil.rmtree(out / "checkpoints", ignore_errors=True)
    shutil.rmtree(out / "tb", ignore_errors=True)
    config = _relative(read_yaml(out / "config.yml"), str(vehicle_file), f"../{AIRFRAME_FILE}")
    write_yaml(out / "config.yml", _relative(config, args.trained_agent, f"the shipped {env_id} schedule"))
    clock.step("spin-up", f"searched ({len(hp['regimes'])} regimes x {cfg.spin_up_generations} generations)",
               _spin_up_cost(cfg))
    return out


def _round_cost(r: int, epochs: int, num_envs: int) -> float:
    return (COST_ROLLOUT_S + COST_EPOCH_ROUND_S * epochs * r) * num_envs / 128


def _spin_up_cost(cfg: FitConfig) -> float:
    return 3 * cfg.spin_up_generations * COST_GENERATION_S * cfg.spin_up_popsize * cfg.spin_up_episodes / 768 + 3 * COST_EVAL_S


def _evaluate(rep: dict[str, Any], vehicle_file: Path, f_max: float, folders: dict[str, Path], options: dict[str, Any],
              cfg: FitConfig, clock: _Clock) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []

    def fly(row: str, controller: str, policy: Any, sc: Scenario) -> None:
        m = episode_metrics(sc.rule, run_scenario(sc, policy, cfg.episodes, cfg.seed))
        rows.append({"row": row, "controller": controller, "success": float(m["success"].mean()),
                     "terminated": float(m["terminated"].mean()), "altitude_loss_median_m": float(np.median(m["altitude_loss"])),
                     "episodes": cfg.episodes, "seed": cfg.seed})
        clock.step("evaluation", f"{row} / {controller}: success {100 * rows[-1]['success']:.0f} %", COST_EVAL_S * cfg.episodes / 100)

    for case, (in_flight, fixed) in FIT_ROWS.items():
        if not rep["cases"][case]["feasible"]:
            continue
        sc = _row(in_flight, vehicle_file)
        env_id = sc.env_id
        probe = gym.make(env_id, **sc.env_kwargs)
        fly(in_flight, "RecoveryController (fitted)", load_policy(env_id, path=folders["RecoveryController"]), sc)
        fly(in_flight, "RecoveryController (as shipped)", RecoveryController.for_env(probe), sc)
        fly(in_flight, "IndiController (as shipped)", IndiController.for_env(probe), sc)
        probe.close()
        if in_flight in folders:
            fly(in_flight, "network (fitted)", load_policy(env_id, path=folders[in_flight]), sc)
        sc = _row(fixed, vehicle_file)
        n_lost = 1 if case == "one" else 2
        with gym.make(sc.env_id, **sc.env_kwargs) as probe:
            fly(fixed, "LQR (the paper's weights)", LqrPolicy.for_env(probe), sc)
            fitted = options.get("case_options", {}).get(n_lost, {})
            lqr_fitted = {k: v for k, v in fitted.items() if k in ("q_axis", "spin_up_rate")}
            if lqr_fitted:
                fly(fixed, f"LQR (fitted: {json.dumps(lqr_fitted)})", LqrPolicy.for_env(probe, **lqr_fitted), sc)
    if "LoseThree-v0" in folders:
        sc = dataclasses.replace(_row("LoseThree-v0", vehicle_file, f_max=f_max), rule=ARREST)
        fly("LoseThree-v0", "spin-up law (searched)", load_policy(sc.env_id, path=folders["LoseThree-v0"]), sc)
    return rows


def _markdown(name: str, rows: list[dict[str, Any]], rep: dict[str, Any], options: dict[str, Any], wall_s: float) -> str:
    feas = " | ".join(f"{c}: {'yes' if rep['cases'][c]['feasible'] else 'no'}" for c in rep["cases"])
    table = "\n".join(f"| {r['row']} | {r['controller']} | {100 * r['success']:.0f} % | {100 * r['terminated']:.0f} % | "
                      f"{r['altitude_loss_median_m']:.2f} |" for r in rows)
    return f"""# {name}: fitted controllers

Feasible ({rep['thrust_to_weight']:.2f} thrust-to-weight): {feas}. Evaluation: {rows[0]['episodes'] if rows else 0} episodes
per row from seed {rows[0]['seed'] if rows else '-'} on the vehicle (`airframe.yml`), with each row's spread and sensors.

| row | controller | success | terminated | altitude loss median (m) |
|---|---|---|---|---|
{table}

Fitted RecoveryController settings (`RecoveryController/config.yml`): `{json.dumps(to_yaml_data(options))}`.
Wall clock of the fit: {duration(wall_s)}. Made by `propfail airframe fit`.
"""


def fit(airframe: str | os.PathLike | Airframe, out: str | os.PathLike, cfg: FitConfig | None = None,
        say: Callable[[str], None] = print) -> dict[str, Any]:
    """Runs the fit (module docstring) into the new folder `out` (built beside it and moved there
    at the end: a failure leaves nothing); returns `fit.json`'s content."""
    cfg = cfg or FitConfig()
    a = airframe if isinstance(airframe, Airframe) else read_airframe(airframe)
    out = Path(out)
    if out.exists():
        raise FileExistsError(f"--out: {out} exists (choose another folder)")
    if cfg.networks:
        import torch  # noqa: F401  (fail before any work when the train extra is missing)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.parent / f".{out.name}.partial"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    t0 = time.perf_counter()
    try:
        if a.path is None:
            raise ValueError("airframe: read from a file or a preset's name")
        shutil.copyfile(a.path, tmp / AIRFRAME_FILE)
        vehicle_file = (tmp / AIRFRAME_FILE).resolve()
        rep = write_report(a, tmp / "report")
        v = a.vehicle
        feasible = [c for c in FIT_ROWS if rep["cases"][c]["feasible"]]
        three = bool(rep["cases"]["three"]["feasible"]) and cfg.spin_up_generations > 0
        # the plan in seconds on the 2-core machine (COST_*), for the estimate of the time left
        candidates = _recovery_candidates(rep, v.mass * v.gravity) if feasible else []
        rounds = cfg.rounds or 20
        dagger_s = sum(_round_cost(r, cfg.epochs or 4, cfg.num_envs or 128) for r in range(1, rounds + 1)) * len(feasible) * cfg.networks
        plan = {"recovery": sum(len(vals) * len(cases) for _, vals, cases in candidates) * COST_ROW_S * cfg.selection_episodes / 100,
                "networks": dagger_s,
                "spin-up": _spin_up_cost(cfg) if three else 0.0,
                "evaluation": (6 * len(feasible) + three) * COST_EVAL_S * cfg.episodes / 100}
        clock = _Clock(plan, say)
        clock.step("report", ", ".join(f"{c} {'feasible' if rep['cases'][c]['feasible'] else 'not feasible'}" for c in rep["cases"]))
        folders: dict[str, Path] = {}
        if feasible:
            options, search_log = _fit_recovery(rep, vehicle_file, v.mass * v.gravity, cfg, clock)
            folders["RecoveryController"] = tmp / "RecoveryController"
            folders["RecoveryController"].mkdir()
            write_yaml(folders["RecoveryController"] / "config.yml",
                       {"algo": recovery_folder.ALGO, "controller": "RecoveryController",
                        "env_kwargs": {"vehicle": f"../{AIRFRAME_FILE}"}, "options": options, "selection": search_log})
            load_policy(f"propfail/{FIT_ROWS[feasible[0]][0]}", path=folders["RecoveryController"])  # loads, before hours of work
            if cfg.networks:
                for case in feasible:
                    name = FIT_ROWS[case][0]
                    folders[name] = _train_network(name, vehicle_file, options, tmp / name, cfg, clock)
                    load_policy(f"propfail/{name}", path=folders[name])
        else:
            options, search_log = {}, []
            say("[fit] neither one nor two lost is feasible: no RecoveryController and no networks")
        if three:
            folders["LoseThree-v0"] = _search_spin_up(vehicle_file, float(v.f_max), tmp / "LoseThree-v0", cfg, clock)
        rows = _evaluate(rep, vehicle_file, float(v.f_max), folders, options, cfg, clock)
        wall = time.perf_counter() - t0
        result = {"airframe": a.name, "file": AIRFRAME_FILE, "config": dataclasses.asdict(cfg),
                  "feasible": {c: bool(rep["cases"][c]["feasible"]) for c in rep["cases"]},
                  "folders": {k: p.name for k, p in folders.items()}, "recovery_options": to_yaml_data(options),
                  "evaluation": rows, "wall_s": round(wall, 1)}
        write_json(tmp / "fit.json", result)
        (tmp / "evaluation.md").write_text(_markdown(a.name, rows, rep, options, wall))
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    say(f"[fit] done in {duration(wall)}: {out}")
    return result
