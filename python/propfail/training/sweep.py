"""Seeds x hyperparameters as Ray Tune trials (`training/sweep.py`, `propfail sweep`; needs the
`sweep` extra: `pip install "propfail[sweep]"`, or `pip install -e ".[sweep]"` in a clone).

    python training/sweep.py --env-id propfail/LoseOne-v0 --algo ppo --seeds 0 1 2 \\
        --grid '{"learning_rate": [3e-4, 1e-4]}' --out sweeps/lr --total-steps 2000000

Every trial is one `training/train.py` run (`propfail.training.cli.main`, the same code): seed s
and grid point p give the run folder `<out>/<trial>/` that `train.py --seed s --params p` (on
top of the sweep's own `--params`) would write, the same files and numbers but the wall-clock
ones. Options the sweep does not know are passed to every trial as train.py options
(`--total-steps`, `--env-kwargs`, `--params`, `--num-envs`, ...); a grid key that starts with
`--` is such an option too (`{"--total-steps": [1e6, 2e6]}`), the others are hyperparameters. At the end the trials'
`summary.json` are collected into `<out>/summary.csv` and `<out>/summary.md`, best first by the
run's headline metric (`headline`). Ray Tune's own records go to `<out>/ray/`.

Every argument, the trials' train.py options included, is checked before anything is written
(a bad one: one line, exit status 2); a trial that fails is a row with its error in the table
and the sweep's exit status is 1.

Ray: a local instance with `--cpus` CPUs (default all) by default; `--address auto` or
`--address ray://HOST:10001` joins an existing cluster. On a cluster every node needs propfail
installed, and `--out` must be storage that all nodes and this one see (a shared file system):
run folders are written where the trial runs.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import math
import os
import re
import shlex
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence
import yaml
from .. import _arguments as arguments
from . import cli as train_cli
from .runs import write_yaml

__all__ = ["Trial", "plan", "headline", "run_sweep", "write_summary", "main"]

#: Train.py options a sweep sets itself, per trial.
_OWN_TRAIN_OPTIONS = ("--seed", "--out", "--ship")


def _ray():
    try:
        import ray
        from ray import tune
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("a sweep needs Ray Tune, which is not installed: pip install \"propfail[sweep]\" "
                          "(or pip install \"ray[tune]>=2.9\")") from e
    return ray, tune


@dataclass(frozen=True)
class Trial:
    """One run: a seed and a grid point (hyperparameters on top of the sweep's `--params`)."""

    name: str
    seed: int
    point: dict[str, Any]
    #: `propfail.training.cli.main`'s arguments (the train.py command line of this run)
    argv: list[str] = field(default_factory=list)


def load_grid(grid: str | None) -> dict[str, list[Any]]:
    """`--grid`: a JSON object, or a YAML/JSON file, of hyperparameter -> list of values (a
    single value counts as a list of one)."""
    if not grid:
        return {}
    path = Path(grid)
    if not grid.lstrip().startswith("{") and path.is_file():
            data = yaml.safe_load(path.read_text())
    else:
        try:
            data = json.loads(grid)
        except json.JSONDecodeError as e:
            raise ValueError(f"--grid: neither a file nor JSON ({e})") from None
    if not isinstance(data, dict):
        raise ValueError("--grid: expected an object of hyperparameter -> list of values")
    out = {str(k): list(v) if isinstance(v, (list, tuple)) else [v] for k, v in data.items()}
    empty = [k for k, v in out.items() if not v]
    if empty:
        raise ValueError(f"--grid: {', '.join(empty)}: no values (a sweep of no trials)")
    return out


def _slug(value: Any) -> str:
    text = _option_value(value) if not isinstance(value, (list, dict)) else json.dumps(value, separators=(",", ":"))
    return re.sub(r"[^A-Za-z0-9.+-]+", "-", text).strip("-")[:40] or "x"


def plan(env_id: str, algo: str, seeds: Sequence[int], grid: dict[str, list[Any]], out: str | Path,
         train_argv: Sequence[str] = ()) -> list[Trial]:
    """The trials (grid points x seeds, seeds innermost), named `seed{s}` or `{k}={v}__..__seed{s}`,
    each with its train.py arguments: `train_argv` (train.py options, not --seed/--out/--ship)
    with the grid point merged on top of its `--params` (a grid key that starts with `--` is a
    train.py option instead, e.g. `{"--total-steps": [1e5, 2e5]}`)."""
    for k in grid:
        if k.split("=")[0] in _OWN_TRAIN_OPTIONS:
            raise ValueError(f"--grid: {k}: a sweep sets it per trial (use --seeds and --out)")
    train_argv = list(train_argv)
    for opt in train_argv:
        if opt.split("=")[0] in _OWN_TRAIN_OPTIONS or opt.split("=")[0] in ("--no-ship",):
            raise ValueError(f"{opt}: a sweep sets it per trial (use --seeds and --out)")
    try:  # (errors now, not in every trial)
        base = train_cli.parse_args(["--env-id", env_id, "--algo", algo, *train_argv], exit_on_error=False)
    except ValueError as e:
        raise ValueError(str(e)) from None
    base_params = json.loads(base.params)
    train_argv = _without_params(train_argv)  # (each trial's --params is the sweep's with its point on top)
    out = Path(out).resolve()
    keys = list(grid)
    trials: list[Trial] = []
    for values in itertools.product(*(grid[k] for k in keys)) if keys else [()]:
        point = dict(zip(keys, values))
        for seed in seeds:
            name = "__".join([*(f"{k.lstrip('-')}={_slug(v)}" for k, v in point.items()), f"seed{seed}"])
            if any(t.name == name for t in trials):
                name = f"{name}__{len(trials)}"
            params = {**base_params, **{k: v for k, v in point.items() if not k.startswith("--")}}
            options = [str(a) for k, v in point.items() if k.startswith("--")
                       for a in (k, _option_value(v))]
            argv = ["--env-id", env_id, "--algo", algo, "--no-progress-bar", *train_argv, *options,
                    "--params", json.dumps(params), "--seed", str(seed), "--out", str(out / name)]
            if options:
                try:  # (a grid option's error now)
                    train_cli.parse_args(argv, exit_on_error=False)
                except ValueError as e:
                    raise ValueError(f"--grid: trial {name}: {e}") from None
            trials.append(Trial(name, int(seed), point, argv))
    return trials


def _option_value(v: Any) -> str:
    if isinstance(v, str):
        return v
    if isinstance(v, float) and v.is_integer():
        return str(int(v))  # (1e5 from JSON/YAML: train.py's integer options)
    return json.dumps(v)


def _without_params(argv: list[str]) -> list[str]:
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
        elif a == "--params":
            skip = True
        elif not a.startswith("--params="):
            out.append(a)
    return out


def _flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            flat.update(_flatten(v, key + "."))
        else:
            flat[key] = v
    return flat


def headline(summary: dict[str, Any]) -> tuple[str, float]:
    """The run's headline metric (higher is better) from its summary.json: the validation
    success rate (mean over the search's regimes, `validation.*.success_rate`), else the
    training's last episodes (`last_episodes.survival_rate`, then `return_mean`)."""
    val = summary.get("validation")
    if isinstance(val, dict):
        if isinstance(val.get("success_rate"), (int, float)):
            return "validation.success_rate", float(val["success_rate"])
        rates = [v["success_rate"] for v in val.values() if isinstance(v, dict) and isinstance(v.get("success_rate"), (int, float))]
        if rates:
            return "validation.success_rate", float(sum(rates) / len(rates))
    last = summary.get("last_episodes") or {}
    for key in ("survival_rate", "return_mean"):
        if isinstance(last.get(key), (int, float)):
            return f"last_episodes.{key}", float(last[key])
    return "none", math.nan


def _trial_name(trial: Any) -> str:
    return str(trial.config["trial"]["name"])


def _trainable(config: dict[str, Any]) -> None:
    """A Ray Tune trial: one train.py run, then its summary as the trial's result."""
    from ray import tune

    cwd = config.get("cwd")
    if cwd and os.path.isdir(cwd):  # (relative --hyperparams / --trained-agent as from the sweep's folder)
        os.chdir(cwd)
    run = train_cli.main(list(config["trial"]["argv"]))
    summary = json.loads((Path(run) / "summary.json").read_text())
    name, value = headline(summary)
    metrics = {k: v for k, v in _flatten(summary).items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
    tune.report({**metrics, "headline": value, "headline_metric": name, "run_dir": str(run),
                 "summary_json": json.dumps(summary)})


#: Summary-table columns moved to the end (wall-clock and machine facts).
_LAST = ("total_env_steps", "num_timesteps", "wall_clock_s", "learn_s", "env_steps_per_s", "machine_cpus", "torch_threads")


def write_summary(out: str | Path, rows: list[dict[str, Any]], grid_keys: Sequence[str] = ()) -> tuple[Path, Path]:
    """`<out>/summary.csv` and `summary.md`: one row per trial (trial, seed, the grid's values,
    status, the headline metric, the summary's numbers), best headline first."""
    out = Path(out)

    def key(r: dict[str, Any]):
        h = r.get("headline")
        return (r.get("status") != "ok", -(h if isinstance(h, (int, float)) and not math.isnan(h) else -math.inf), r["trial"])

    rows = sorted(rows, key=key)
    head = ["trial", "seed", *grid_keys, "status", "headline_metric", "headline"]
    rest = sorted({k for r in rows for k in r} - set(head) - {"run_dir", "error", *_LAST})
    cols = [*head, *rest, *[c for c in _LAST if any(c in r for r in rows)], "run_dir", "error"]

    def cell(v: Any) -> str:
        if v is None:
            return ""
        if isinstance(v, float):
            return f"{v:.6g}"
        if isinstance(v, (list, dict)):
            return json.dumps(v, separators=(",", ":"))
        return str(v)

    csv_path, md_path = out / "summary.csv", out / "summary.md"
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in rows:
            w.writerow([cell(r.get(c)) for c in cols])
    # (the Markdown table: the outcome columns; the CSV has every number of the summaries)
    outcome = [c for c in rest if c.startswith(("validation.", "last_episodes.")) and not c.endswith((".episodes", ".seed"))]
    md_cols = [*head, *outcome, *[c for c in ("total_env_steps", "wall_clock_s") if c in cols],
               *(["error"] if any(r.get("error") for r in rows) else [])]
    lines = ["| " + " | ".join(md_cols) + " |", "|" + "---|" * len(md_cols)]
    for r in rows:
        lines.append("| " + " | ".join(cell(r.get(c)).replace("|", "\\|").replace("\n", " ")[:200] for c in md_cols) + " |")
    md_path.write_text("\n".join(lines) + "\n")
    return csv_path, md_path


def _row(trial: Trial, summary: dict[str, Any] | None, error: str | None) -> dict[str, Any]:
    row: dict[str, Any] = {"trial": trial.name, "seed": trial.seed, **trial.point, "run_dir": trial.name}
    if summary is None:
        return {**row, "status": "error", "headline_metric": "", "headline": math.nan, "error": error or "no result"}
    name, value = headline(summary)
    flat = {k: v for k, v in _flatten(summary).items() if k not in ("env_id", "algo", "seed")}
    return {**row, **flat, "status": "ok", "headline_metric": name, "headline": value}


def run_sweep(env_id: str, algo: str, seeds: Sequence[int], grid: dict[str, list[Any]], out: str | Path,
              train_argv: Sequence[str] = (), address: str | None = None, cpus: int | None = None,
              cpus_per_trial: float = 1.0, gpus_per_trial: float = 0.0, resume: bool = False, verbose: int = 1) -> tuple[Path, list[dict[str, Any]]]:
    """Runs the trials of `plan(...)` as Ray Tune trials (a local Ray instance with `cpus` CPUs,
    or the cluster at `address`) and writes the summary table; returns (summary.csv, rows).
    `resume` skips trials whose run folder already has a summary.json."""
    out = Path(out).resolve()
    trials = plan(env_id, algo, seeds, grid, out, train_argv)
    out.mkdir(parents=True, exist_ok=True)
    done = {t.name for t in trials if (out / t.name / "summary.json").is_file()}
    if not resume:
        clash = [t.name for t in trials if (out / t.name).exists()]
        if clash:
            raise FileExistsError(f"{out}: run folders exist ({', '.join(clash[:3])}{', ...' if len(clash) > 3 else ''}); "
                                  "use --resume or another --out")
        done = set()
    write_yaml(out / "sweep.yml", {"env_id": env_id, "algo": algo, "seeds": list(seeds), "grid": grid,
                                   "train_argv": list(train_argv), "trials": [{"name": t.name, "argv": t.argv} for t in trials]})
    todo = [t for t in trials if t.name not in done]
    results: dict[str, tuple[dict[str, Any] | None, str | None]] = {}
    if todo:
        ray, tune = _ray()
        started = False
        if not ray.is_initialized():
            if address:
                ray.init(address=address)
            else:
                ray.init(address="local", num_cpus=os.cpu_count() if cpus is None else cpus, include_dashboard=False)
            started = True
        try:
            tuner = tune.Tuner(
                tune.with_resources(_trainable, {"cpu": cpus_per_trial, "gpu": gpus_per_trial}),
                param_space={"trial": tune.grid_search([{"name": t.name, "argv": t.argv} for t in todo]), "cwd": os.getcwd()},
                tune_config=tune.TuneConfig(trial_name_creator=_trial_name, trial_dirname_creator=_trial_name),
                run_config=tune.RunConfig(name="tune", storage_path=str(out / "ray"), verbose=verbose,
                                          failure_config=tune.FailureConfig(max_failures=0)),
            )
            for res in tuner.fit():
                name = res.config["trial"]["name"]
                m = res.metrics or {}
                if res.error is None and "summary_json" in m:
                    results[name] = (json.loads(m["summary_json"]), None)
                else:
                    results[name] = (None, str(res.error).strip().splitlines()[-1] if res.error else "no result")
        finally:
            if started:
                ray.shutdown()
    rows = []
    for t in trials:
        summary, error = results.get(t.name, (None, None))
        path = out / t.name / "summary.json"
        if summary is None and error is None and path.is_file():  # resumed (or only on disk)
            summary = json.loads(path.read_text())
        rows.append(_row(t, summary, error))
    csv_path, _ = write_summary(out, rows, list(grid))
    return csv_path, rows


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    paragraphs = __doc__.split("\n\n")
    parser = arguments.OneLineParser(
        prog=prog, allow_abbrev=False, formatter_class=argparse.RawDescriptionHelpFormatter,
        description=paragraphs[0].replace("\n", " "),
        epilog="Any other option is a train.py option given to every trial (propfail train --help), e.g. "
               "--total-steps 2000000 --env-kwargs '{...}' --params '{...}' (the grid's values go on top).\n\n"
               + "\n\n".join(paragraphs[2:]))
    parser.add_argument("--env-id", default="propfail/LoseThree-v0", help="the task (default %(default)s; propfail train --help lists them)")
    parser.add_argument("--algo", default="ppo", help="ppo, sac, td3, cmaes or dagger, as the env id takes (default %(default)s)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0],
                        help=f"the seeds, each in [0, {arguments._power_of_two(train_cli.SEED_LIMIT)}) (default 0)")
    parser.add_argument("--grid", default=None,
                        help="hyperparameter -> list of values, JSON (e.g. '{\"learning_rate\": [3e-4, 1e-4]}') or a YAML/JSON file")
    parser.add_argument("--out", required=True, help="the sweep folder: <out>/<trial>/ run folders, summary.csv/.md, ray/")
    parser.add_argument("--address", default=None, help="an existing Ray cluster (auto, HOST:PORT, ray://HOST:10001); default a local one")
    parser.add_argument("--cpus", type=int, default=None, help="CPUs of the local Ray instance, >= 1 (default os.cpu_count())")
    parser.add_argument("--cpus-per-trial", type=float, default=1.0, help="CPUs each trial reserves, > 0 (default 1)")
    parser.add_argument("--gpus-per-trial", type=float, default=0.0, help="GPUs each trial reserves, >= 0 (default 0; with --device cuda)")
    parser.add_argument("--resume", action="store_true", help="skip trials whose run folder has a summary.json")
    parser.add_argument("--ray-verbose", type=int, default=1, help="Ray Tune verbosity 0-3 (default 1)")
    return parser


def parse_args(argv: list[str] | None = None, prog: str | None = None) -> tuple[argparse.Namespace, list[str]]:
    """The sweep's own arguments (checked: a bad one exits 2 with one line) and the rest (the
    trials' train.py options, checked by `main` through train.py's own checks)."""
    return _parse(build_parser(prog), argv)


def _parse(parser: argparse.ArgumentParser, argv: list[str] | None) -> tuple[argparse.Namespace, list[str]]:
    ns, rest = parser.parse_known_args(argv)
    try:
        check_args(ns)
    except ValueError as e:
        parser.error(str(e))
    return ns, rest


def check_args(ns: argparse.Namespace) -> None:
    """The sweep's own flags (a ValueError starting with the flag's name); writes nothing."""
    for s in ns.seeds:
        arguments.seed("--seeds", s, limit=train_cli.SEED_LIMIT)
    if len(set(ns.seeds)) != len(ns.seeds):
        raise ValueError(f"--seeds: each seed once, got {ns.seeds}")
    if ns.cpus is not None:
        arguments.integer("--cpus", ns.cpus, 1)
    arguments.number("--cpus-per-trial", ns.cpus_per_trial, 0.0, low_open=True)
    arguments.number("--gpus-per-trial", ns.gpus_per_trial, 0.0)
    if ns.cpus is not None and ns.cpus_per_trial > ns.cpus:
        raise ValueError(f"--cpus-per-trial: {ns.cpus_per_trial:g} is more than the {ns.cpus} --cpus; no trial could start")
    arguments.integer("--ray-verbose", ns.ray_verbose, 0, 3)
    arguments.output_path("--out", ns.out, folder=True)


def main(argv: list[str] | None = None, prog: str | None = None) -> Path:
    """`propfail sweep` / `training/sweep.py`: runs the sweep, prints and returns the summary
    table's path. A bad argument (the trials' train.py options included) exits 2 with one line
    before anything is written; a missing Ray is an ImportError, a failed trial a RuntimeError
    naming it (`propfail sweep`: one line, exit status 1)."""
    parser = build_parser(prog)
    ns, train_argv = _parse(parser, argv)
    try:
        grid = load_grid(ns.grid)
    except (ValueError, OSError, yaml.YAMLError) as e:
        msg = arguments.one_line(e)
        parser.error(msg if msg.startswith("--grid") else f"--grid: {msg}")
    try:
        plan(ns.env_id, ns.algo, ns.seeds, grid, ns.out, train_argv)  # (the trials' train.py options checked)
    except ValueError as e:
        parser.error(arguments.one_line(e))
    _ray()
    out = Path(ns.out)
    existed = out.exists()
    try:
        csv_path, rows = run_sweep(ns.env_id, ns.algo, ns.seeds, grid, ns.out, train_argv, address=ns.address, cpus=ns.cpus,
                                   cpus_per_trial=ns.cpus_per_trial, gpus_per_trial=ns.gpus_per_trial, resume=ns.resume, verbose=ns.ray_verbose)
    except FileExistsError as e:
        parser.error(f"--out: {arguments.one_line(e)}")
    except BaseException:
        # Nothing half-written: a sweep folder this call made goes again unless a trial finished in it.
        if not existed and out.is_dir() and not any(out.glob("*/summary.json")):
            shutil.rmtree(out, ignore_errors=True)
        raise
    (csv_path.parent / "command.txt").write_text(shlex.join(["python", "-m", __name__, *(sys.argv[1:] if argv is None else argv)]) + "\n")
    failed = [r["trial"] for r in rows if r["status"] != "ok"]
    print("\n" + csv_path.with_suffix(".md").read_text(), flush=True)
    print(f"[sweep] {len(rows) - len(failed)}/{len(rows)} trials done; summary: {csv_path} and {csv_path.with_suffix('.md')}", flush=True)
    if failed:
        raise RuntimeError(f"{len(failed)} of {len(rows)} trials failed ({', '.join(failed)}); their errors are in "
                           f"{csv_path.with_suffix('.md')}")
    return csv_path


if __name__ == "__main__":
    sys.exit(arguments.guarded(lambda: bool(main()) and 0, "python -m propfail.training.sweep"))
