"""`propfail export` and `propfail.export` (software in the loop): every shipped policy and the
LQR cascades exported, the C built with -Werror under each compiler the machine has, and both
the C and the ONNX model flown for whole seeded episodes in the simulator against the Python
policy: the actions within 1e-5 at every step (the Python policy fed the same observations), and
the same outcome per episode as the Python policy flying alone. Bad input: one line, exit 1,
nothing written."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import propfail  # noqa: F401
from propfail.baselines import IndiController
from propfail.envs.scenario import SCENARIOS, scenario
from propfail.export import ExportError, load_target, export, program_for
from propfail.export.runtime import C_FLAGS, CPolicy, OnnxPolicy, compiler
from propfail.training.software_in_the_loop import compare

pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")

SHIPPED = sorted(p.name for p in (Path(propfail.__file__).parent / "policies" / "shipped").iterdir()
                 if (p / "config.yml").is_file() and (p / "network.npz").is_file() and not p.name.endswith("-robust"))
#: The `kind="robust"` folders, exported by path.
ROBUST = sorted(p for p in (Path(propfail.__file__).parent / "policies" / "shipped").iterdir() if p.name.endswith("-robust"))
#: The RecoveryController, the in-flight baseline, on every in-flight task (its thrusts reported) and
#: on LoseOne-v0 (the motor model on its commands: the mask shows the failure).
IN_FLIGHT = ("MidFlightOne-v0", "MidFlightTwo-v0", "MidFlightOneOrTwo-v0", "MidFlightThree-v0", "Successive-v0", "MidFlightAny-v0",
             "MidFlightOne-Field-v0", "MidFlightTwo-Field-v0", "LoseOne-v0")
#: (env id, kind): every shipped network, the shipped spin-up schedule, the paper's cascade for
#: each announced case, and the RecoveryController.
TARGETS = ([(f"propfail/{name}", None) for name in SHIPPED] + [("propfail/LoseThree-v0", None)]
           + [(f"propfail/{t}-v0", "lqr") for t in ("LoseOne", "LoseTwo", "LoseThree")]
           + [(f"propfail/{t}", "recovery") for t in IN_FLIGHT])
#: (target, scenario): each target on its env id's first evaluation scenario; the spin-up on
#: every one of its own (hover, both yawing starts, the vehicle spread: each regime and band).
FLIGHTS = [(t, s.name) for t in TARGETS for k, s in enumerate(x for x in SCENARIOS if x.env_id == t[0])
           if k == 0 or t == ("propfail/LoseThree-v0", None)]
EPISODES = 20
SEED = 9100
TOLERANCE = 1e-5


def _reference(env_id: str, kind: str | None):
    return load_target(env_id, kind)[0]


@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> dict[tuple[str, str | None], Path]:
    root = tmp_path_factory.mktemp("export")
    return {t: export(t[0], root / f"{t[0].split('/')[1]}-{t[1] or 'learned'}", kind=t[1]).out for t in TARGETS}


def test_every_shipped_policy_is_covered():
    assert {"MidFlightOne-v0", "MidFlightAny-v0", "Successive-v0", "LoseOne-v0", "LoseTwo-v0"} <= set(SHIPPED)
    assert len(SHIPPED) >= 10
    shipped = {p.name for p in (Path(propfail.__file__).parent / "policies" / "shipped").iterdir() if (p / "config.yml").is_file()}
    assert shipped == set(SHIPPED) | {"LoseThree-v0"} | {p.name for p in ROBUST}, "a shipped policy the export test does not fly"


@pytest.mark.parametrize("folder", ROBUST, ids=[p.name for p in ROBUST])
def test_a_robust_network_exports_by_its_folder(folder, tmp_path):
    env_id = "propfail/" + folder.name.removesuffix("-robust")
    out = export(folder, tmp_path / "out").out
    for agreement in compare(out, lambda: propfail.load_policy(env_id, kind="robust"), scenario(env_id.split("/")[1]), 5, SEED):
        assert agreement.max_abs_diff <= TOLERANCE and agreement.same_outcomes == 5, agreement


@pytest.mark.parametrize("target, scenario_name", FLIGHTS, ids=[f"{s}-{t[1] or 'learned'}".replace(" ", "_") for t, s in FLIGHTS])
def test_exported_policy_flies_as_the_python_policy(target, scenario_name, exported):
    env_id, kind = target
    folder = exported[target]
    assert {p.name for p in folder.iterdir()} == {"policy.onnx", "policy.h", "policy.c", "README.md", "export.json"}
    info = json.loads((folder / "export.json").read_text())
    assert info["env_id"] == env_id and info["state_size"] >= 0 and info["flops_per_step"] > 0
    for agreement in compare(folder, lambda: _reference(env_id, kind), scenario(scenario_name), EPISODES, SEED):
        name = agreement.runtime
        assert agreement.max_abs_diff <= TOLERANCE, f"{name}: |action difference| up to {agreement.max_abs_diff:.2e}"
        assert agreement.steps > EPISODES * 100
        assert agreement.same_outcomes == EPISODES, (f"{name}: outcomes {agreement.success.astype(int)} vs "
                                                     f"{agreement.reference_success.astype(int)}")


def _compilers() -> list[str]:
    return [c for c in ("gcc", "clang") if shutil.which(c)] or [compiler()]


@pytest.mark.parametrize("cc", _compilers())
def test_c_builds_without_warnings_and_without_libm_beyond_three_functions(cc, exported, tmp_path):
    for target in [("propfail/MidFlightAny-v0", None), ("propfail/LoseOne-v0", None), ("propfail/LoseOne-v0", "lqr"),
                   ("propfail/MidFlightAny-v0", "recovery"), ("propfail/LoseThree-v0", None)]:
        folder = exported[target]
        obj = tmp_path / f"{cc}-{target[0].split('/')[1]}-{target[1]}.o"
        subprocess.run([cc, *C_FLAGS, "-O2", "-c", str(folder / "policy.c"), "-I", str(folder), "-o", str(obj)], check=True)
        symbols = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True, check=True).stdout.split()
        undefined = {s for s in symbols if s != "U"}
        # the compilers turn copy loops into memcpy / memset, which a freestanding C library has too
        assert undefined <= {"tanhf", "sqrtf", "expf", "memcpy", "memset", "memmove"}, undefined
        source = (folder / "policy.c").read_text()
        assert "malloc" not in source and "double" not in source


def test_reference_program_agrees_with_the_c_and_onnx_on_one_batch(exported):
    """The export's own numpy evaluation of the program, the C and ONNX: the same function."""
    folder = exported[("propfail/MidFlightAny-v0", None)]
    graph = program_for(_reference("propfail/MidFlightAny-v0", None))
    rng = np.random.default_rng(0)
    obs = np.zeros((5, 26), np.float32)
    obs[:, :6] = rng.normal(size=(5, 6))
    obs[:, 6:15] = np.eye(3, dtype=np.float32).ravel()
    obs[:, 15:18] = rng.normal(size=(5, 3))
    obs[:, 18:22] = 1.2 + 0.1 * rng.normal(size=(5, 4))
    c, o = CPolicy(folder), OnnxPolicy(folder)
    state = np.tile(graph.initial_state, (5, 1))
    for _ in range(3):
        ref, state = graph.run(obs, state)
        a, _ = c.predict(obs)
        b, _ = o.predict(obs)
        assert np.abs(a - ref).max() <= 1e-5 and np.abs(b - ref).max() <= 1e-5
        obs[:, 15:18] += 0.1


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "propfail", "export", *args], capture_output=True, text=True)


