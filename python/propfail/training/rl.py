"""Training with Stable-Baselines3 (PPO, SAC, TD3, sb3-contrib's RecurrentPPO; imports SB3 and torch): the env stack, the
curriculum stages, checkpoints, and the run folder's config and summary."""

from __future__ import annotations

import json
import os
import random
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Callable

import numpy as np
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

from ..policies import ResidualLqr
from ..policies.sb3_model import algorithm_classes
from ..policies.learned import NORM_FILE, NORM_PICKLE, norm_stats, read_norm_stats, save_norm_stats
from ..sb3 import PropfailVecEnv
from .hyperparams import SCRIPT_KEYS, curriculum_stages, merge_env_kwargs, resolve_policy_kwargs, resolved_env_kwargs
from .export_network import export_network
from ..policies.network import NETWORK_FILE
from .runs import write_json, write_yaml
from .wrappers import ResidualWrapper, TaskStats, TaskStatsCallback
import pickle

__all__ = ["seed_everything", "make_env", "train"]


def seed_everything(seed: int, torch_threads: int) -> None:
    """The one seeding block: python, numpy, torch (envs are seeded through the VecEnv)."""
    import torch

    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)
    torch.set_num_threads(torch_threads)


def make_env(args: Any, n_envs: int, env_kwargs: dict[str, Any], seed: int, monitor_file: Path, normalize: dict[str, Any],
             norm_from=None, residual: dict[str, Any] | None = None):
    """PropfailVecEnv [-> ResidualWrapper] -> TaskStats -> VecMonitor -> VecNormalize
    (statistics continued from `norm_from`, a VecNormalize, when given)."""

    venv = PropfailVecEnv(args.env_id, num_envs=n_envs, seed=seed, num_threads=args.env_threads, **env_kwargs)
    if residual:
        venv = ResidualWrapper(venv, resolved_env_kwargs(args.env_id, env_kwargs), scale=residual.get("scale", 2.0),
                               lqr_options=residual.get("lqr_options"), penalty=residual.get("penalty", 0.0),
                               handover=residual.get("handover"))
    venv = TaskStats(venv)
    venv = VecMonitor(venv, filename=str(monitor_file), info_keywords=())
    venv = VecNormalize(venv, **normalize)
    if norm_from is not None:
        venv.obs_rms = norm_from.obs_rms
        venv.ret_rms = norm_from.ret_rms
    return venv


