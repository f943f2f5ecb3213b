"""Trains a Stable-Baselines3 agent (PPO, SAC or TD3) or searches the three-lost spin-up law (CMA-ES)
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
import ast
import dataclasses
import importlib
import inspect
import json
import random
import shlex
import sys
import textwrap
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym

from .. import _arguments as arguments
from . import imitation, search
from .hyperparams import (DEFAULT_HYPERPARAMS, SCRIPT_KEYS, algorithms, curriculum_stages, load_hyperparams, merge_env_kwargs,
                          read_table, rollout_steps)
from .runs import RUNS_ROOT, env_name, ship, write_yaml
from ..policies.sb3_model import CONTRIB_ALGOS, SB3_ALGOS, algorithm_classes

__all__ = ["Args", "ALGOS", "SEED_LIMIT", "parse_args", "check_args", "main", "start_run", "run_folder"]

#: The algorithms (which env ids take which: the hyperparameter file's entries).
ALGOS = (*SB3_ALGOS, "cmaes", "dagger")
#: Train seeds are in [0, 2**31): numpy's global seed (SB3's algorithms) and CMA-ES's take < 2**32, and
#: the envs, the stages and the regimes add their offsets to it.
SEED_LIMIT = 2**31
#: What a `--trained-agent` folder must hold, by algorithm.
TRAINED_AGENT_FILES = {**{a: ("model.zip",) for a in SB3_ALGOS}, "dagger": ("model.zip",), "cmaes": ("policy.json",)}


@dataclass
class Args:
    env_id: str = "propfail/LoseThree-v0"
    """the id of the task"""
    algo: str = "ppo"
    """the algorithm: `ppo`, `sac`, `td3`, `recurrentppo` (sb3-contrib's), `cmaes` (policy search over `propfail.policies.spinup.law`'s law, three lost only), or
    `dagger` (imitation of the `RecoveryController` by a network, `propfail.training.imitation`); an id takes those
    the hyperparameter file has an entry for"""
    total_steps: int | None = None
    """total env steps (all envs together), >= 1; default the file's `n_timesteps`. PPO and SAC run every curriculum
    stage in whole rollouts (PPO: n_steps x num_envs), at least one, and say so when that is more than asked; cmaes turns
    it into generations (at least one); dagger takes none (its `rounds` set the budget)"""
    num_envs: int | None = None
    """number of envs stepped in one native batch, 1 to 1,048,576; default the file's `n_envs` (cmaes: none, its
    popsize x episodes)"""
    seed: int = 0
    """seed of python `random`, numpy, torch and the envs (env i gets seed + i), in [0, 2**31)"""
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
    """torch device: cpu, cuda, cuda:N, mps or auto"""
    torch_threads: int = 1
    """torch.set_num_threads, >= 1 (1 suits the 2-core machine: the env batch uses the other core)"""
    env_threads: int = 1
    """rayon threads of the env batch, 1 to 1024 (small batches gain nothing from more)"""
    checkpoint_steps: int = 500_000
    """save a checkpoint (model + VecNormalize) every this many env steps; 0 disables"""
    progress_bar: bool = True
    """show a progress bar (tqdm/rich)"""
    log_interval: int = 1
    """log every this many rollouts (PPO) / episodes (SAC), >= 1"""
    verbose: int = 1
    """SB3 verbosity, 0 to 2"""
    ship: bool = False
    """copy the finished run into `propfail/policies/shipped/<EnvName>/` (or `$PROPFAIL_POLICIES/<EnvName>/`)"""


def env_ids() -> list[str]:
    """The registered propfail env ids (what `--env-id` takes)."""
    return [k for k in gym.registry if k.startswith("propfail/")]


def _help_notes() -> tuple[str, str]:
    """From the package's file: the algorithms each id takes, and the smallest budget (one
    rollout per curriculum stage, at the file's n_envs) of the ids with their own SB3 entry."""
    try:
        table = read_table(DEFAULT_HYPERPARAMS)
    except (OSError, ValueError):  # pragma: no cover - the package's own file
        return "see hyperparams.yml", "see hyperparams.yml"
    algos, budgets = [], []
    for env_id in env_ids():
        algos.append(f"{env_name(env_id)}: {', '.join(algorithms(table, env_id))}")
        for algo in SB3_ALGOS:
            if algo in (table.get(env_id) or {}):
                hp = load_hyperparams(DEFAULT_HYPERPARAMS, env_id, algo, table)
                stages = len(hp.get("curriculum") or [None])
                budgets.append(f"{env_name(env_id)} {algo} {stages * rollout_steps(hp, int(hp.get('n_envs', 16))):,}")
    for algo in SB3_ALGOS:
        if algo in (table.get("default") or {}):
            hp = load_hyperparams(DEFAULT_HYPERPARAMS, "default", algo, table)
            budgets.append(f"other ids {algo} {rollout_steps(hp, int(hp.get('n_envs', 16))):,}")
    return "; ".join(algos), "; ".join(budgets)


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Wraps at spaces only: an env id (`MidFlightOne-Field-v0`) stays on one line."""

    def _split_lines(self, text: str, width: int) -> list[str]:
        return textwrap.wrap(" ".join(text.split()), width, break_on_hyphens=False, break_long_words=False)


def build_parser(prog: str | None = None, exit_on_error: bool = True) -> argparse.ArgumentParser:
    parser = arguments.OneLineParser(prog=prog, exit_on_error=exit_on_error, description=__doc__.split("\n\n")[0].replace("\n", " "),
                                     formatter_class=_HelpFormatter,
                                     epilog="Exit status: 0 done, 2 a bad argument (checked before anything is written), "
                                            "1 a failed run (its run folder is not left behind).")
    docs = _field_docs()
    algos, budgets = _help_notes()
    docs["env_id"] += f": {', '.join(env_ids())}"
    docs["algo"] += f" (the package's file: {algos})"
    docs["total_steps"] += f". The smallest budgets with the package's file: {budgets}"
    for f in dataclasses.fields(Args):
        flag = "--" + f.name.replace("_", "-")
        default = f.default
        help_ = docs.get(f.name, "").replace("%", "%%")
        if f.type in ("bool", bool):
            parser.add_argument(flag, default=default, action=argparse.BooleanOptionalAction, help=help_)
        else:
            typ = {"int | None": int, "int": int, "str": str, "str | None": str}[f.type if isinstance(f.type, str) else f.type.__name__]
            parser.add_argument(flag, type=typ, default=default, help=help_)
    return parser


def parse_args(argv: list[str] | None = None, prog: str | None = None, exit_on_error: bool = True) -> Args:
    """The arguments, checked (`check_args`): a bad one exits 2 with one line naming the flag
    (with `exit_on_error=False`, a ValueError with that line)."""
    return _parse(build_parser(prog, exit_on_error), argv)


def _parse(parser: argparse.ArgumentParser, argv: list[str] | None) -> Args:
    args = Args(**vars(parser.parse_args(argv)))
    try:
        check_args(args)
    except ValueError as e:
        parser.error(str(e))
    return args


def _blame(args: Args, params: dict[str, Any]) -> str:
    """The flag to name for an env config the merged kwargs make invalid."""
    if arguments.json_object("--env-kwargs", args.env_kwargs):
        return "--env-kwargs"
    if {"env_kwargs", "curriculum", "regimes"} & set(params):
        return "--params"
    return "--hyperparams" if args.hyperparams else "--env-id"


def check_args(args: Args) -> dict[str, Any]:
    """Every flag against what it takes (a ValueError starting with the flag's name), and the
    env config of every stage built once; returns the hyperparameters (`hyperparams`). Writes
    nothing and imports no extra."""
    arguments.choice("--env-id", args.env_id, env_ids(), "env id")
    arguments.choice("--algo", args.algo, ALGOS)
    arguments.seed("--seed", args.seed, limit=SEED_LIMIT)
    if args.total_steps is not None:
        arguments.integer("--total-steps", args.total_steps, 1)
    if args.num_envs is not None:
        arguments.integer("--num-envs", args.num_envs, 1, arguments.MAX_NUM_ENVS)
    arguments.integer("--torch-threads", args.torch_threads, 1)
    arguments.integer("--env-threads", args.env_threads, 1, 1024)
    arguments.integer("--checkpoint-steps", args.checkpoint_steps, 0)
    arguments.integer("--log-interval", args.log_interval, 1)
    arguments.integer("--verbose", args.verbose, 0, 2)
    arguments.device("--device", args.device)
    cli_kwargs = arguments.json_object("--env-kwargs", args.env_kwargs)
    params = arguments.json_object("--params", args.params)
    path = arguments.existing_file("--hyperparams", args.hyperparams) if args.hyperparams else DEFAULT_HYPERPARAMS
    try:
        table = read_table(path)
    except (OSError, ValueError) as e:
        raise ValueError(f"--hyperparams: {arguments.one_line(e)}") from None
    allowed = algorithms(table, args.env_id)
    if args.algo not in allowed:
        takes = f"it takes: {', '.join(allowed)}" if allowed else "the file has no entry for it (nor a default one)"
        raise ValueError(f"--algo: {path.name} has no {args.algo} entry for {args.env_id}; {takes}")
    try:
        hp = {**load_hyperparams(path, args.env_id, args.algo, table), **params}
    except ValueError as e:
        raise ValueError(f"--hyperparams: {arguments.one_line(e)}") from None
    spec = gym.spec(args.env_id).kwargs
    blame = _blame(args, params)
    if args.algo == "cmaes":
        if args.num_envs is not None:
            raise ValueError("--num-envs: cmaes flies popsize x episodes envs per generation; set them with --params")
        try:
            regimes = search._regimes(hp)
        except (TypeError, ValueError) as e:
            raise ValueError(f"--params: {arguments.one_line(e)}") from None
        if args.total_steps is not None and len(regimes) > 1:
            raise ValueError(f"--total-steps: {args.env_id} cmaes searches {len(regimes)} regimes; set each one's generations "
                             "with --params instead")
        base = merge_env_kwargs(hp.get("env_kwargs"), cli_kwargs)
        for r in regimes:
            arguments.env_kwargs(blame, spec, merge_env_kwargs(base, r["env_kwargs"]), where=f"regime {r['name']}")
    elif args.algo == "dagger":
        if args.total_steps is not None:
            raise ValueError("--total-steps: dagger takes no step budget (its rounds set it: --params '{\"rounds\": N}')")
        known = set(imitation.DaggerConfig.__dataclass_fields__) - {"env_id", "seed"}
        unknown = sorted(set(hp) - known)
        if unknown:
            raise ValueError(f"--params: unknown dagger hyperparameters {unknown}; known: {', '.join(sorted(known))}")
        arguments.env_kwargs(blame, spec, {**(hp.get("env_kwargs") or {}), **cli_kwargs})
    else:
        n_envs = int(args.num_envs or hp.get("n_envs", 16))
        total = int(float(args.total_steps or hp.get("n_timesteps", 1_000_000)))
        try:
            stages = curriculum_stages(hp, total, n_envs, cli_kwargs)
        except (TypeError, ValueError, AttributeError) as e:
            raise ValueError(f"--params: {arguments.one_line(e)}") from None
        for k, stage in enumerate(stages):
            arguments.env_kwargs(blame, spec, merge_env_kwargs(hp.get("env_kwargs"), cli_kwargs), stage["env_kwargs"],
                                 where=f"stage {k + 1}" if len(stages) > 1 else "")
    if args.trained_agent is not None:
        arguments.existing_folder("--trained-agent", args.trained_agent, TRAINED_AGENT_FILES[args.algo])
    if args.out is not None:
        arguments.output_path("--out", args.out, folder=True)
    return hp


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


def run_folder(args: Args) -> Path:
    """Where the run goes: `--out`, or `runs/{env}__{algo}__{seed}__{time}`."""
    run_name = f"{env_name(args.env_id)}__{args.algo}__{args.seed}__{int(time.time())}"
    return Path(args.out) if args.out else RUNS_ROOT / run_name


def start_run(args: Args, argv: list[str] | None, run: Path | None = None) -> Path:
    """Creates the run folder (`run`, default `run_folder(args)`) with `command.txt` (the command
    line; `python -m propfail.training.cli ...` for a call from Python) and `args.yml`."""
    run = run_folder(args) if run is None else run
    run.mkdir(parents=True, exist_ok=True)
    command = list(sys.argv) if argv is None else ["-m", __name__, *argv]
    script = Path(command[0])
    if script.is_absolute() and script.is_relative_to(Path.cwd()):
        command[0] = str(script.relative_to(Path.cwd()))  # as run from the checkout: no machine's path
    (run / "command.txt").write_text(shlex.join(["python", *command]) + "\n")  # no machine path
    write_yaml(run / "args.yml", dataclasses.asdict(args))
    return run


#: What each algorithm imports (the train extra), checked before a run starts.
_EXTRAS = {**{a: ("torch", "stable_baselines3") + (("sb3_contrib",) if a in CONTRIB_ALGOS else ()) for a in SB3_ALGOS},
           "dagger": ("torch", "stable_baselines3"), "cmaes": ("cma",)}


def _needs_extra(algo: str) -> None:
    """An ImportError saying which extra to install where a module `algo` needs is missing."""
    for name in _EXTRAS[algo]:
        try:
            importlib.import_module(name)
        except ImportError as e:
            raise ImportError(f"--algo {algo} needs {name}, which is not installed ({arguments.one_line(e)}): "
                              f"pip install \"propfail[train]\"") from None


def _check_params(args: Args, hp: dict[str, Any]) -> None:
    """SB3's algorithms: every hyperparameter the algorithm is given is one of its arguments (SB3 loaded)."""
    if args.algo not in SB3_ALGOS:
        return
    cls = algorithm_classes()[args.algo]
    known = set(inspect.signature(cls).parameters) - {"self", "env", "policy", "seed", "device", "verbose", "_init_setup_model"}
    unknown = sorted(set(hp) - set(SCRIPT_KEYS) - known)
    if unknown:
        raise ValueError(f"--params: unknown {args.algo} hyperparameters {unknown}; known: {', '.join(sorted(known | set(SCRIPT_KEYS)))}")


def main(argv: list[str] | None = None, prog: str | None = None) -> Path:
    """Parses `argv` (default the command line), trains, and returns the run folder. A bad
    argument exits 2 (one line) before anything is written; the run is written into a
    temporary folder beside the run folder and moved there once it is done (a failed run leaves
    nothing behind)."""
    parser = build_parser(prog)
    args = _parse(parser, argv)
    hp = hyperparams(args)
    _needs_extra(args.algo)
    try:
        _check_params(args, hp)
    except ValueError as e:
        parser.error(str(e))
    if args.algo in SB3_ALGOS:
        n_envs = int(args.num_envs or hp.get("n_envs", 16))
        total = int(float(args.total_steps or hp.get("n_timesteps", 1_000_000)))
        stages = curriculum_stages(hp, total, n_envs, json.loads(args.env_kwargs))
        actual = sum(s["steps"] for s in stages)
        if actual > total:
            print(f"[train] {actual:,} env steps will run, not {total:,}: {len(stages)} curriculum stage(s) of whole "
                  f"{rollout_steps(hp, n_envs):,}-step rollouts ({args.algo}, {n_envs} envs)", flush=True)
    target = run_folder(args)
    with arguments.staged_folder(target) as stage:
        if args.algo == "cmaes":
            run = start_run(args, argv, stage)
            random.seed(args.seed)
            search.train(args, hp, run)
        elif args.algo == "dagger":
            run = start_run(args, argv, stage)
            imitation.train(args, hp, run)
        else:
            from . import rl

            rl.train(args, hp, lambda: start_run(args, argv, stage))
    print(f"[train] run folder: {target.resolve()}", flush=True)  # (the lines above name the folder it was written in)
    if args.ship:
        print(f"[train] shipped to {ship(target)}", flush=True)
    return target


if __name__ == "__main__":
    sys.exit(arguments.guarded(lambda: bool(main()) and 0, "python -m propfail.training.cli"))
