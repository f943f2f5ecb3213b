"""Trains a Stable-Baselines3 agent (PPO or SAC) or searches the three-lost spin-up law (CMA-ES)
on a propfail task: the arguments and dispatch of `training/train.py`.

    python training/train.py --env-id propfail/LoseThree-v0 --algo ppo --seed 0
    python -m propfail.training.cli ...       (the same)

One experiment per invocation (cleanrl style); hyperparameters are data in the package's
`hyperparams.yml` (`propfail.training.hyperparams`), keyed by env id and algorithm
(rl-baselines3-zoo style). Every run folder (`runs/{env}__{algo}__{seed}__{time}` by default)
holds what is needed to reproduce and use it: `command.txt`, `args.yml`, `config.yml` (resolved
hyperparameters, env kwargs and curriculum), the policy (`model.zip` and `vecnormalize.pkl`, or
`policy.json`), the logs and `summary.json`. `--ship` copies the finished run into
`propfail.policies.policy_dir(env_id)` (the package's `policies/shipped/<EnvName>/`, or
`$PROPFAIL_POLICIES/<EnvName>/`), where `propfail.load_policy(env_id)` finds it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import random
import shlex
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .hyperparams import DEFAULT_HYPERPARAMS, load_hyperparams
from .runs import RUNS_ROOT, env_name, ship, write_yaml
import ast
import inspect
from . import imitation, search

__all__ = ["Args", "parse_args", "main", "start_run"]


@dataclass
class Args:
    env_id: str = "propfail/LoseThree-v0"
    """the id of the task (`propfail/LoseOne-v0`, `LoseTwo-v0`, `LoseThree-v0`, `Quadrocopter-v0`)"""
    algo: str = "ppo"
    """the algorithm: `ppo`, `sac`, `cmaes` (policy search over `propfail.policies.spinup.law`'s law, three lost only), or
    `dagger` (imitation of the `RecoveryController` by a network, `propfail.training.imitation`)"""
    total_steps: int | None = None
    """total env steps (all envs together); default the file's `n_timesteps`"""
    num_envs: int | None = None
    """number of envs stepped in one native batch; default the file's `n_envs`"""
    seed: int = 0
    """seed of python `random`, numpy, torch and the envs (env i gets seed + i)"""
    out: str | None = None
    """the run folder; default `runs/{env}__{algo}__{seed}__{time}`"""
    hyperparams: str | None = None
    """YAML file of hyperparameters keyed by env id, then algorithm; default the package's
    `propfail/training/hyperparams.yml` (recorded as null, so run records hold no machine path)"""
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
    """copy the finished run into `propfail/policies/shipped/<EnvName>/` (or `$PROPFAIL_POLICIES/<EnvName>/`)"""


def parse_args(argv: list[str] | None = None, prog: str | None = None) -> Args:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter)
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
    if args.algo not in ("ppo", "sac", "cmaes", "dagger"):  # (not `choices`: the dataclass default stays the source)
        parser.error(f"--algo: expected ppo, sac, cmaes or dagger, got {args.algo!r}")
    for name in ("env_kwargs", "params"):
        try:
            value = json.loads(getattr(args, name))
        except json.JSONDecodeError as e:
            parser.error(f"--{name.replace('_', '-')}: not JSON ({e})")
        if not isinstance(value, dict):
            parser.error(f"--{name.replace('_', '-')}: expected a JSON object")
    return args


def _field_docs() -> dict[str, str]:
    """The docstring under each field of `Args` (cleanrl's convention), for `--help`."""
    tree = ast.parse(inspect.getsource(Args))
    body = tree.body[0].body  # type: ignore[attr-defined]
    docs = {}
    for a, b in zip(body, body[1:]):
        if isinstance(a, ast.AnnAssign) and isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant):
            docs[a.target.id] = b.value.value  # type: ignore[union-attr]
    return docs


def hyperparams(args: Args) -> dict[str, Any]:
    """The file's entry for the env id and algorithm, with `--params` on top."""
    hp = load_hyperparams(args.hyperparams or DEFAULT_HYPERPARAMS, args.env_id, args.algo)
    hp.update(json.loads(args.params))
    return hp


def start_run(args: Args, argv: list[str] | None) -> Path:
    """Creates the run folder (`--out`, or `runs/{env}__{algo}__{seed}__{time}`) with
    `command.txt` (the command line; `python -m propfail.training.cli ...` for a call from
    Python) and `args.yml`."""
    run_name = f"{env_name(args.env_id)}__{args.algo}__{args.seed}__{int(time.time())}"
    run = Path(args.out) if args.out else RUNS_ROOT / run_name
    run.mkdir(parents=True, exist_ok=True)
    command = list(sys.argv) if argv is None else ["-m", __name__, *argv]
    script = Path(command[0])
    if script.is_absolute() and script.is_relative_to(Path.cwd()):
        command[0] = str(script.relative_to(Path.cwd()))  # as run from the checkout: no machine's path
    (run / "command.txt").write_text(shlex.join(["python", *command]) + "\n")  # no machine path
    write_yaml(run / "args.yml", dataclasses.asdict(args))
    return run


def main(argv: list[str] | None = None, prog: str | None = None) -> Path:
    """Parses `argv` (default the command line), trains, and returns the run folder."""
    args = parse_args(argv, prog)
    hp = hyperparams(args)
    if args.algo == "cmaes":
        run = start_run(args, argv)
        random.seed(args.seed)
        search.train(args, hp, run)
    elif args.algo == "dagger":
        run = start_run(args, argv)
        imitation.train(args, hp, run)
    else:
        from . import rl

        run = rl.train(args, hp, lambda: start_run(args, argv))
    if args.ship:
        print(f"[train] shipped to {ship(run)}", flush=True)
    return run


if __name__ == "__main__":
    main()
