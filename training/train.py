"""Trains a Stable-Baselines3 agent (PPO or SAC) on a propfail task.

    python training/train.py --env-id propfail/LoseThree-v0 --algo ppo --seed 0

One experiment per invocation (cleanrl style); hyperparameters are data in
`training/hyperparams.yml`, keyed by env id and algorithm (rl-baselines3-zoo style). Every run
folder (`runs/{env}__{algo}__{seed}__{time}` by default) holds what is needed to reproduce and
use it: `command.txt`, `args.yml`, `config.yml` (resolved hyperparameters, env kwargs and
curriculum), `model.zip`, `vecnormalize.pkl`, the logs (`progress.csv`, `*.monitor.csv`,
tensorboard events), `checkpoints/` and `summary.json` (wall-clock time, env steps per second).
`--ship` copies the finished run into `policies/<EnvName>/`, where
`propfail.load_policy(env_id)` finds it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import random
import shlex
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

import common  # noqa: E402


@dataclass
class Args:
    env_id: str = "propfail/LoseThree-v0"
    """the id of the task (`propfail/LoseOne-v0`, `LoseTwo-v0`, `LoseThree-v0`, `Quadrocopter-v0`)"""
    algo: str = "ppo"
    """the algorithm: `ppo`, `sac`, or `cmaes` (policy search over `propfail.spinup`'s law, three lost only)"""
    total_steps: int | None = None
    """total env steps (all envs together); default the file's `n_timesteps`"""
    num_envs: int | None = None
    """number of envs stepped in one native batch; default the file's `n_envs`"""
    seed: int = 0
    """seed of python `random`, numpy, torch and the envs (env i gets seed + i)"""
    out: str | None = None
    """the run folder; default `runs/{env}__{algo}__{seed}__{time}`"""
    hyperparams: str = str(common.DEFAULT_HYPERPARAMS)
    """YAML file of hyperparameters keyed by env id, then algorithm"""
    env_kwargs: str = "{}"
    """JSON object of env keyword arguments on top of the file's `env_kwargs` and of every
    curriculum stage's (a `reward` dict is merged key by key)"""
    params: str = "{}"
    """JSON object overriding hyperparameters of the file's entry (e.g. '{"n_steps": 256}')"""
    trained_agent: str | None = None
    """a run or policy folder to continue from (its model.zip and vecnormalize.pkl)"""
    device: str = "cpu"
    """torch device"""
    torch_threads: int = 1
    """torch.set_num_threads (1 suits the 2-core machine: the env batch uses the other core)"""
    env_threads: int = 1
    """rayon threads of the env batch (small batches gain nothing from more)"""
    checkpoint_steps: int = 500_000
    """save a checkpoint (model + VecNormalize) every this many env steps; 0 disables"""
    progress_bar: bool = True
    """show a progress bar (tqdm/rich)"""
    log_interval: int = 1
    """log every this many rollouts (PPO) / episodes (SAC)"""
    verbose: int = 1
    """SB3 verbosity"""
    ship: bool = False
    """copy the finished run into `policies/<EnvName>/`"""


def parse_args(argv: list[str] | None = None) -> Args:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    docs = _field_docs()
    for f in dataclasses.fields(Args):
        flag = "--" + f.name.replace("_", "-")
        default = f.default
        help_ = docs.get(f.name, "")
        if f.type in ("bool", bool):
            parser.add_argument(flag, default=default, action=argparse.BooleanOptionalAction, help=help_)
        else:
            typ = {"int | None": int, "int": int, "str": str, "str | None": str}[f.type if isinstance(f.type, str) else f.type.__name__]
            parser.add_argument(flag, type=typ, default=default, help=help_)
    ns = parser.parse_args(argv)
    args = Args(**vars(ns))
    if args.algo not in ("ppo", "sac", "cmaes"):  # (not `choices`: the dataclass default stays the source)
        parser.error(f"--algo: expected ppo, sac or cmaes, got {args.algo!r}")
    return args


def _field_docs() -> dict[str, str]:
    """The docstring under each field of `Args` (cleanrl's convention), for `--help`."""
    import ast
    import inspect

    tree = ast.parse(inspect.getsource(Args))
    body = tree.body[0].body  # type: ignore[attr-defined]
    docs = {}
    for a, b in zip(body, body[1:]):
        if isinstance(a, ast.AnnAssign) and isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant):
            docs[a.target.id] = b.value.value  # type: ignore[union-attr]
    return docs


