"""CMA-ES policy search for the three-lost spin-up law (`training/train.py --algo cmaes`).

CMA-ES searches the numbers of a `propfail.policies.spinup.law.SpinUpPolicy` directly on the
episode outcome, where PPO found no spin-up from hover (its reward arrives seconds after the few
decisive tenths of a second). Every generation flies each candidate on the same fresh random
hover failures (common random numbers, one native batch), costed by
`propfail.policies.spinup.space.outcome_cost`. Why a search: docs/three-lost-spin-up.md.
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..envs.scenario import Scenario
from ..envs.success import SuccessRule
from ..policies.spinup.law import SpinUpLaw, SpinUpPolicy, SpinUpSchedule
from ..policies.spinup.space import SearchSpace, episode_costs
from .evaluation import run_scenario
from .hyperparams import merge_env_kwargs, resolved_env_kwargs
from .runs import write_json, write_yaml
import gymnasium as gym

#: Seeds of training episodes: generation g uses seed TRAIN_SEED0 + 1000 * (g + 1000 * run seed), far
#: from the evaluation (2026 + i) and hand-over selection (777 + i) seeds.
TRAIN_SEED0 = 1_000_000


def fly(space: SearchSpace, thetas: list[np.ndarray], sc: Scenario, episodes: int, seed: int, vehicle: Any,
        control_hz: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Costs (C, episodes) and metrics of every candidate on the same episodes."""
    laws = [space.law(th) for th in thetas]
    policy = SpinUpPolicy.population(laws, episodes, vehicle, control_hz)
    log = run_scenario(sc, policy, episodes, seed, repeat=len(laws))
    cost, m = episode_costs(sc, log)
    shape = (len(laws), episodes)
    return cost.reshape(shape), {k: v.reshape(shape) for k, v in m.items()}


def _regimes(hp: dict[str, Any]) -> list[dict[str, Any]]:
    """The file's `regimes` (one search each, in order), or one regime from the top-level keys."""
    top = {k: hp[k] for k in ("generations", "open_loop", "adaptive", "adapt_only", "adapt_inertia", "adapt_inertia_low",
                              "shifts", "init", "env_kwargs", "knots_s") if k in hp}
    regimes = hp.get("regimes") or [{"name": "all", **top}]
    out = []
    for i, r in enumerate(regimes):
        bound = r.get("below_yaw_rate")
        if (bound is None) != (i == len(regimes) - 1):
            raise ValueError(f"regimes[{i}].below_yaw_rate: every regime but the last needs a bound (rad/s), the last none")
        out.append({"name": r.get("name", f"regime{i}"), "below_yaw_rate": math.inf if bound is None else float(bound),
                    "generations": int(r.get("generations", hp.get("generations", 300))), "open_loop": bool(r.get("open_loop", True)),
                    "adaptive": bool(r.get("adaptive", False)) or bool(r.get("adapt_only", False))
                                or bool(r.get("adapt_inertia", False)) or bool(r.get("adapt_inertia_low", False)),
                    "adapt_only": bool(r.get("adapt_only", False)),
                    "adapt_inertia": bool(r.get("adapt_inertia", False)),
                    "adapt_inertia_low": bool(r.get("adapt_inertia_low", False)),
                    "shifts": [str(n) for n in r.get("shifts") or ()],
                    "knots_s": [float(t) for t in r.get("knots_s") or ()],
                    "init": dict(r.get("init") or {}), "env_kwargs": dict(r.get("env_kwargs") or {})})
    return out


