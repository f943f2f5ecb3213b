"""`propfail airframe fit` (`propfail.training.airframe_fit`) on a tiny budget: the folder it
writes, every controller in it loading with `load_policy` and flying in `propfail evaluate
--policy` wherever the folder is moved, nothing written for a bad file; and the vehicle spread
that keeps the Hummingbird preset a rigid body."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import propfail
from propfail._airframe import AIRFRAMES
from propfail.policies import PolicyFolderError, RecoveryController
from propfail.training.airframe_fit import FitConfig, fit

TINY = FitConfig(rounds=1, num_envs=8, spin_up_generations=1, spin_up_popsize=4, spin_up_episodes=4, selection_episodes=8,
                 episodes=8)


@pytest.fixture(scope="module")
def fitted(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fit") / "hummingbird"
    lines: list[str] = []
    fit("hummingbird", out, TINY, say=lines.append)
    assert any("left" in line for line in lines)  # the estimate of the time left
    assert lines[-1].startswith("[fit] done")
    return out


def test_the_fit_writes_every_controller_and_its_evaluation(fitted):
    names = {p.name for p in fitted.iterdir()}
    assert {"airframe.yml", "report", "RecoveryController", "MidFlightOne-v0", "MidFlightTwo-v0", "LoseThree-v0", "fit.json",
            "evaluation.md"} <= names
    assert not list(fitted.parent.glob(".*partial"))
    result = json.loads((fitted / "fit.json").read_text())
    assert result["feasible"] == {"one": True, "two_opposing": True, "three": True}
    spin = json.loads((fitted / "report" / "report.json").read_text())["cases"]["three"]["spin_up"]
    for name in ("searched_schedule", "planner"):  # the report flies the spin-up where three lost is feasible
        assert 0.0 < spin[name]["altitude_lost_m"] < 100.0 and isinstance(spin[name]["arrested"], bool)
    rows = {(r["row"], r["controller"]) for r in result["evaluation"]}
    for row in ("MidFlightOne-v0", "MidFlightTwo-v0"):
        assert (row, "RecoveryController (fitted)") in rows and (row, "network (fitted)") in rows
        assert (row, "RecoveryController (as shipped)") in rows
    assert ("LoseThree-v0", "spin-up law (searched)") in rows
    for r in result["evaluation"]:
        assert 0.0 <= r["success"] <= 1.0 and r["episodes"] == TINY.episodes
    assert not list(fitted.rglob("*.pkl"))  # nothing that runs code when read
    for cfg in fitted.rglob("config.yml"):  # the folders name the copied airframe, never this machine's paths
        assert str(fitted) not in cfg.read_text(), cfg


def test_the_fitted_recovery_controller_is_designed_for_the_vehicle(fitted):
    options = yaml.safe_load((fitted / "RecoveryController" / "config.yml").read_text())["options"]
    pol = propfail.load_policy("propfail/MidFlightTwo-v0", path=fitted / "RecoveryController")
    assert isinstance(pol, RecoveryController)
    hb = propfail.Vehicle.from_file("hummingbird")
    assert pol.vehicle.inertia_total == pytest.approx(hb.inertia_total) and pol.vehicle.f_max == pytest.approx(hb.f_max)
    assert pol.threshold == pytest.approx(options["threshold"])
    # the selection's candidates, each judged, are in the file
    sel = yaml.safe_load((fitted / "RecoveryController" / "config.yml").read_text())["selection"]
    assert {s["knob"] for s in sel} >= {"thresholds", "1.spin_up_rate", "2.q_axis", "2.omega_n"}


def test_the_folders_load_and_fly_after_a_move(fitted, tmp_path, monkeypatch):
    moved = tmp_path / "elsewhere"
    shutil.copytree(fitted, moved)
    env = gym.make("propfail/MidFlightOne-v0", vehicle=str(moved / "airframe.yml"))
    obs, _ = env.reset(seed=3)
    for folder, env_id in (("RecoveryController", "propfail/MidFlightOne-v0"), ("MidFlightOne-v0", "propfail/MidFlightOne-v0"),
                           ("MidFlightTwo-v0", "propfail/MidFlightTwo-v0")):
        pol = propfail.load_policy(env_id, path=moved / folder)
        action, _ = pol.predict(obs)
        assert action.shape == (4,) and np.all(np.isfinite(action))
    spin = propfail.load_policy("propfail/LoseThree-v0", path=moved / "LoseThree-v0")
    assert spin.vehicle.f_max == pytest.approx(propfail.Vehicle.from_file("hummingbird").f_max)
    with monkeypatch.context() as m:  # a folder named relative to the current one
        m.chdir(tmp_path)
        for folder, env_id in (("RecoveryController", "propfail/MidFlightOne-v0"), ("MidFlightOne-v0", "propfail/MidFlightOne-v0"),
                               ("LoseThree-v0", "propfail/LoseThree-v0")):
            assert propfail.load_policy(env_id, path=Path("elsewhere") / folder) is not None


def test_evaluate_takes_the_fitted_folders(fitted, tmp_path):
    out = tmp_path / "eval"
    r = subprocess.run([sys.executable, "-m", "propfail", "evaluate", "--tasks", "MidFlightTwo-v0", "--episodes", "4", "--no-plots",
                        "--quiet", "--policy", f"propfail/MidFlightTwo-v0={fitted / 'RecoveryController'}",
                        "--policy", f"propfail/MidFlightOneOrTwo-v0={fitted / 'MidFlightTwo-v0'}",
                        "--env-kwargs", json.dumps({"vehicle": str(fitted / "airframe.yml")}), "--out", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    m = json.loads((out / "metrics.json").read_text())["results"]["MidFlightTwo-v0"]
    assert m["learned"]["success_rate"] >= 0.0 and "RecoveryController" in m


def test_the_fitted_folders_export(fitted, tmp_path):
    from propfail.export import export

    for folder in ("RecoveryController", "MidFlightTwo-v0", "LoseThree-v0"):
        done = export(fitted / folder, tmp_path / folder)
        assert (tmp_path / folder / "policy.c").is_file() and (tmp_path / folder / "policy.onnx").is_file(), done
    info = json.loads((tmp_path / "RecoveryController" / "export.json").read_text())
    assert info["kind"] == "recovery"


def test_a_bad_file_or_an_existing_folder_is_one_line_and_nothing_written(tmp_path):
    doc = yaml.safe_load(AIRFRAMES["hummingbird"].read_text())
    doc["mass"]["value"] = -0.5
    bad = tmp_path / "bad.yml"
    bad.write_text(yaml.safe_dump(doc))
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "propfail", "airframe", "fit", str(bad), "--out", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and len(r.stderr.strip().splitlines()) == 1 and "mass" in r.stderr, r.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == [bad]
    out.mkdir()
    r = subprocess.run([sys.executable, "-m", "propfail", "airframe", "fit", "hummingbird", "--out", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and "--out" in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert list(out.iterdir()) == []


def test_an_infeasible_three_lost_case_gets_no_spin_up(tmp_path):
    out = tmp_path / "cf"
    result = fit("crazyflie21", out, FitConfig(networks=False, spin_up_generations=1, selection_episodes=4, episodes=4),
                 say=lambda _: None)
    assert result["feasible"]["three"] is False
    assert not (out / "LoseThree-v0").exists() and (out / "RecoveryController" / "config.yml").is_file()
    # the thresholds start from the shipped ones scaled by the vehicle's weight
    sel = yaml.safe_load((out / "RecoveryController" / "config.yml").read_text())["selection"]
    first = next(s for s in sel if s["knob"] == "thresholds")
    cf = propfail.Vehicle.from_file("crazyflie21")
    assert first["value"][0] == pytest.approx(0.4 * cf.mass / 0.5)


def test_a_controller_folder_with_bad_options_names_the_file(tmp_path):
    (tmp_path / "config.yml").write_text(yaml.safe_dump({"algo": "recovery", "options": {"threshold": -1.0}}))
    with pytest.raises(PolicyFolderError, match="config.yml.*threshold"):
        propfail.load_policy("propfail/MidFlightOne-v0", path=tmp_path)
    (tmp_path / "config.yml").write_text(yaml.safe_dump({"algo": "recovery", "env_kwargs": {"vehicle": "missing.yml"}}))
    with pytest.raises((PolicyFolderError, FileNotFoundError, ValueError), match="missing.yml"):
        propfail.load_policy("propfail/MidFlightOne-v0", path=tmp_path)


def test_the_in_flight_spread_keeps_the_hummingbird_a_rigid_body():
    venv = gym.make_vec("propfail/MidFlightTwo-v0", num_envs=500, vectorization_mode="vector_entry_point",
                        vehicle=str(AIRFRAMES["hummingbird"]))
    venv.reset(seed=11)
    inertia = np.array([v.inertia_total for v in venv.batch.vehicles()])
    assert np.all(inertia[:, 2] <= (inertia[:, 0] + inertia[:, 1]) * (1 + 1e-12))
    assert inertia[:, 2].max() / inertia[:, 0].max() > 1.9  # the spread still reaches near the bound