def train(args: Any, hp: dict[str, Any], new_run: Callable[[], Path]) -> Path:
    """Trains `args.algo` (one of `SB3_ALGOS`) with the hyperparameters `hp` (`cli.hyperparams`) in the
    run folder `new_run()` makes once the settings are resolved; returns the folder."""

    algo_cls = algorithm_classes()[args.algo]
    hp = dict(hp)
    cli_env_kwargs = json.loads(args.env_kwargs)
    hp["env_kwargs"] = merge_env_kwargs(hp.get("env_kwargs"), cli_env_kwargs)
    n_envs = int(args.num_envs or hp.get("n_envs", 16))
    total = int(float(args.total_steps or hp.get("n_timesteps", 1_000_000)))
    stages = curriculum_stages(hp, total, n_envs, cli_env_kwargs)
    normalize = {"norm_obs": True, "norm_reward": True, **(hp.get("normalize") or {})}
    normalize.setdefault("gamma", float(hp.get("gamma", 0.99)))

    run = new_run()
    config = {
        "env_id": args.env_id,
        "algo": args.algo,
        "seed": args.seed,
        "n_envs": n_envs,
        "total_steps": total,
        "hyperparams": {k: v for k, v in hp.items() if k not in ("env_kwargs", "curriculum", "residual")},
        "normalize": normalize,
        "env_kwargs": resolved_env_kwargs(args.env_id, hp["env_kwargs"]),
        "stages": [{"steps": s["steps"], "env_kwargs": s["env_kwargs"]} for s in stages],
        "residual": hp.get("residual"),
        "trained_agent": args.trained_agent,
    }
    if config["residual"]:
        # The correction only means something on top of the LQR it was trained with: keep
        # the LQR's resolved settings next to it.
        res = config["residual"]
        config["residual"] = {**res, "lqr_options_at_training": ResidualLqr(config["env_kwargs"], **(res.get("lqr_options") or {})).lqr.options}
    write_yaml(run / "config.yml", config)

    seed_everything(args.seed, args.torch_threads)
    algo_kwargs = {k: v for k, v in hp.items() if k not in SCRIPT_KEYS}
    algo_kwargs["policy_kwargs"] = resolve_policy_kwargs(algo_kwargs.get("policy_kwargs"))
    for key in ("learning_rate", "buffer_size", "learning_starts", "batch_size", "n_steps"):
        if isinstance(algo_kwargs.get(key), str):
            algo_kwargs[key] = float(algo_kwargs[key]) if key == "learning_rate" else int(float(algo_kwargs[key]))
    noise = _action_noise(hp)
    if noise is not None:
        algo_kwargs["action_noise"] = noise

    logger = configure(str(run), ["stdout", "csv", "tensorboard"])
    norm_from = None
    if args.trained_agent:
        norm_from = _load_norm(Path(args.trained_agent))
    model = None
    ckpt = CheckpointCallback(
        save_freq=max(args.checkpoint_steps // n_envs, 1), save_path=str(run / "checkpoints"), name_prefix="model", save_vecnormalize=True
    ) if args.checkpoint_steps > 0 else None
    task_cb = TaskStatsCallback()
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
    _export_network(run, model)
    venv.save(str(run / NORM_PICKLE))  # (SB3's own, to continue from with SB3 alone)
    save_norm_stats(run / NORM_FILE, norm_stats(venv))  # what load_policy and ship read: no pickle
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
    write_json(run / "summary.json", summary)
    print(f"[train] done in {wall:.0f} s ({summary['env_steps_per_s']:.0f} env steps/s)", flush=True)  # (the command prints the run folder once it is in place)
    return run


def _action_noise(hp: dict[str, Any]) -> NormalActionNoise | None:
    """rl-baselines3-zoo's exploration noise of an off-policy algorithm (`noise_type: normal`,
    `noise_std`: the standard deviation on every action, in [-1, 1] units); None without one."""
    kind = hp.get("noise_type")
    if kind is None:
        return None
    if kind != "normal":
        raise ValueError(f"noise_type: only 'normal' is known, got {kind!r}")
    std = float(hp.get("noise_std", 0.1))
    if not (np.isfinite(std) and std >= 0.0):
        raise ValueError(f"noise_std: must be finite and >= 0, got {hp.get('noise_std')!r}")
    return NormalActionNoise(mean=np.zeros(4), sigma=std * np.ones(4))


def _load_norm(folder: Path):
    """The VecNormalize statistics of a finished run or policy folder (no env needed): its
    vecnormalize.npz, else the vecnormalize.pkl of a run written before the .npz (unpickled: the
    folder is the one `--trained-agent` names)."""
    if not (folder / NORM_FILE).is_file():
        with open(folder / NORM_PICKLE, "rb") as f:
            return pickle.load(f)
    stats = read_norm_stats(folder / NORM_FILE)

    def rms(prefix: str) -> RunningMeanStd:
        r = RunningMeanStd(shape=stats[f"{prefix}_mean"].shape)
        r.mean, r.var, r.count = stats[f"{prefix}_mean"].copy(), stats[f"{prefix}_var"].copy(), float(stats[f"{prefix}_count"])
        return r

    return SimpleNamespace(obs_rms=rms("obs"), ret_rms=rms("ret"))


def _export_network(run: Path, model: Any) -> None:
    """`network.npz` beside `model.zip` where the policy is a feed-forward MLP (what
    `load_policy` flies without torch); another policy flies through SB3."""
    try:
        export_network(run, model)
    except ValueError as e:
        print(f"[train] no {NETWORK_FILE}: {e}", flush=True)
