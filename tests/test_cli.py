"""The `propfail` command (`python -m propfail`) and the packaged policies: every subcommand has a
`--help` naming `--out`, writes where `--out` says and prints it; the evaluation is an error when
a learned policy it was asked for is missing; `load_policy` finds the policies that ship inside
the package (not at the repository root)."""

from __future__ import annotations

import importlib.resources
import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import propfail
from propfail.policies import POLICY_ROOT, policy_dir, policy_root

REPO = Path(__file__).resolve().parent.parent
ENV_IDS = ("propfail/LoseOne-v0", "propfail/LoseTwo-v0", "propfail/LoseThree-v0")
SUBCOMMANDS = ("evaluate", "paper", "animate", "train", "sweep", "bench", "benchmark")


def run_cli(*args: str, env: dict[str, str] | None = None, cwd: Path | None = None) -> subprocess.CompletedProcess:
    full_env = {k: v for k, v in os.environ.items() if k != "PROPFAIL_POLICIES"}
    full_env.update(env or {})
    return subprocess.run([sys.executable, "-m", "propfail", *args], capture_output=True, text=True, env=full_env,
                          cwd=cwd, timeout=300)


# --- the command line ---------------------------------------------------------------------------


def test_overview_lists_every_subcommand():
    out = run_cli("--help")
    assert out.returncode == 0, out.stderr
    for name in SUBCOMMANDS:
        assert f"  {name} " in out.stdout
    assert run_cli().returncode == 2
    bad = run_cli("no-such-command")
    assert bad.returncode == 2 and "unknown command" in bad.stderr and len(bad.stderr.splitlines()) == 1


@pytest.mark.parametrize("name", SUBCOMMANDS)
def test_subcommand_help_names_out(name):
    if name == "animate":
        try:
            found = importlib.util.find_spec("propfail.cli.animate") is not None
        except ImportError:
            found = False
        if not found:
            pytest.skip("propfail.cli.animate is not there (yet)")
    out = run_cli(name, "--help")
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith(f"usage: propfail {name}"), out.stdout[:200]
    assert "--out" in out.stdout


def test_animate_without_its_module_says_so():
    try:
        if importlib.util.find_spec("propfail.cli.animate") is not None:
            pytest.skip("propfail.cli.animate is installed")
    except ImportError:
        pass
    out = run_cli("animate", "--help")
    assert out.returncode == 1 and "propfail.cli.animate" in out.stderr


