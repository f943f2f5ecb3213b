"""CMA-ES policy search for the three-lost spin-up law (`training/train.py --algo cmaes`).

PPO did not find the spin-up from hover (RESULTS.md section 4): the reward arrives seconds after
the few decisive tenths of a second, and the search space of a 128x128 network is large. Here
the policy is `propfail.spinup.SpinUpPolicy` (full thrust, coast, a thrust law on 13 body-frame
features, hand-over to the LQR), and CMA-ES searches its ~17 numbers directly on the episode
outcome. Every generation flies each candidate on the same `episodes` fresh random hover
failures (common random numbers, one native batch); the cost per episode is

    crash or leaving the box:  350 + 100 * (fraction of the episode not flown)
    otherwise:                 altitude lost (m) + 30 * (not a success) + 5 * min(max |v_z| of the last 2 s, 10)

with success the evaluation's (`propfail.training.metrics`: descent arrested and holding,
<= 100 m lost).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import OBS
from ..spinup import ADAPT_S, N_ADAPT, N_FEATURES, SHIFT_FIELDS, SpinUpLaw, SpinUpPolicy, SpinUpSchedule, n_weights
from .evaluation import Scenario, run_scenario
from .hyperparams import merge_env_kwargs, resolved_env_kwargs
from .metrics import SuccessRule, episode_metrics
from .runs import write_json, write_yaml

#: Seeds of training episodes: generation g uses seed TRAIN_SEED0 + 1000 * (g + 1000 * run seed), far
#: from the evaluation (2026 + i) and hand-over selection (777 + i) seeds.
TRAIN_SEED0 = 1_000_000


@dataclass(frozen=True)
class SearchSpace:
    """theta (what CMA-ES moves, O(1) scaled) <-> SpinUpLaw."""

    hidden: int = 0
    #: Search the open-loop phases (full thrust, coast); without, both are 0 s (yawing starts).
    open_loop: bool = True
    #: Search `SpinUpLaw.adapt` too (the shifts per unit of `vehicle_delta`; linear open-loop
    #: laws): theta's last N_ADAPT entries, 0.1 s per unit for the phases, 1 for the weights.
    adaptive: bool = False
    #: With `adaptive`: search only the shifts, around this law (which flies unchanged on the
    #: nominal vehicle); theta is then the N_ADAPT entries alone.
    base: SpinUpLaw | None = None
    #: With `adaptive`: search `SpinUpLaw.adapt_inertia` as well (the shifts per unit of
    #: `inertia_delta`), N_ADAPT more entries after `adapt`'s, in the same units.
    inertia: bool = False
    #: With `adaptive`: search `SpinUpLaw.adapt_inertia_low` as well (the shifts per unit of the
    #: negative part of `inertia_delta`), N_ADAPT more entries after the others, in the same units.
    inertia_low: bool = False
    #: With `base`: the shift fields theta moves (of "adapt", "adapt_inertia", "adapt_inertia_low"),
    #: the others staying the base law's; () every one the flags above name.
    only: tuple[str, ...] = ()
    #: () weights constant in time; else the law's `knots_s` (s after its open-loop phases), one
    #: row of weights searched per knot (a law with fewer knots starts every row from its last)
    knots_s: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.knots_s and self.base is not None:
            raise ValueError("knots_s: the base law of an adapt-only search brings its own knots")
        if self.adaptive and (self.hidden != 0 or not self.open_loop):
            raise ValueError("adaptive: needs a linear law (hidden 0) with its open-loop phases (open_loop)")
        if self.base is not None and not (self.adaptive and self.base.hidden == self.hidden):
            raise ValueError("base: only for an adaptive search, with a law of the same hidden size")
        for name in ("inertia", "inertia_low"):
            if getattr(self, name) and not self.adaptive:
                raise ValueError(f"{name}: the inertia shifts are searched with the adaptive ones (adaptive)")
        if self.only:
            if self.base is None or any(n not in SHIFT_FIELDS for n in self.only) or len(set(self.only)) != len(self.only):
                raise ValueError(f"only: distinct names of {SHIFT_FIELDS}, with a base law (adapt-only search); got {list(self.only)}")

    @property
    def shift_fields(self) -> tuple[str, ...]:
        """The `SpinUpLaw` shift fields theta carries, in its order."""
        if self.only:
            return tuple(self.only)
        if not self.adaptive:
            return ()
        return ("adapt",) + ("adapt_inertia",) * self.inertia + ("adapt_inertia_low",) * self.inertia_low

    @property
    def n_shifts(self) -> int:
        """theta's trailing shift entries: N_ADAPT per field of `shift_fields`."""
        return N_ADAPT * len(self.shift_fields)

    @property
    def dim(self) -> int:
        if self.base is not None:
            return self.n_shifts
        return (4 if self.open_loop else 2) + self.n_knots * n_weights(self.hidden) + self.n_shifts

    @property
    def n_knots(self) -> int:
        return max(1, len(self.knots_s))

    def x0(self, **law_fields: float) -> np.ndarray:
        """The 0.3 s / 0.3 s open-loop start of the issue's study and the tumble-damping law
        'more thrust when q > 0' (docs/three-lost-spin-up.md) as the initial mean; `law_fields`
        override SpinUpLaw fields (e.g. handover_rate_error)."""
        skip = 0 if self.hidden == 0 else n_weights(self.hidden) - N_FEATURES
        w = np.zeros(n_weights(self.hidden))
        w[skip + 1] = 4.0  # weight of q / 50
        fields = {"full_thrust_s": 0.3, "coast_s": 0.3, "handover_rate_error": 6.0, "handover_up": 0.97, **law_fields}
        return self.theta(SpinUpLaw(weights=tuple(w), hidden=self.hidden, **fields))  # (rows tiled over the knots)

    def law(self, theta: np.ndarray) -> SpinUpLaw:
        th = np.asarray(theta, dtype=np.float64)
        if self.base is not None:
            if th.shape != (self.n_shifts,):
                raise ValueError(f"theta: expected {self.n_shifts} shifts around the base law, got shape {th.shape}")
            return dataclasses.replace(self.base, **self._shift_fields(th))
        if th.shape != (self.dim,):
            raise ValueError(f"theta: expected {self.dim} numbers, got shape {th.shape}")
        if not self.open_loop:
            th = np.concatenate([[-3.0, -3.0], th])  # 0 s each
        shifts: dict[str, tuple[float, ...]] = {}
        if self.adaptive:
            th, shifts = th[:-self.n_shifts], self._shift_fields(th[-self.n_shifts:])
        # an adaptive law's burst lasts until it has read the thrust limit (ADAPT_S)
        full = max(ADAPT_S if self.adaptive else 0.0, 0.3 + 0.1 * th[0])
        return SpinUpLaw(
            full_thrust_s=full,
            coast_s=max(0.0, 0.3 + 0.1 * th[1]),
            handover_rate_error=max(0.5, 6.0 + 2.0 * th[2]),
            handover_up=float(np.clip(0.97 + 0.02 * th[3], -1.0, 0.999)),
            hidden=self.hidden,
            weights=tuple(float(w) for w in th[4:]),
            knots_s=tuple(self.knots_s),
            **shifts,
        )

    def _shift_fields(self, th: np.ndarray) -> dict[str, tuple[float, ...]]:
        return {name: _shifts(th[i * N_ADAPT:(i + 1) * N_ADAPT]) for i, name in enumerate(self.shift_fields)}

    def theta(self, law: SpinUpLaw) -> np.ndarray:
        """The inverse of `law` (where not clipped), to start or continue a search from a law."""
        if law.hidden != self.hidden:
            raise ValueError(f"law: hidden {law.hidden} != search space hidden {self.hidden}")
        rows = law.weight_rows()
        if self.base is None and tuple(law.knots_s) != tuple(self.knots_s):
            if law.n_knots != 1:
                raise ValueError(f"law: its knots {list(law.knots_s)} are not the search space's {list(self.knots_s)}")
            rows = np.repeat(rows, self.n_knots, axis=0)  # a law constant in time: the same row at every knot
        head = [(law.handover_rate_error - 6.0) / 2.0, (law.handover_up - 0.97) / 0.02]
        if self.open_loop:
            head = [(law.full_thrust_s - 0.3) / 0.1, (law.coast_s - 0.3) / 0.1, *head]
        weights = rows.ravel()
        if not self.adaptive:
            return np.array([*head, *weights])
        # a fixed law starts an adaptive search with no shift
        shifts = np.concatenate([np.array(getattr(law, name) or (0.0,) * N_ADAPT) / _SHIFT_SCALE
                                 for name in self.shift_fields])
        return shifts if self.base is not None else np.array([*head, *weights, *shifts])


