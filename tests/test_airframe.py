"""Airframe files (`propfail._airframe`, `Vehicle.from_file`, `vehicle="file.yml"`) and the
report (`propfail airframe report`): the paper's vehicle reproduces the paper's printed numbers,
the presets' feasibility follows from independent balances, bad files get one line naming the
field and nothing written."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import propfail
from propfail._airframe import AIRFRAMES, AirframeError, read_airframe
from propfail.training.airframe import report, write_report


def test_the_presets_read_and_the_papers_is_the_core_paper_vehicle():
    assert {"paper", "crazyflie21", "hummingbird"} <= set(AIRFRAMES)
    v, p = propfail.Vehicle.from_file("paper"), propfail.Vehicle.paper()
    for k in p.FIELDS:
        assert getattr(v, k) == pytest.approx(getattr(p, k), rel=1e-12), k
    for name in AIRFRAMES:
        a = read_airframe(name)
        assert all(s.strip() for s in a.sources.values()), name  # a source per value


def test_an_x_layout_is_the_same_vehicle_as_its_plus_layout(tmp_path):
    doc = yaml.safe_load(AIRFRAMES["paper"].read_text())
    d = 0.17 / math.sqrt(2)
    doc["rotors"]["positions"] = [[d, d], [-d, d], [-d, -d], [d, -d]]  # turned by 45 deg
    path = tmp_path / "x.yml"
    path.write_text(yaml.safe_dump(doc))
    a = read_airframe(path)
    assert math.degrees(a.frame_turn) == pytest.approx(45.0) and a.rotor_order == (1, 2, 3, 4)
    for k in a.vehicle.FIELDS:
        assert np.allclose(getattr(a.vehicle, k), getattr(propfail.Vehicle.paper(), k), rtol=1e-9), k
    doc["rotors"]["spin"] = [-1, 1, -1, 1]  # the other way round: numbered from the next rotor
    path.write_text(yaml.safe_dump(doc))
    assert read_airframe(path).rotor_order == (2, 3, 4, 1)


def test_envs_take_an_airframe_file():
    path = str(AIRFRAMES["hummingbird"])
    env = gym.make("propfail/MidFlightOne-v0", vehicle=path)
    assert env.unwrapped.config.vehicle.f_max == pytest.approx(5.57e-6 * 1500.0**2)
    obs, _ = env.reset(seed=0)
    assert np.isfinite(obs).all()


def test_the_papers_report_prints_the_papers_two_and_three_lost_solutions(tmp_path):
    r = write_report("paper", tmp_path / "paper")
    two, three = r["cases"]["two_opposing"], r["cases"]["three"]
    # (57)-(59): f1 = f3 = 2.45 N, omega_1 = -619 rad/s, omega_body (0, 0, 30.1) rad/s
    assert round(two["forces_N"][0], 2) == 2.45 and round(two["propeller_speeds_rad_s"][0]) == -619
    assert [round(x, 1) for x in two["omega_body_rad_s"]] == [0.0, 0.0, 30.1]
    # (62)-(64): f1 = 5.37 N, omega_1 = -915 rad/s, omega_body (14.7, 0, 33.0), n (0.41, 0, 0.91)
    assert round(three["forces_N"][0], 2) == 5.37 and round(three["propeller_speeds_rad_s"][0]) == -915
    assert [round(x, 1) for x in three["omega_body_rad_s"]] == [14.7, 0.0, 33.0]
    assert [round(x, 2) for x in three["primary_axis"]] == [0.41, 0.0, 0.91]
    # the paper's vehicle cannot hold three lost within its 3.8 N (it flew that case at more)
    assert r["cases"]["one"]["feasible"] and two["feasible"] and not three["feasible"]
    assert "3.8" in three["reason"]
    assert {p.name for p in (tmp_path / "paper").iterdir()} == {"report.json", "report.md", "fig3.png"}
    assert json.loads((tmp_path / "paper" / "report.json").read_text())["cases"]["three"]["feasible"] is False


@pytest.mark.parametrize("name, feasible", [("crazyflie21", (True, True, False)), ("hummingbird", (True, True, True))])
def test_preset_feasibility_follows_from_independent_balances(name, feasible):
    doc = yaml.safe_load(AIRFRAMES[name].read_text())
    m, g = doc["mass"]["value"], 9.81
    f_max = doc["thrust_max"]["value"] if "thrust_max" in doc else doc["thrust_coefficient"]["value"] * doc["rotor_speed_max"]["value"] ** 2
    r = report(name)
    assert r["thrust_to_weight"] == pytest.approx(4 * f_max / (m * g), rel=1e-12)
    got = tuple(r["cases"][c]["feasible"] for c in ("one", "two_opposing", "three"))
    assert got == feasible
    # two opposing lost: the primary axis is vertical and the pair carries the weight, f = m g / 2
    two = r["cases"]["two_opposing"]
    assert two["forces_N"][0] == pytest.approx(m * g / 2, rel=1e-9) and two["primary_axis"][2] == pytest.approx(1.0)
    assert (m * g / 2 <= f_max) == two["feasible"]
    # three lost: one rotor's thrust along n carries the weight, f1 n_z = m g; feasible iff f1 <= f_max
    three = r["cases"]["three"]
    assert three["forces_N"][0] * three["primary_axis"][2] == pytest.approx(m * g, rel=1e-6)
    assert (three["forces_N"][0] <= f_max) == three["feasible"]
    assert three["feasible"] == (r["thrust_to_weight"] >= 4 / three["primary_axis"][2])
    # one lost: the total thrust along n carries the weight
    one = r["cases"]["one"]
    assert sum(one["forces_N"]) * one["primary_axis"][2] == pytest.approx(m * g, rel=1e-6)


def _write(tmp_path: Path, change) -> Path:
    doc = yaml.safe_load(AIRFRAMES["hummingbird"].read_text())
    change(doc)
    path = tmp_path / "bad.yml"
    path.write_text(yaml.safe_dump(doc, allow_unicode=True))
    return path


BAD = [
    (lambda d: d.pop("mass"), "mass: missing"),
    (lambda d: d["mass"].update(value=-0.5), "mass"),
    (lambda d: d["inertia"].update(value=[1.43e-5, 1.43e-5, 2.89e-5]), "triangle inequality"),  # rotorpy's Crazyflie
    (lambda d: d["rotor_speed_max"].update(value=300.0), "cannot carry the weight"),
    (lambda d: d.update(colour="red"), "colour: unknown key"),
    (lambda d: d["mass"].update(unit="g"), "mass.unit"),
    (lambda d: d["inertia"].update(unit="kg mm^2"), "inertia.unit"),
    (lambda d: d["mass"].pop("source"), "mass: missing 'source'"),
    (lambda d: d["rotors"].update(positions=[[0.1, 0], [0, 0.2], [-0.1, 0], [0, -0.1]]), "one radius"),
    (lambda d: d["rotors"].update(spin=[1, 1, -1, -1]), "rotors.spin"),
    (lambda d: d.update(kappa_tau={"value": 0.02, "unit": "m", "source": "x"}), "exactly one"),
]


@pytest.mark.parametrize("change, needle", BAD, ids=[n for _, n in BAD])
def test_bad_files_name_the_field_in_one_line(change, needle, tmp_path):
    path = _write(tmp_path, change)
    with pytest.raises(AirframeError, match="bad.yml") as e:
        read_airframe(path)
    assert needle in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(ValueError):
        gym.make("propfail/LoseOne-v0", vehicle=str(path))
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "propfail", "airframe", "report", str(path), "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 1 and len(r.stderr.strip().splitlines()) == 1 and needle in r.stderr, r.stderr
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["bad.yml"]


def test_the_command_reports_a_preset(tmp_path):
    out = tmp_path / "cf"
    r = subprocess.run([sys.executable, "-m", "propfail", "airframe", "report", "crazyflie21", "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "three: not feasible" in r.stdout and (out / "report.md").is_file()
    assert "| three |" in (out / "report.md").read_text()