def train(args: Any, hp: dict[str, Any], run: Path) -> Path:
    """One CMA-ES search per regime (`hyperparams.yml`: `regimes`, each with its start
    distribution); writes config.yml, policy.json (the schedule of the final CMA means),
    train_log.csv, checkpoints/, tensorboard events and summary.json into `run`."""
    if args.num_envs:
        raise ValueError("--num-envs: cmaes flies popsize x episodes envs per generation; set them with --params")
    hidden = int(hp.get("hidden", 0))
    popsize = int(hp.get("popsize", 24))
    episodes = int(hp.get("episodes", 32))
    sigma0 = float(hp.get("sigma0", 0.5))
    base_kwargs = merge_env_kwargs(hp.get("env_kwargs"), json.loads(args.env_kwargs))
    regimes = _regimes(hp)
    if args.total_steps and len(regimes) > 1:
        raise ValueError("--total-steps: with several regimes set each one's generations with --params")
    config = {
        "env_id": args.env_id, "algo": "cmaes", "seed": args.seed, "policy": "spin_up",
        "hyperparams": {"hidden": hidden, "popsize": popsize, "episodes": episodes, "sigma0": sigma0, "regimes": regimes},
        "env_kwargs": resolved_env_kwargs(args.env_id, base_kwargs),
        "trained_agent": args.trained_agent,
    }
    write_yaml(run / "config.yml", config)
    start = SpinUpSchedule.load(Path(args.trained_agent) / "policy.json") if args.trained_agent else None
    (run / "checkpoints").mkdir(exist_ok=True)
    writer = _tensorboard(run)
    log_f = open(run / "train_log.csv", "w")
    log_f.write("regime,generation,env_steps,time_s,cost_mean_best,cost_mean_population,success_best,alt_loss_median_best,sigma\n")
    t0 = time.time()
    env_steps = 0
    laws: list[tuple[float, SpinUpLaw]] = []
    validation: dict[str, Any] = {}
    for ri, reg in enumerate(regimes):
        start_law = start.regimes[min(ri, len(start.regimes) - 1)][1] if start is not None else None
        if reg["adapt_only"] and start_law is None:
            raise ValueError(f"regimes[{ri}].adapt_only: needs the law to adapt (--trained-agent)")
        space = SearchSpace(hidden=hidden, open_loop=reg["open_loop"], adaptive=reg["adaptive"],
                            base=start_law if reg["adapt_only"] else None, knots_s=tuple(reg["knots_s"]),
                            inertia=reg["adapt_inertia"], inertia_low=reg["adapt_inertia_low"], only=tuple(reg["shifts"]))
        env_kwargs = merge_env_kwargs(base_kwargs, reg["env_kwargs"])
        sc = Scenario(reg["name"], args.env_id, env_kwargs,
                      SuccessRule(arrest=True, max_altitude_loss=float(hp.get("max_altitude_loss", 100.0))))
        probe = gym.make(args.env_id, **env_kwargs)
        cfg = probe.unwrapped.config
        probe.close()
        steps_per_episode = cfg.max_episode_steps
        generations = reg["generations"]
        if args.total_steps:  # env steps -> generations
            generations = max(1, math.ceil(int(float(args.total_steps)) / (popsize * episodes * steps_per_episode)))
        x0 = space.theta(start_law) if start_law is not None else space.x0(**reg["init"])
        theta, steps = _search(args, space, sc, cfg, x0, sigma0, popsize, episodes, generations, ri, reg["name"], log_f, writer, run, env_steps, t0,
                                int(hp.get("checkpoint_every", 25)))
        env_steps = steps
        law = space.law(theta)
        laws.append((reg["below_yaw_rate"], law))
        # the final mean on 100 fresh episodes of the regime (seed 777, the hand-over selection set)
        cost, m = fly(space, [theta], sc, 100, 777, cfg.vehicle, cfg.control_hz)
        validation[reg["name"]] = {"episodes": 100, "seed": 777, "success_rate": float(m["success"].mean()),
                                   "altitude_loss_median_m": float(np.median(m["altitude_loss"])),
                                   "altitude_loss_p90_m": float(np.percentile(m["altitude_loss"], 90)),
                                   "altitude_loss_within_3m_rate": float((m["altitude_loss"] <= 3.0).mean()), "cost_mean": float(cost.mean())}
        print(f"[cmaes] regime {reg['name']}: validation {validation[reg['name']]}", flush=True)
    log_f.close()
    SpinUpSchedule(tuple(laws)).save(run / "policy.json")
    wall = time.time() - t0
    summary = {
        "env_id": args.env_id, "algo": "cmaes", "seed": args.seed, "popsize": popsize, "episodes_per_candidate": episodes,
        "generations": {r["name"]: r["generations"] for r in regimes}, "total_env_steps": env_steps, "wall_clock_s": round(wall, 1),
        "env_steps_per_s": round(env_steps / max(wall, 1e-9), 1), "machine_cpus": os.cpu_count(), "validation": validation,
    }
    write_json(run / "summary.json", summary)
    if writer is not None:
        writer.close()
    print(f"[train] done in {wall:.0f} s ({summary['env_steps_per_s']:.0f} env steps/s)", flush=True)  # (the command prints the run folder once it is in place)
    return run


def _search(args, space, sc, cfg, x0, sigma0, popsize, episodes, generations, ri, name, log_f, writer, run, env_steps, t0,
            checkpoint_every):
    """One CMA-ES run; returns (final mean theta, env steps so far)."""
    import cma

    es = cma.CMAEvolutionStrategy(x0, sigma0, {"popsize": popsize, "seed": args.seed + 1 + 100 * ri, "verbose": -9})
    steps_per_gen = popsize * episodes * cfg.max_episode_steps
    # (a generation is millions of env steps: checkpoint every `checkpoint_every` generations,
    # none with --checkpoint-steps 0)
    every = int(checkpoint_every) if args.checkpoint_steps else 0
    bar = _progress(generations, args.progress_bar, name)
    for g in range(generations):
        thetas = es.ask()
        seed = TRAIN_SEED0 + 1000 * (g + 1000 * (args.seed + 100 * ri))
        cost, m = fly(space, thetas, sc, episodes, seed, cfg.vehicle, cfg.control_hz)
        env_steps += steps_per_gen
        es.tell(thetas, list(cost.mean(axis=1)))
        i = int(np.argmin(cost.mean(axis=1)))
        row = [name, g, env_steps, round(time.time() - t0, 1), round(float(cost[i].mean()), 3), round(float(cost.mean()), 3),
               round(float(m["success"][i].mean()), 4), round(float(np.median(m["altitude_loss"][i])), 2), round(float(es.sigma), 4)]
        log_f.write(",".join(map(str, row)) + "\n")
        log_f.flush()
        if writer is not None:
            for key, v in zip(("cost_best", "cost_population", "success_best", "alt_loss_median_best", "sigma"), row[4:]):
                writer.add_scalar(f"{name}/{key}", v, env_steps)
        if every and (g + 1) % every == 0:
            space.law(es.result.xfavorite).save(run / "checkpoints" / f"{name}_gen{g + 1:04d}.json")
        if bar is not None:
            bar.update(1)
            bar.set_postfix(cost=row[4], success=row[6], alt=row[7])
        elif args.verbose:
            print(f"[cmaes] {name} gen {g} cost {row[4]} (pop {row[5]}) success {row[6]} alt {row[7]} sigma {row[8]}", flush=True)
    if bar is not None:
        bar.close()
    return np.asarray(es.result.xfavorite), env_steps


def _tensorboard(run: Path):
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:  # tensorboard is in the train extra; the search itself needs neither
        return None
    return SummaryWriter(str(run / "tb"))


def _progress(total: int, enabled: bool, name: str):
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc=f"cmaes {name}", unit="gen")