#: theta units of `SpinUpLaw.adapt`: 0.1 s per unit for the two phase shifts, 1 for the weights'.
_SHIFT_SCALE = np.array([0.1, 0.1] + [1.0] * N_FEATURES)


def _shifts(theta: np.ndarray) -> tuple[float, ...]:
    """`SpinUpLaw.adapt` from its N_ADAPT theta entries."""
    return tuple(float(v) for v in np.asarray(theta) * _SHIFT_SCALE)


def episode_costs(sc: Scenario, log: dict[str, np.ndarray]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Per-episode cost (see the module doc) and `episode_metrics` of one batch."""
    m = episode_metrics(sc.rule, log)
    alive = log["alive"]
    last = sc.rule.tail_steps(float(log["dt"]))
    vz_tail = np.abs(log["obs"][-last:, :, OBS["vel"]][..., 2]).max(axis=0)
    flown = alive.sum(axis=0) / alive.shape[0]  # (of the logged steps)
    return outcome_cost(m["terminated"], flown, m["altitude_loss"], m["success"], vz_tail), m


def outcome_cost(terminated: np.ndarray, flown: np.ndarray, altitude_loss: np.ndarray, success: np.ndarray,
                 vz_tail: np.ndarray) -> np.ndarray:
    """The module doc's cost of episodes: whether each crashed or left the box, the share of
    it flown, the altitude lost (m), whether it is a success, and its max |v_z| over the tail (m/s)."""
    return np.where(terminated, 350.0 + 100.0 * (1.0 - flown), altitude_loss + 30.0 * ~success + 5.0 * np.minimum(vz_tail, 10.0))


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
    import gymnasium as gym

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
    print(f"[train] done in {wall:.0f} s ({summary['env_steps_per_s']:.0f} env steps/s): {run}", flush=True)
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