def seed_everything(seed: int, torch_threads: int) -> None:
    """The one seeding block: python, numpy, torch (envs are seeded through the VecEnv)."""
    import numpy as np
    import torch

    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)
    torch.set_num_threads(torch_threads)


def make_env(args: Args, n_envs: int, env_kwargs: dict[str, Any], seed: int, monitor_file: Path, normalize: dict[str, Any],
             norm_from=None, residual: dict[str, Any] | None = None):
    """PropfailVecEnv [-> ResidualWrapper] -> TaskStats -> VecMonitor -> VecNormalize
    (statistics continued from `norm_from`, a VecNormalize, when given)."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from propfail.sb3 import PropfailVecEnv

    venv = PropfailVecEnv(args.env_id, num_envs=n_envs, seed=seed, num_threads=args.env_threads, **env_kwargs)
    if residual:
        venv = common.make_residual_wrapper()(venv, common.resolved_env_kwargs(args.env_id, env_kwargs),
                                              scale=residual.get("scale", 2.0), lqr_options=residual.get("lqr_options"),
                                              penalty=residual.get("penalty", 0.0), handover=residual.get("handover"))
    venv = common.make_task_stats_wrapper()(venv)
    venv = VecMonitor(venv, filename=str(monitor_file), info_keywords=())
    venv = VecNormalize(venv, **normalize)
    if norm_from is not None:
        venv.obs_rms = norm_from.obs_rms
        venv.ret_rms = norm_from.ret_rms
    return venv


def main(argv: list[str] | None = None) -> Path:
    args = parse_args(argv)
    if args.algo == "cmaes":
        return _train_cmaes(args, argv)
    import numpy as np
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.logger import configure

    algo_cls = {"ppo": PPO, "sac": SAC}[args.algo]
    hp = _hyperparams(args)
    cli_env_kwargs = json.loads(args.env_kwargs)
    hp["env_kwargs"] = common.merge_env_kwargs(hp.get("env_kwargs"), cli_env_kwargs)
    n_envs = int(args.num_envs or hp.get("n_envs", 16))
    total = int(float(args.total_steps or hp.get("n_timesteps", 1_000_000)))
    stages = common.curriculum_stages(hp, total, n_envs, cli_env_kwargs)
    normalize = {"norm_obs": True, "norm_reward": True, **(hp.get("normalize") or {})}
    normalize.setdefault("gamma", float(hp.get("gamma", 0.99)))

    run = _start_run(args, argv)
    config = {
        "env_id": args.env_id,
        "algo": args.algo,
        "seed": args.seed,
        "n_envs": n_envs,
        "total_steps": total,
        "hyperparams": {k: v for k, v in hp.items() if k not in ("env_kwargs", "curriculum", "residual")},
        "normalize": normalize,
        "env_kwargs": common.resolved_env_kwargs(args.env_id, hp["env_kwargs"]),
        "stages": [{"steps": s["steps"], "env_kwargs": s["env_kwargs"]} for s in stages],
        "residual": hp.get("residual"),
        "trained_agent": args.trained_agent,
    }
    if config["residual"]:
        # The correction only means something on top of the LQR it was trained with: keep
        # the LQR's resolved settings next to it.
        from propfail.policies import ResidualLqr

        res = config["residual"]
        config["residual"] = {**res, "lqr_options_at_training": ResidualLqr(config["env_kwargs"], **(res.get("lqr_options") or {})).lqr.options}
    common.write_yaml(run / "config.yml", config)

    seed_everything(args.seed, args.torch_threads)
    algo_kwargs = {k: v for k, v in hp.items() if k not in common.SCRIPT_KEYS}
    algo_kwargs["policy_kwargs"] = common.resolve_policy_kwargs(algo_kwargs.get("policy_kwargs"))
    for key in ("learning_rate", "buffer_size", "learning_starts", "batch_size", "n_steps"):
        if isinstance(algo_kwargs.get(key), str):
            algo_kwargs[key] = float(algo_kwargs[key]) if key == "learning_rate" else int(float(algo_kwargs[key]))

    logger = configure(str(run), ["stdout", "csv", "tensorboard"])
    norm_from = None
    if args.trained_agent:
        norm_from = _load_norm(Path(args.trained_agent))
    model = None
    ckpt = CheckpointCallback(
        save_freq=max(args.checkpoint_steps // n_envs, 1), save_path=str(run / "checkpoints"), name_prefix="model", save_vecnormalize=True
    ) if args.checkpoint_steps > 0 else None
    task_cb = common.make_task_stats_callback()
    t0 = time.time()
    learn_s = 0.0
    venv = None
    for k, stage in enumerate(stages):
        monitor = run / ("train" if len(stages) == 1 else f"stage{k}")
        venv = make_env(args, n_envs, stage["env_kwargs"], args.seed + 1000 * k, monitor, normalize, norm_from, hp.get("residual"))
        if model is None:
            if args.trained_agent:
                model = algo_cls.load(str(Path(args.trained_agent) / "model.zip"), env=venv, device=args.device, **{
                    k2: v for k2, v in algo_kwargs.items() if k2 not in ("policy_kwargs",)})
                model.set_random_seed(args.seed)
            else:
                model = algo_cls(hp.get("policy", "MlpPolicy"), venv, seed=args.seed, device=args.device, verbose=args.verbose, **algo_kwargs)
            model.set_logger(logger)
        else:
            model.set_env(venv)
        task_cb.stage = k
        callbacks = [task_cb] + ([ckpt] if ckpt else [])
        print(f"[train] stage {k + 1}/{len(stages)}: {stage['steps']} steps, env_kwargs={stage['env_kwargs']}", flush=True)
        ts = time.time()
        model.learn(stage["steps"], callback=CallbackList(callbacks), log_interval=args.log_interval,
                    progress_bar=args.progress_bar, reset_num_timesteps=(k == 0 and not args.trained_agent))
        learn_s += time.time() - ts
        norm_from = venv
    assert model is not None and venv is not None
    model.save(str(run / "model.zip"))
    venv.save(str(run / "vecnormalize.pkl"))
    wall = time.time() - t0
    summary = {
        "env_id": args.env_id,
        "algo": args.algo,
        "seed": args.seed,
        "n_envs": n_envs,
        "total_env_steps": int(sum(s["steps"] for s in stages)),
        "num_timesteps": int(model.num_timesteps),
        "wall_clock_s": round(wall, 1),
        "learn_s": round(learn_s, 1),
        "env_steps_per_s": round(sum(s["steps"] for s in stages) / max(learn_s, 1e-9), 1),
        "torch_threads": args.torch_threads,
        "machine_cpus": os.cpu_count(),
    }
    if task_cb.buf:
        alt = np.array([t["alt_loss"] for t in task_cb.buf])
        summary["last_episodes"] = {
            "n": len(alt),
            "alt_loss_mean": float(alt.mean()),
            "alt_loss_median": float(np.median(alt)),
            "survival_rate": float(np.mean([t["truncated"] for t in task_cb.buf])),
        }
    if model.ep_info_buffer:
        summary["last_episodes"] = {**summary.get("last_episodes", {}),
                                    "return_mean": float(np.mean([e["r"] for e in model.ep_info_buffer])),
                                    "length_mean": float(np.mean([e["l"] for e in model.ep_info_buffer]))}
    common.write_json(run / "summary.json", summary)
    print(f"[train] done in {wall:.0f} s ({summary['env_steps_per_s']:.0f} env steps/s): {run}", flush=True)
    if args.ship:
        print(f"[train] shipped to {common.ship(run)}", flush=True)
    return run


def _hyperparams(args: Args) -> dict[str, Any]:
    """The file's entry for the env id and algorithm, with `--params` on top."""
    hp = common.load_hyperparams(args.hyperparams, args.env_id, args.algo)
    hp.update(json.loads(args.params))
    return hp