def test_evaluate_writes_into_out_and_prints_it(tmp_path):
    out_dir = tmp_path / "nested" / "eval"
    out = run_cli("evaluate", "--episodes", "2", "--tasks", "LoseOne-v0", "LoseThree-v0", "--no-plots", "--quiet",
                  "--out", str(out_dir), env={"PROPFAIL_POLICIES": ""}, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.rstrip().splitlines()[-1].endswith(str(out_dir.resolve()))
    assert sorted(p.name for p in out_dir.iterdir()) == ["episodes.csv", "metrics.json", "timings.json"]
    metrics = json.loads((out_dir / "metrics.json").read_text())
    timings = json.loads((out_dir / "timings.json").read_text())
    # The three-lost spin-up policy ships as package data and needs no torch: it is evaluated.
    assert set(metrics["results"]["LoseThree-v0"]) == {"LQR", "learned"}
    for per in metrics["results"].values():
        for summary in per.values():
            assert "wall_s" not in summary and summary["episodes"] == 2
    assert timings["results"]["LoseThree-v0"]["learned"]["wall_s"] >= 0
    assert not (tmp_path / "results").exists(), "wrote into the current folder despite --out"


def test_evaluate_into_an_existing_folder_writes_the_same_files(tmp_path):
    """The files are written beside --out and moved there at the end: into a fresh folder or
    one that exists (its other files kept), byte for byte the same figures."""
    args = ["evaluate", "--episodes", "2", "--tasks", "LoseOne-v0", "--no-plots", "--quiet", "--no-learned"]
    fresh, again = tmp_path / "fresh", tmp_path / "again"
    again.mkdir()
    (again / "notes.txt").write_text("kept")
    (again / "metrics.json").write_text("stale")
    for out_dir in (fresh, again):
        out = run_cli(*args, "--out", str(out_dir))
        assert out.returncode == 0, out.stderr
    for name in ("metrics.json", "episodes.csv"):
        assert (fresh / name).read_bytes() == (again / name).read_bytes(), name
    assert (again / "notes.txt").read_text() == "kept"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["again", "fresh"]  # no staging folder left


def test_evaluate_fails_when_a_requested_policy_is_missing(tmp_path):
    empty = tmp_path / "no_policies"
    empty.mkdir()
    out_dir = tmp_path / "eval"
    out = run_cli("evaluate", "--episodes", "1", "--tasks", "LoseThree-v0", "--no-plots", "--quiet", "--out", str(out_dir),
                  env={"PROPFAIL_POLICIES": str(empty)})
    assert out.returncode == 1, (out.stdout, out.stderr)
    assert "propfail/LoseThree-v0" in out.stderr and "PROPFAIL_POLICIES" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr
    assert not out_dir.exists()  # (a failed evaluation leaves no folder)
    # --no-learned asks for none: the baseline alone is fine.
    ok = run_cli("evaluate", "--episodes", "1", "--tasks", "LoseThree-v0", "--no-plots", "--quiet", "--no-learned",
                 "--out", str(out_dir), env={"PROPFAIL_POLICIES": str(empty)})
    assert ok.returncode == 0, ok.stderr
    assert set(json.loads((out_dir / "metrics.json").read_text())["results"]["LoseThree-v0"]) == {"LQR"}


def test_evaluate_rejects_bad_arguments():
    # (every flag of every subcommand, one line each: tests/test_cli_errors.py)
    for args, flag in ((("--tasks", "NoSuchTask"), "--tasks"), (("--episodes", "0"), "--episodes"),
                       (("--env-kwargs", "[1]"), "--env-kwargs")):
        out = run_cli("evaluate", *args)
        assert out.returncode == 2 and out.stderr.startswith(f"propfail evaluate: error: {flag}"), out.stderr
        assert len(out.stderr.splitlines()) == 1


def test_bench_writes_its_json_to_out(tmp_path):
    path = tmp_path / "b" / "throughput.json"
    out = run_cli("bench", "--sizes", "1", "--repeats", "1", "--min-time", "0.01", "--no-numpy", "--no-single",
                  "--policy-sizes", "1", "--quiet", "--out", str(path))
    assert out.returncode == 0, out.stderr
    assert out.stdout.rstrip().endswith(f"wrote {path.resolve()}")
    data = json.loads(path.read_text())
    assert data["command"].startswith("propfail bench ") and data["vector"][0]["N"] == 1
    # the policy section: every shipped kind and the two baselines, predict beside the step
    rows = {(r["env_id"], r["policy"]): r for r in data["policies"]}
    assert ("propfail/MidFlightOne-v0", "shipped") in rows and ("propfail/MidFlightOne-v0", "recovery") in rows
    assert all(r["N"] == 1 and r["predict_us"] > 0 and r["step_us"] > 0 for r in rows.values())


def test_paper_writes_the_plot_to_out(tmp_path):
    pytest.importorskip("matplotlib")
    path = tmp_path / "fig3.png"
    out = run_cli("paper", "--out", str(path))
    assert out.returncode == 0, out.stderr
    assert path.is_file() and out.stdout.rstrip().endswith(f"wrote {path.resolve()}")


def test_console_script_when_installed():
    exe = shutil.which("propfail")
    if exe is None:
        pytest.skip("the propfail console script is not installed (reinstall the package)")
    out = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "evaluate" in out.stdout


# --- progress bars change nothing ---------------------------------------------------------------


def test_progress_bar_changes_no_figure():
    from propfail.policies import LqrPolicy
    from propfail.training.evaluation import run_scenario, scenario

    import gymnasium as gym

    class Counter:
        total = None
        n = 0

        def update(self, k=1):
            self.n += k

        def refresh(self):
            pass

    sc = scenario("LoseOne-v0")
    pol = LqrPolicy.for_env(gym.make(sc.env_id))
    plain = run_scenario(sc, pol, 3, 5)
    bar = Counter()
    counted = run_scenario(sc, LqrPolicy.for_env(gym.make(sc.env_id)), 3, 5, progress=bar)
    assert bar.total is not None and bar.n == len(plain["z"])
    for key in plain:
        np.testing.assert_array_equal(plain[key], counted[key])


def test_progress_log_estimates_the_time_left_by_weight():
    from propfail._progress import ProgressLog, duration

    said = []
    now = iter([0.0, 10.0, 40.0])
    log = ProgressLog([1.0, 3.0], [5, 5], said.append, clock=lambda: next(now))
    log.done("first")  # 10 s for 1 of 4 units of weight: 30 s for the other 3
    log.done("second")
    assert said == ["[1/2] first: 5/10 episodes, 10 s elapsed, about 30 s left", "[2/2] second: 10/10 episodes, 40 s elapsed, done"]
    assert [duration(s) for s in (0.4, 59.6, 65, 3725)] == ["0 s", "1 min 00 s", "1 min 05 s", "1 h 02 min"]


def test_evaluate_prints_a_line_per_scenario_when_not_a_terminal(tmp_path):
    """The output captured (as in a log file): one flushed line per scenario, no bar; --quiet
    none."""
    args = ["evaluate", "--episodes", "2", "--tasks", "LoseOne-v0", "LoseTwo-v0", "--no-plots", "--no-learned"]
    out = run_cli(*args, "--out", str(tmp_path / "a"))
    assert out.returncode == 0, out.stderr
    lines = [line for line in out.stdout.splitlines() if line.startswith("[")]
    assert len(lines) == 2, out.stdout
    assert re.fullmatch(r"\[1/2\] LoseOne-v0: 2/4 episodes, [^,]+ elapsed, about [^,]+ left", lines[0]), lines[0]
    assert re.fullmatch(r"\[2/2\] LoseTwo-v0: 4/4 episodes, [^,]+ elapsed, done", lines[1]), lines[1]
    assert "\r" not in out.stdout + out.stderr and "it/s" not in out.stderr and "step/s" not in out.stderr
    quiet = run_cli(*args, "--quiet", "--out", str(tmp_path / "b"))
    assert quiet.returncode == 0, quiet.stderr
    assert not [line for line in quiet.stdout.splitlines() if line.startswith("[")] and not quiet.stderr


# --- packaged policies --------------------------------------------------------------------------


def test_policies_are_package_data():
    packaged = Path(str(importlib.resources.files("propfail.policies") / "shipped"))
    assert POLICY_ROOT.resolve() == packaged.resolve()
    assert Path(propfail.__file__).resolve().parent in POLICY_ROOT.resolve().parents
    assert not (REPO / "policies").exists(), "shipped policies belong in the package, not at the repository root"
    for env_id in ENV_IDS:
        assert (packaged / env_id.split("/")[-1] / "config.yml").is_file(), env_id


def test_load_policy_uses_the_package_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.delenv("PROPFAIL_POLICIES", raising=False)
    monkeypatch.chdir(tmp_path)
    assert policy_root() == POLICY_ROOT
    assert policy_dir("propfail/LoseThree-v0") == POLICY_ROOT / "LoseThree-v0"
    policy = propfail.load_policy("propfail/LoseThree-v0")  # the spin-up law: no torch needed
    action, _ = policy.predict(np.zeros((2, propfail.OBS_DIM), dtype=np.float32), episode_start=np.ones(2, dtype=bool))
    assert np.shape(action) == (2, 4)


def test_propfail_policies_overrides_the_root(tmp_path, monkeypatch):
    shutil.copytree(POLICY_ROOT / "LoseThree-v0", tmp_path / "LoseThree-v0")
    monkeypatch.setenv("PROPFAIL_POLICIES", str(tmp_path))
    assert policy_dir("propfail/LoseThree-v0") == tmp_path / "LoseThree-v0"
    assert propfail.load_policy("propfail/LoseThree-v0") is not None
    monkeypatch.setenv("PROPFAIL_POLICIES", str(tmp_path / "elsewhere"))
    with pytest.raises(FileNotFoundError, match="LoseOne-v0"):
        propfail.load_policy("propfail/LoseOne-v0")


def test_shipped_files_are_not_git_ignored():
    """maturin packs the non-ignored files under python/propfail: an ignore pattern matching a
    shipped model would silently drop it from the wheel."""
    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip("not a git checkout")
    files = [str(p.relative_to(REPO)) for p in POLICY_ROOT.rglob("*") if p.is_file()]
    assert any(f.endswith("model.zip") for f in files) and any(f.endswith("vecnormalize.npz") for f in files)
    out = subprocess.run(["git", "check-ignore", "--no-index", *files], cwd=REPO, capture_output=True, text=True)
    assert out.stdout.strip() == "", f"ignored, so left out of the wheel:\n{out.stdout}"


def test_load_policy_kind_robust():
    """`kind="robust"`: the in-flight networks trained across the single field conditions, not
    listed as ids of their own."""
    from propfail.policies.learned import LearnedPolicy

    for env_id in ("propfail/MidFlightOne-v0", "propfail/MidFlightTwo-v0"):
        pol = propfail.load_policy(env_id, kind="robust")
        assert isinstance(pol, LearnedPolicy) and pol.config["dagger"]["expert"] == "indi"
        assert len(pol.config["dagger"]["conditions"]) >= 8
    with pytest.raises(FileNotFoundError, match="robust"):
        propfail.load_policy("propfail/LoseOne-v0", kind="robust")
    assert not any(i.endswith("-robust") for i in propfail.policies.shipped_ids())


def test_load_policy_kind_searched():
    """`kind="searched"` gives the CMA-ES spin-up law (it stays loadable beside a network)."""
    from propfail.policies.spinup.law import SpinUpPolicy

    assert isinstance(propfail.load_policy("propfail/LoseThree-v0", kind="searched"), SpinUpPolicy)
    with pytest.raises(FileNotFoundError, match="searched"):
        propfail.load_policy("propfail/LoseOne-v0", kind="searched")
    with pytest.raises(ValueError, match="kind"):
        propfail.load_policy("propfail/LoseThree-v0", kind="network")
    with pytest.raises(TypeError, match="kind"):
        propfail.load_policy("propfail/LoseThree-v0", kind=1)
    with pytest.raises(ValueError, match="not both"):
        propfail.load_policy("propfail/LoseThree-v0", path=".", kind="searched")
