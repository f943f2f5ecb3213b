"""Every `propfail` subcommand fails cleanly: a bad flag value is one line on stderr that names
the flag (`propfail <command>: error: --flag: ...`), exit status 2, no traceback and nothing
written; a failed run is one line with exit status 1 and leaves no output folder behind; a
plain install (no extras) is told which extra to install; a budget smaller than what training
runs is said and recorded as what ran; the help of train, sweep and bench is whole."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from propfail import _arguments as arguments

REPO = Path(__file__).resolve().parents[1]
OUT = "OUT"  # replaced by the test's output path
DIR = "DIR"  # replaced by an existing folder that is no policy folder


def run_cli(args: list[str], cwd: Path, env: dict[str, str] | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    full_env = {k: v for k, v in os.environ.items() if k not in ("PROPFAIL_POLICIES", "PROPFAIL_TRACEBACK")}
    full_env.update(env or {})
    return subprocess.run([sys.executable, "-m", "propfail", *args], capture_output=True, text=True, env=full_env, cwd=cwd,
                          timeout=timeout)


def stderr_lines(proc: subprocess.CompletedProcess) -> list[str]:
    return [line for line in proc.stderr.splitlines() if line.strip()]


def assert_one_line_error(proc: subprocess.CompletedProcess, command: str, flag: str, code: int) -> str:
    lines = stderr_lines(proc)
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
    assert proc.returncode == code, (proc.returncode, proc.stderr[-2000:])
    assert len(lines) == 1, proc.stderr[-3000:]
    line = lines[0]
    assert line.startswith(f"propfail {command}: error: "), line
    assert flag in line, line
    return line


# (command, arguments, the flag the message names); the command's base arguments come first, so
# a bad value given again overrides them (argparse keeps the last).
BASE = {
    "evaluate": ["--tasks", "LoseOne-v0", "--episodes", "1", "--no-plots", "--quiet", "--out", OUT],
    "train": ["--env-id", "propfail/LoseOne-v0", "--total-steps", "10", "--num-envs", "2", "--out", OUT],
    "sweep": ["--env-id", "propfail/LoseThree-v0", "--algo", "cmaes", "--out", OUT],
    "bench": ["--sizes", "1", "--repeats", "1", "--min-time", "0.01", "--no-numpy", "--no-single", "--no-policies", "--quiet",
              "--out", OUT],
    "animate": ["--seconds", "0.1", "--policy", "lqr", "--out", OUT],
    "paper": ["--out", OUT],
}
SUFFIX = {"bench": "out.json", "animate": "out.gif", "paper": "fig.png"}

BAD = [
    # evaluate
    ("evaluate", ["--policy", f"propfail/Nope-v0={DIR}"], "--policy"),
    ("evaluate", ["--policy", "propfail/LoseOne-v0=no/such/folder"], "--policy"),
    ("evaluate", ["--policy", "LoseOne-v0"], "--policy"),
    ("evaluate", ["--no-learned", "--policy", f"propfail/LoseOne-v0={DIR}"], "--policy"),
    ("evaluate", ["--seed", "-1"], "--seed"),
    ("evaluate", ["--seed", str(2**70)], "--seed"),
    ("evaluate", ["--seed", str(2**63 - 1), "--episodes", "2"], "--seed"),
    ("evaluate", ["--env-kwargs", "[1]"], "--env-kwargs"),
    ("evaluate", ["--env-kwargs", "{"], "--env-kwargs"),
    ("evaluate", ["--env-kwargs", '{"nope": 1}'], "--env-kwargs"),
    ("evaluate", ["--env-kwargs", '{"physics_dt": "x"}'], "--env-kwargs"),
    ("evaluate", ["--env-kwargs", '{"reward": {"zz": 1}}'], "--env-kwargs"),
    ("evaluate", ["--out", "/dev/null/x"], "--out"),
    ("evaluate", ["--episodes", "0"], "--episodes"),
    ("evaluate", ["--episodes", "x"], "--episodes"),
    ("evaluate", ["--tasks", "Nope"], "--tasks"),
    ("evaluate", ["--bogus"], "--bogus"),
    # train
    ("train", ["--total-steps", "-5"], "--total-steps"),
    ("train", ["--total-steps", "0"], "--total-steps"),
    ("train", ["--num-envs", "0"], "--num-envs"),
    ("train", ["--num-envs", str(2**21)], "--num-envs"),
    ("train", ["--env-id", "propfail/Nope-v0"], "--env-id"),
    ("train", ["--algo", "cmaes"], "--algo"),
    ("train", ["--algo", "foo"], "--algo"),
    ("train", ["--env-id", "propfail/LoseThree-v0", "--algo", "cmaes"], "--num-envs"),
    ("train", ["--env-id", "propfail/MidFlightOne-v0", "--algo", "dagger"], "--total-steps"),
    ("train", ["--torch-threads", "0"], "--torch-threads"),
    ("train", ["--env-threads", "0"], "--env-threads"),
    ("train", ["--checkpoint-steps", "-1"], "--checkpoint-steps"),
    ("train", ["--device", "tpu9"], "--device"),
    ("train", ["--trained-agent", "no/such/run"], "--trained-agent"),
    ("train", ["--trained-agent", DIR], "--trained-agent"),
    ("train", ["--hyperparams", "no/such.yml"], "--hyperparams"),
    ("train", ["--hyperparams", "GARBAGE"], "--hyperparams"),
    ("train", ["--seed", "-1"], "--seed"),
    ("train", ["--seed", str(2**70)], "--seed"),
    ("train", ["--env-kwargs", "[1]"], "--env-kwargs"),
    ("train", ["--env-kwargs", '{"nope": 1}'], "--env-kwargs"),
    ("train", ["--env-kwargs", '{"physics_dt": -1}'], "--env-kwargs"),
    ("train", ["--params", '{"nope": 1}'], "--params"),
    ("train", ["--params", '{"curriculum": [{"fraction": -1}]}'], "--params"),
    ("train", ["--out", "/dev/null/x"], "--out"),
    ("train", ["--total-steps", "x"], "--total-steps"),
    # sweep
    ("sweep", ["--cpus", "0"], "--cpus"),
    ("sweep", ["--cpus-per-trial", "0"], "--cpus-per-trial"),
    ("sweep", ["--seeds", "-1"], "--seeds"),
    ("sweep", ["--ray-verbose", "9"], "--ray-verbose"),
    ("sweep", ["--out", "/dev/null/x"], "--out"),
    ("sweep", ["--total-steps", "-5"], "--total-steps"),
    ("sweep", ["--env-kwargs", '{"nope": 1}'], "--env-kwargs"),
    ("sweep", ["--grid", '{"sigma0": []}'], "--grid"),
    ("sweep", ["--grid", "not json"], "--grid"),
    ("sweep", ["--seed", "3"], "--seed"),
    ("sweep", ["--env-id", "propfail/LoseOne-v0"], "--algo"),
    ("sweep", ["--bogus", "1"], "--bogus"),
    # bench
    ("bench", ["--env-id", "propfail/Nope-v0"], "--env-id"),
    ("bench", ["--seed", "-1"], "--seed"),
    ("bench", ["--sizes", "0"], "--sizes"),
    ("bench", ["--policy-sizes", "0"], "--policy-sizes"),
    ("bench", ["--repeats", "0"], "--repeats"),
    ("bench", ["--min-time", "nan"], "--min-time"),
    ("bench", ["--physics-dt", "1"], "--physics-dt"),
    ("bench", ["--pool", "0"], "--pool"),
    ("bench", ["--out", "/dev/null/x.json"], "--out"),
    ("bench", ["--out", DIR], "--out"),
    # animate
    ("animate", ["--fps", "1e9"], "--fps"),
    ("animate", ["--seconds", "1000", "--fps", "100"], "--seconds"),
    ("animate", ["--seed", "-1"], "--seed"),
    ("animate", ["--size", "5"], "--size"),
    ("animate", ["--env-id", "propfail/Nope-v0"], "--env-id"),
    ("animate", ["--out", "x.png"], "--out"),
    ("animate", ["--out", "/dev/null/a.gif"], "--out"),
    # paper
    ("paper", ["--out", "/dev/null/x.png"], "--out"),
    ("paper", ["--out", "fig.txt"], "--out"),
    ("paper", ["--bogus"], "--bogus"),
]


def _fill(args: list[str], out: Path, folder: Path, garbage: Path) -> list[str]:
    return [str(out) if a == OUT else str(folder) if a == DIR else str(garbage) if a == "GARBAGE" else a.replace(DIR, str(folder))
            for a in args]


@pytest.mark.parametrize("command, args, flag", BAD, ids=[f"{c}-{' '.join(a)[:40]}" for c, a, _ in BAD])
def test_bad_argument_is_one_line_exit_2_and_writes_nothing(tmp_path, command, args, flag):
    if command == "bench" and not (REPO / "benchmarks" / "bench.py").is_file():
        pytest.skip("propfail bench runs the checkout's benchmarks/")
    work = tmp_path / "work"
    work.mkdir()
    folder = tmp_path / "not_a_policy"
    folder.mkdir()
    garbage = tmp_path / "garbage.yml"
    garbage.write_text("- just\n- a list\n")
    out = work / "new" / SUFFIX.get(command, "out")
    proc = run_cli([command, *_fill(BASE[command] + args, out, folder, garbage)], cwd=work)
    assert_one_line_error(proc, command, flag, 2)
    assert list(work.iterdir()) == [], f"left behind: {list(work.rglob('*'))}"


def test_no_command_and_unknown_command_are_one_line(tmp_path):
    for args, expected in (([], "no command"), (["no-such-command"], "unknown command")):
        proc = run_cli(args, cwd=tmp_path)
        assert proc.returncode == 2 and "Traceback" not in proc.stderr
        lines = stderr_lines(proc)
        assert len(lines) == 1 and lines[0].startswith("propfail: error: ") and expected in lines[0], proc.stderr


# --- failed runs: one line, exit status 1, nothing left ------------------------------------------


@pytest.mark.parametrize("how", ["empty root", "not a policy folder"])
def test_evaluate_missing_policy_is_one_line_and_leaves_no_folder(tmp_path, how):
    empty = tmp_path / "no_policies"
    empty.mkdir()
    out = tmp_path / "new" / "eval"
    args = ["evaluate", "--episodes", "1", "--tasks", "LoseThree-v0", "--no-plots", "--quiet", "--out", str(out)]
    if how == "empty root":
        proc = run_cli(args, cwd=tmp_path, env={"PROPFAIL_POLICIES": str(empty)})
    else:
        proc = run_cli([*args, "--policy", f"propfail/LoseThree-v0={empty}"], cwd=tmp_path)
    assert_one_line_error(proc, "evaluate", "LoseThree-v0", 1)
    assert not (tmp_path / "new").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["no_policies"]


def test_train_failing_run_leaves_no_run_folder(tmp_path):
    pytest.importorskip("stable_baselines3")
    agent = tmp_path / "agent"
    agent.mkdir()
    (agent / "model.zip").write_text("not a model")
    out = tmp_path / "runs" / "r"
    proc = run_cli(["train", "--env-id", "propfail/LoseOne-v0", "--total-steps", "10", "--num-envs", "2", "--trained-agent",
                    str(agent), "--out", str(out), "--no-progress-bar", "--verbose", "0"], cwd=tmp_path)
    assert_one_line_error(proc, "train", "error", 1)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["agent"], list(tmp_path.rglob("*"))


def _without(tmp_path: Path, module: str) -> dict[str, str]:
    """PYTHONPATH with a stand-in package `module` that is not installed (a plain install)."""
    fake = tmp_path / f"without_{module}" / module
    fake.mkdir(parents=True)
    message = f"No module named {module!r}"
    (fake / "__init__.py").write_text(f"raise ModuleNotFoundError({message!r}, name={module!r})\n")
    return {"PYTHONPATH": os.pathsep.join([str(fake.parent), *filter(None, [os.environ.get("PYTHONPATH")])])}


def test_plain_install_train_says_which_extra(tmp_path):
    out = tmp_path / "run"
    proc = run_cli(["train", "--env-id", "propfail/LoseOne-v0", "--out", str(out)], cwd=tmp_path,
                   env=_without(tmp_path, "stable_baselines3"))
    line = assert_one_line_error(proc, "train", "stable_baselines3", 1)
    assert 'pip install "propfail[train]"' in line
    assert not out.exists()


def test_plain_install_evaluate_without_matplotlib_says_so(tmp_path):
    out = tmp_path / "eval"
    proc = run_cli(["evaluate", "--no-learned", "--tasks", "LoseOne-v0", "--episodes", "1", "--quiet", "--out", str(out)],
                   cwd=tmp_path, env=_without(tmp_path, "matplotlib"))
    line = assert_one_line_error(proc, "evaluate", "matplotlib", 1)
    assert 'pip install "propfail[evaluate]"' in line and "--no-plots" in line
    assert not out.exists()


def test_plain_install_sweep_names_the_wheel_extra(tmp_path):
    out = tmp_path / "sweep"
    proc = run_cli(["sweep", "--env-id", "propfail/LoseThree-v0", "--algo", "cmaes", "--out", str(out)], cwd=tmp_path,
                   env=_without(tmp_path, "ray"))
    line = assert_one_line_error(proc, "sweep", "Ray", 1)
    assert 'pip install "propfail[sweep]"' in line and "-e" not in line.split("pip install", 1)[1]
    assert not out.exists()


# --- a budget below one rollout per stage: said, and recorded as what ran ------------------------


def test_small_budget_says_what_runs_and_counts_the_steps_that_ran(tmp_path):
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "run"
    params = {"n_steps": 16, "batch_size": 32, "n_epochs": 1, "policy_kwargs": {"net_arch": [8]}}
    proc = run_cli(["train", "--env-id", "propfail/LoseOne-v0", "--total-steps", "1", "--num-envs", "2", "--params",
                    json.dumps(params), "--env-kwargs", json.dumps({"episode_seconds": 0.3}), "--checkpoint-steps", "0",
                    "--verbose", "0", "--no-progress-bar", "--out", str(out)], cwd=tmp_path, timeout=180)
    assert proc.returncode == 0, proc.stderr[-3000:]
    # LoseOne's PPO entry has three curriculum stages: one 16 x 2 rollout each.
    assert "96 env steps will run, not 1" in proc.stdout, proc.stdout[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["total_env_steps"] == summary["num_timesteps"] == 96
    import yaml

    assert [s["steps"] for s in yaml.safe_load((out / "config.yml").read_text())["stages"]] == [32, 32, 32]  # (the bar's totals)
    learn_s = summary["learn_s"]  # (rounded to 0.1 s): the rate is of the 96 steps that ran, not of the 1 asked
    assert 96 / (learn_s + 0.05) <= summary["env_steps_per_s"] <= 96 / max(learn_s - 0.05, 1e-9)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no staging folder left


def test_curriculum_stages_are_whole_rollouts():
    from propfail.training.hyperparams import curriculum_stages, rollout_steps

    hp = {"n_steps": 256, "curriculum": [{"fraction": 0.15}, {"fraction": 0.35}, {"fraction": 0.5}]}
    assert rollout_steps(hp, 32) == 8192
    assert [s["steps"] for s in curriculum_stages(hp, 1000, 32)] == [8192, 8192, 8192]
    # A budget of whole rollouts runs as asked (what SB3 ran before: ceil per stage).
    assert [s["steps"] for s in curriculum_stages(hp, 100 * 8192, 32)] == [15 * 8192, 35 * 8192, 50 * 8192]
    assert sum(s["steps"] for s in curriculum_stages({"n_steps": 64}, 512, 4)) == 512
    assert rollout_steps({"train_freq": 4}, 16) == 64 and rollout_steps({"train_freq": [1, "episode"]}, 16) == 16


# --- the help is whole ----------------------------------------------------------------------------


def test_train_help_lists_every_env_id_and_the_smallest_budget():
    import gymnasium as gym

    from propfail.training import cli

    text = " ".join(cli.build_parser("propfail train").format_help().split())
    ids = [k for k in gym.registry if k.startswith("propfail/")]
    assert len(ids) >= 10
    for env_id in ids:
        assert env_id in text, env_id
    assert "LoseOne-v0 ppo 24,576" in text and "smallest budget" in text


def test_sweep_help_is_not_cut():
    from propfail.training import sweep

    parser = sweep.build_parser("propfail sweep")
    assert parser.description.rstrip().endswith(".") and "pip install \"propfail[sweep]\"" in parser.description
    assert "-e \".[sweep]\"" not in parser.description.split("in a clone")[0].split("propfail[sweep]")[0]


def test_every_flag_of_every_parser_is_documented():
    from propfail.cli import animate, evaluate
    from propfail.training import cli, sweep

    parsers = [evaluate.build_parser("propfail evaluate"), animate.build_parser("propfail animate"),
               cli.build_parser("propfail train"), sweep.build_parser("propfail sweep")]
    if (REPO / "benchmarks" / "bench.py").is_file():
        from propfail._benchmarks import load_bench

        parsers.append(load_bench().build_parser("propfail bench", "throughput.json"))
    for parser in parsers:
        assert isinstance(parser, arguments.OneLineParser), parser.prog
        for action in parser._actions:
            assert action.help and action.help.strip(), f"{parser.prog} {action.option_strings}: no help"


# --- the pieces ----------------------------------------------------------------------------------


def test_one_line_parser_error(capsys):
    parser = arguments.OneLineParser(prog="p")
    parser.add_argument("--n", type=int)
    with pytest.raises(SystemExit) as e:
        parser.parse_args(["--n", "x"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("p: error: argument --n: invalid int value")
    quiet = arguments.OneLineParser(prog="p", exit_on_error=False)
    with pytest.raises(ValueError, match="unrecognized"):
        quiet.parse_args(["--m"])


def test_staged_folder_moves_into_place_or_leaves_nothing(tmp_path):
    target = tmp_path / "a" / "b" / "out"
    with pytest.raises(RuntimeError):
        with arguments.staged_folder(target) as stage:
            (stage / "half.txt").write_text("x")
            raise RuntimeError("failed")
    assert list(tmp_path.iterdir()) == []  # the parents it made went too
    with arguments.staged_folder(target) as stage:
        (stage / "m.json").write_text("1")
        (stage / "sub").mkdir()
        (stage / "sub" / "s.txt").write_text("s")
        assert not target.exists()
    assert (target / "m.json").read_text() == "1" and (target / "sub" / "s.txt").read_text() == "s"
    (target / "keep.txt").write_text("k")
    with arguments.staged_folder(target) as stage:  # into an existing folder: file by file
        (stage / "m.json").write_text("2")
    assert (target / "m.json").read_text() == "2" and (target / "keep.txt").read_text() == "k"
    assert sorted(p.name for p in target.parent.iterdir()) == ["out"]


def test_staged_file_replaces_or_leaves_nothing(tmp_path):
    target = tmp_path / "d" / "x.json"
    with pytest.raises(KeyboardInterrupt):
        with arguments.staged_file(target) as tmp:
            tmp.write_text("half")
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []
    with arguments.staged_file(target) as tmp:
        assert tmp.suffix == ".json"
        tmp.write_text("whole")
    assert target.read_text() == "whole" and sorted(p.name for p in target.parent.iterdir()) == ["x.json"]


def test_flag_checks_name_the_flag_and_the_allowed_values():
    with pytest.raises(ValueError, match=r"^--seed: must be in \[0, 2\*\*63\)"):
        arguments.seed("--seed", 2**63)
    assert arguments.seed("--seed", 2**63 - 3, count=3) == 2**63 - 3
    with pytest.raises(ValueError, match="--device: expected one of cpu, cuda, cuda:N, mps, auto"):
        arguments.device("--device", "tpu9")
    assert arguments.device("--device", "cuda:1") == "cuda:1"
    with pytest.raises(ValueError, match="^--env-kwargs: physics_dt"):
        arguments.env_kwargs("--env-kwargs", {"physics_dt": "x"})
    with pytest.raises(ValueError, match="^--out: .* is not a folder"):
        arguments.output_path("--out", "/dev/null/x", folder=True)


def test_the_core_caps_num_envs_where_the_command_line_does():
    import gymnasium as gym

    with pytest.raises(ValueError, match=f"{arguments.MAX_NUM_ENVS}"):
        gym.make_vec("propfail/LoseOne-v0", num_envs=arguments.MAX_NUM_ENVS + 1)