def _start_run(args: Args, argv: list[str] | None) -> Path:
    """Creates the run folder (`--out`, or `runs/{env}__{algo}__{seed}__{time}`) with
    `command.txt` and `args.yml`."""
    run_name = f"{common.env_name(args.env_id)}__{args.algo}__{args.seed}__{int(time.time())}"
    run = Path(args.out) if args.out else common.REPO / "runs" / run_name
    run.mkdir(parents=True, exist_ok=True)
    (run / "command.txt").write_text(shlex.join([sys.executable, *(sys.argv if argv is None else [__file__, *argv])]) + "\n")
    common.write_yaml(run / "args.yml", dataclasses.asdict(args))
    return run


def _train_cmaes(args: Args, argv: list[str] | None) -> Path:
    """The policy search of `training/es.py`, with the same run folder conventions."""
    import es

    hp = _hyperparams(args)
    run = _start_run(args, argv)
    random.seed(args.seed)
    es.train(args, hp, run)
    if args.ship:
        print(f"[train] shipped to {common.ship(run)}", flush=True)
    return run


def _load_norm(folder: Path):
    """The VecNormalize statistics of a finished run (no env needed)."""
    import pickle

    with open(folder / "vecnormalize.pkl", "rb") as f:
        return pickle.load(f)


if __name__ == "__main__":
    main()