def test_cli_writes_the_three_artefacts_and_refuses_bad_input(tmp_path):
    out = tmp_path / "mid"
    done = _cli("propfail/MidFlightOne-v0", "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == str(out)
    readme = (out / "README.md").read_text()
    for needed in ("10 ms (100 Hz)", "`pos`", "f_min", "flash", "RAM", "seed", "propfail_policy_step"):
        assert needed in readme
    cases = [
        (("propfail/Nope-v0", "--out", str(tmp_path / "a")), "Nope-v0"),
        ((str(tmp_path), "--out", str(tmp_path / "b")), "not a policy folder"),
        (("propfail/MidFlightOne-v0", "--out", str(out)), "exists"),
        ((str(Path(propfail.__file__).parent / "policies" / "shipped" / "LoseThree-v0"), "--kind", "lqr", "--out",
          str(tmp_path / "c")), "policy folder"),
        (("propfail/MidFlightOne-v0", "--kind", "lqr", "--out", str(tmp_path / "d")), "lost set"),
        (("propfail/LoseOne-v0", "--kind", "bogus", "--out", str(tmp_path / "e")), "kind"),
    ]
    before = sorted(p.name for p in tmp_path.iterdir())
    for args, needle in cases:
        r = _cli(*args)
        assert r.returncode == 1, (args, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0] and "Traceback" not in r.stderr, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written, no temporary left
    assert _cli("propfail/MidFlightOne-v0", "--out", str(out), "--force").returncode == 0


def test_export_refuses_wrong_argument_types(tmp_path):
    for kwargs, name in (({"target": 3}, "target"), ({"out": 3}, "out"), ({"kind": 1}, "kind"), ({"force": "yes"}, "force")):
        args = {"target": "propfail/LoseOne-v0", "out": tmp_path / "x", **kwargs}
        with pytest.raises(TypeError, match=name):
            export(**args)
    assert not (tmp_path / "x").exists()


def test_kinds_without_a_fixed_function_are_refused_with_their_reason():
    with pytest.raises(ExportError, match="planner"):
        program_for(propfail.load_policy("propfail/LoseThree-v0", kind="planned"))
    with pytest.raises(ExportError, match="IndiController"):
        program_for(IndiController.for_env(gym.make("propfail/MidFlightOne-v0")))


def test_an_export_is_reproducible_byte_for_byte(tmp_path):
    a = export("propfail/LoseThree-v0", tmp_path / "a").out
    b = export("propfail/LoseThree-v0", tmp_path / "b").out
    for name in ("policy.onnx", "policy.h", "policy.c", "README.md", "export.json"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    assert "f_max = 7.6 N" in (a / "README.md").read_text()  # the task's thrust limit, not the paper vehicle's


def test_the_runtimes_refuse_bad_observations_and_keep_their_memory(exported):
    folder = exported[("propfail/LoseOne-v0", None)]
    obs = np.zeros((2, 26), np.float32)
    obs[:, 6:15] = np.eye(3, dtype=np.float32).ravel()
    for runtime in (CPolicy(folder), OnnxPolicy(folder)):
        runtime.predict(obs)
        before = runtime._state.copy()
        for bad, err in ((np.zeros((2, 25), np.float32), ValueError), (np.full((2, 26), np.nan, np.float32), ValueError),
                         (np.array([["a"] * 26] * 2), TypeError), (np.zeros((0, 26), np.float32), ValueError)):
            with pytest.raises(err, match="obs"):
                runtime.predict(bad)
        with pytest.raises(ValueError, match="episode_start"):
            runtime.predict(obs, episode_start=np.ones(3, bool))
        assert np.array_equal(runtime._state, before)
