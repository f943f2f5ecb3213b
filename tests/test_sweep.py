"""`propfail.training.sweep` (training/sweep.py) on a local Ray instance: two tiny CMA-ES trials
(seeds 0 and 1) give two normal run folders and the summary table, and a trial's run folder is
the one a direct train.py run with its seed writes (but the wall-clock numbers)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

pytest.importorskip("ray.tune")
yaml = pytest.importorskip("yaml")
pytest.importorskip("cma")

from propfail.training import cli, sweep  # noqa: E402

pytestmark = pytest.mark.sweep

ENV = "propfail/LoseThree-v0"
PARAMS = {"popsize": 4, "episodes": 2, "regimes": [{"name": "hover", "generations": 2}]}
TRAIN_ARGV = ["--params", json.dumps(PARAMS), "--env-kwargs", json.dumps({"episode_seconds": 0.5}), "--checkpoint-steps", "0"]


def test_plan_names_grid_points_and_merges_params(tmp_path):
    trials = sweep.plan(ENV, "cmaes", [0, 1], {"sigma0": [0.5, 0.3]}, tmp_path, TRAIN_ARGV)
    assert [t.name for t in trials] == ["sigma0=0.5__seed0", "sigma0=0.5__seed1", "sigma0=0.3__seed0", "sigma0=0.3__seed1"]
    args = cli.parse_args(trials[3].argv)
    assert args.seed == 1 and args.out == str(tmp_path.resolve() / "sigma0=0.3__seed1") and not args.progress_bar
    assert json.loads(args.params) == {**PARAMS, "sigma0": 0.3} and trials[3].argv.count("--params") == 1
    with pytest.raises(ValueError, match="per trial"):
        sweep.plan(ENV, "cmaes", [0], {}, tmp_path, ["--seed", "3"])
    assert sweep.load_grid('{"a": [1, 2], "b": 3}') == {"a": [1, 2], "b": [3]}
    (tmp_path / "grid.yml").write_text("learning_rate: [3.0e-4, 1.0e-4]\npolicy_kwargs:\n  - {net_arch: [64, 64]}\n")
    assert sweep.load_grid(str(tmp_path / "grid.yml")) == {"learning_rate": [3e-4, 1e-4], "policy_kwargs": [{"net_arch": [64, 64]}]}
    (t,) = sweep.plan(ENV, "cmaes", [2], {"--total-steps": [1e5]}, tmp_path, TRAIN_ARGV)  # a train.py option
    assert t.name == "total-steps=100000__seed2" and cli.parse_args(t.argv).total_steps == 100000


def test_headline_prefers_validation():
    assert sweep.headline({"validation": {"a": {"success_rate": 0.5}, "b": {"success_rate": 1.0}}}) == ("validation.success_rate", 0.75)
    assert sweep.headline({"last_episodes": {"survival_rate": 0.25}}) == ("last_episodes.survival_rate", 0.25)


def _same_run(a: Path, b: Path) -> None:
    """The two run folders agree but the wall-clock numbers and the folder's own path."""
    for name in ("config.yml", "policy.json"):
        assert (a / name).read_text() == (b / name).read_text(), name
    ja, jb = (json.loads((p / "summary.json").read_text()) for p in (a, b))
    for j in (ja, jb):
        del j["wall_clock_s"], j["env_steps_per_s"]
    assert ja == jb
    la, lb = (list(csv.DictReader(open(p / "train_log.csv"))) for p in (a, b))
    for rows in (la, lb):
        for r in rows:
            del r["time_s"]
    assert la == lb and len(la) == 2
    ya, yb = (yaml.safe_load((p / "args.yml").read_text()) for p in (a, b))
    assert ya.pop("out") != yb.pop("out") and ya == yb


def test_sweep_two_trials_on_local_ray(tmp_path):
    out = tmp_path / "sweep"
    summary_csv = sweep.main(["--env-id", ENV, "--algo", "cmaes", "--seeds", "0", "1", "--out", str(out), "--cpus", "2",
                              "--ray-verbose", "0", *TRAIN_ARGV])
    assert summary_csv == out.resolve() / "summary.csv"
    for seed in (0, 1):
        run = out / f"seed{seed}"
        for name in ("command.txt", "args.yml", "config.yml", "policy.json", "train_log.csv", "summary.json"):
            assert (run / name).is_file(), f"{run.name}: missing {name}"
        assert json.loads((run / "summary.json").read_text())["seed"] == seed
        assert f"--seed {seed}" in (run / "command.txt").read_text()
    rows = list(csv.DictReader(open(summary_csv)))
    assert sorted(r["trial"] for r in rows) == ["seed0", "seed1"]
    assert all(r["status"] == "ok" and r["headline_metric"] == "validation.success_rate" for r in rows)
    assert float(rows[0]["headline"]) >= float(rows[1]["headline"])
    assert len((out / "summary.md").read_text().splitlines()) == 2 + 2
    assert (out / "ray" / "tune").is_dir() and (out / "sweep.yml").is_file()

    # the same run directly (what train.py --seed 0 with these options does)
    direct = cli.main(["--env-id", ENV, "--algo", "cmaes", "--seed", "0", "--out", str(tmp_path / "direct"), "--no-progress-bar",
                       *TRAIN_ARGV])
    _same_run(out / "seed0", direct)

    # the run folders exist: refused without --resume; with it nothing reruns (no Ray needed)
    with pytest.raises(FileExistsError):
        sweep.run_sweep(ENV, "cmaes", [0, 1], {}, out, TRAIN_ARGV)
    again, rows2 = sweep.run_sweep(ENV, "cmaes", [0, 1], {}, out, TRAIN_ARGV, resume=True)
    assert again == summary_csv and [r["status"] for r in rows2] == ["ok", "ok"]


def test_propfail_sweep_subcommand(capsys):
    from propfail.cli import COMMANDS, main

    assert "sweep" in COMMANDS
    with pytest.raises(SystemExit) as e:
        main(["sweep", "--help"])
    assert e.value.code == 0 and "propfail sweep" in capsys.readouterr().out
