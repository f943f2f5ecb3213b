"""The networks flown in the core: the feature map equals numpy's bit for bit, the shipped
`network.npz` files are what `model.zip` holds (torch agrees to 1e-5), every shipped network flies
without torch, and a bad or stale weights file is a clear error."""

from __future__ import annotations

import copy
import importlib.util
import os
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import propfail
from propfail import PolicyFolderError
from propfail.policies import POLICY_ROOT
from propfail.policies.features import HistoryFeatures
from propfail.policies.network import NETWORK_FILE, NetworkWeights, model_source, read_network, save_network

# by path: a module named `reference` is also the benchmarks' (benchmarks/reference.py)
_spec = importlib.util.spec_from_file_location("features_numpy", Path(__file__).parent / "reference" / "features_numpy.py")
assert _spec is not None and _spec.loader is not None
_reference = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_reference)
NumpyFeatures = _reference.HistoryFeatures

NETWORK_IDS = sorted(p.name for p in POLICY_ROOT.iterdir() if (p / NETWORK_FILE).is_file() and not p.name.endswith("-robust"))
#: `kind="robust"` folders (`<EnvName>-robust/`), and every shipped network folder.
ROBUST = sorted(p.name for p in POLICY_ROOT.iterdir() if (p / NETWORK_FILE).is_file() and p.name.endswith("-robust"))
FOLDERS = NETWORK_IDS + ROBUST


def _load(name: str):
    """The shipped policy of a folder name (`<EnvName>-robust` is the id's kind "robust")."""
    robust = name.endswith("-robust")
    return propfail.load_policy(f"propfail/{name.removesuffix('-robust')}", kind="robust" if robust else None)
ALL_FEATURES = {"history": 3, "integral_band": 3.0, "integral_limit": 3.0, "clock_max": 3.0, "clock_thrust": 0.3,
                "arrest_point": True, "fine_tau": 0.5}


def _flight(env_id: str, n: int, steps: int, seed: int):
    """Observations and episode starts of `steps` steps of `n` envs under random actions (a
    failure, falls, resets mid-batch)."""
    env = gym.make_vec(env_id, num_envs=n)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    start = np.ones(n, dtype=bool)
    out = []
    for _ in range(steps):
        out.append((obs.copy(), start.copy()))
        obs, _, te, tr, _ = env.step(rng.uniform(-1, 1, (n, 4)).astype(np.float32))
        start = te | tr
    return out


def test_shipped_networks_are_the_ones_expected():
    assert NETWORK_IDS == ["LoseOne-v0", "LoseTwo-v0", "MidFlightAny-v0", "MidFlightOne-Field-v0", "MidFlightOne-v0",
                           "MidFlightOneOrTwo-v0", "MidFlightThree-v0", "MidFlightTwo-Field-v0", "MidFlightTwo-v0", "Successive-v0"]
    assert ROBUST == ["MidFlightOne-v0-robust", "MidFlightTwo-v0-robust"]


@pytest.mark.parametrize("settings", [{}, ALL_FEATURES, {"history": 1, "clock_max": 1.0, "clock_thrust": 2.0}])
@pytest.mark.parametrize("n", [1, 7])
def test_features_equal_numpy_bit_for_bit(settings, n):
    core, ref = HistoryFeatures(100.0, **settings), NumpyFeatures(100.0, **settings)
    flight = _flight("propfail/MidFlightThree-v0", n, 400, seed=n)
    rng = np.random.default_rng(0)
    for k, (obs, start) in enumerate(flight):
        start = start | (rng.random(n) < 0.01)
        np.testing.assert_array_equal(core(obs, episode_start=start), ref(obs, episode_start=start), err_msg=f"step {k}")


def test_features_are_batch_independent():
    flight = _flight("propfail/MidFlightAny-v0", 5, 200, seed=2)
    whole = HistoryFeatures(100.0, **ALL_FEATURES)
    each = [HistoryFeatures(100.0, **ALL_FEATURES) for _ in range(5)]
    for obs, start in flight:
        f = whole(obs, episode_start=start)
        for i in range(5):
            np.testing.assert_array_equal(f[i], each[i](obs[i:i + 1], episode_start=start[i:i + 1])[0])


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_features_copy_with_their_memory(how):
    flight = _flight("propfail/MidFlightThree-v0", 3, 60, seed=4)
    f = HistoryFeatures(100.0, **ALL_FEATURES)
    for obs, start in flight[:30]:
        f(obs, episode_start=start)
    g = pickle.loads(pickle.dumps(f)) if how == "pickle" else copy.deepcopy(f)
    for obs, start in flight[30:]:
        np.testing.assert_array_equal(g(obs, episode_start=start), f(obs, episode_start=start))


def test_core_memory_rejects_bad_numbers_and_keeps_its_own():
    f = propfail._core.control.HistoryFeatures(0.01, 2, arrest_point=True)
    before = f.memory()
    with pytest.raises(ValueError, match="memory"):
        f.set_memory(before[:-1])
    bad = list(before)
    bad[-1] = 0.5  # the fresh flag
    with pytest.raises(ValueError, match="flag"):
        f.set_memory(bad)
    assert f.memory() == before


@pytest.mark.parametrize("kwargs, field", [({"history": 0}, "history"), ({"fine_tau": -1.0}, "fine_tau"),
                                           ({"colour": 1}, "colour"), ({"arrest_point": 1}, "arrest_point")])
def test_core_features_name_bad_settings(kwargs, field):
    with pytest.raises((TypeError, ValueError), match=field):
        propfail._core.control.HistoryFeatures(0.01, 1, **kwargs)


@pytest.mark.parametrize("env_id", FOLDERS)
def test_shipped_network_matches_its_model_zip(env_id):
    folder = POLICY_ROOT / env_id
    assert read_network(folder / NETWORK_FILE).source == model_source(folder / "model.zip"), \
        f"{env_id}: network.npz is stale; re-export with python -m propfail.training.export_network {folder}"


@pytest.mark.parametrize("env_id", ["MidFlightThree-v0", "LoseOne-v0"])
def test_a_policy_flies_the_same_in_any_batch(env_id):
    flight = _flight(f"propfail/{env_id}", 4, 120, seed=5)
    whole = propfail.load_policy(f"propfail/{env_id}")
    each = [propfail.load_policy(f"propfail/{env_id}") for _ in range(4)]
    for obs, start in flight:
        a = whole.predict(obs, episode_start=start)[0]
        for i in range(4):
            np.testing.assert_array_equal(a[i], each[i].predict(obs[i], episode_start=start[i:i + 1])[0])


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_network_policy_copies_with_its_memory(how):
    flight = _flight("propfail/MidFlightThree-v0", 2, 40, seed=6)
    p = propfail.load_policy("propfail/MidFlightThree-v0")
    for obs, start in flight[:20]:
        p.predict(obs, episode_start=start)
    q = pickle.loads(pickle.dumps(p)) if how == "pickle" else copy.deepcopy(p)
    for obs, start in flight[20:]:
        np.testing.assert_array_equal(q.predict(obs, episode_start=start)[0], p.predict(obs, episode_start=start)[0])


def _copy_policy(tmp_path: Path, env_id: str) -> Path:
    dst = tmp_path / env_id
    shutil.copytree(POLICY_ROOT / env_id, dst)
    return dst


def test_a_stale_network_file_is_an_error(tmp_path):
    folder = _copy_policy(tmp_path, "MidFlightOne-v0")
    w = read_network(folder / NETWORK_FILE)
    save_network(folder / NETWORK_FILE, NetworkWeights(w.layers, w.activation, source="0" * 64))
    with pytest.raises(PolicyFolderError, match="another model.zip"):
        propfail.load_policy("propfail/MidFlightOne-v0", path=folder)


@pytest.mark.parametrize("damage, says", [
    (lambda f: f.write_bytes(b"not a zip"), "not a network"),
    (lambda f: np.savez(f, format=np.array(2)), "format"),
    (lambda f: np.savez(f, format=np.array(1), activation=np.array("gelu"), source=np.array(""),
                        weight0=np.zeros((4, 49), np.float32), bias0=np.zeros(4, np.float32)), "activation"),
    (lambda f: np.savez(f, format=np.array(1), activation=np.array("tanh"), source=np.array(""),
                        weight0=np.zeros((4, 49), np.float64), bias0=np.zeros(4, np.float64)), "float32"),
    (lambda f: np.savez(f, format=np.array(1), activation=np.array("tanh"), source=np.array(""),
                        weight0=np.full((4, 49), np.nan, np.float32), bias0=np.zeros(4, np.float32)), "finite"),
])
def test_a_bad_network_file_names_itself(tmp_path, damage, says):
    folder = _copy_policy(tmp_path, "MidFlightOne-v0")
    target = folder / NETWORK_FILE
    damage(target)
    with pytest.raises(PolicyFolderError, match=says) as e:
        read_network(target)
    assert NETWORK_FILE in str(e.value)


def test_a_network_of_the_wrong_size_is_named(tmp_path):
    folder = _copy_policy(tmp_path, "MidFlightOne-v0")
    w = read_network(folder / NETWORK_FILE)
    layers = ((np.zeros((w.layers[0][0].shape[0], 26), np.float32), w.layers[0][1]),) + w.layers[1:]
    save_network(folder / NETWORK_FILE, NetworkWeights(layers, w.activation, w.source))
    with pytest.raises(PolicyFolderError, match=r"network.npz.*inputs of shape \(26,\)"):
        propfail.load_policy("propfail/MidFlightOne-v0", path=folder)


NO_TORCH = """
import sys
for m in ("torch", "stable_baselines3", "sb3_contrib"):
    sys.modules[m] = None
import gymnasium as gym, numpy as np, propfail
for name in sys.argv[1:]:
    env_id = name.removesuffix("-robust")
    p = propfail.load_policy("propfail/" + env_id, kind="robust" if name != env_id else None)
    env = gym.make_vec("propfail/" + env_id, num_envs=3)
    obs, _ = env.reset(seed=0)
    for k in range(50):
        a, _ = p.predict(obs, episode_start=np.full(3, k == 0))
        obs, *_ = env.step(a)
    assert np.isfinite(a).all()
print("flew", len(sys.argv) - 1)
"""


def test_every_shipped_network_flies_without_torch():
    out = subprocess.run([sys.executable, "-c", NO_TORCH, *FOLDERS], capture_output=True, text=True, timeout=300,
                         env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert out.returncode == 0, out.stderr[-2000:]
    assert f"flew {len(FOLDERS)}" in out.stdout


@pytest.mark.train
@pytest.mark.parametrize("env_id", FOLDERS)
def test_core_network_agrees_with_torch(env_id):
    pytest.importorskip("stable_baselines3")
    from propfail.policies.learned import LearnedPolicy

    core = _load(env_id)
    torch_policy = LearnedPolicy(core.model, core.normalizer, core.config, core.path)  # no network: SB3's predict
    assert torch_policy.network is None and core.network is not None
    flight = _flight(f"propfail/{env_id.removesuffix('-robust')}", 4, 300, seed=7)
    worst = 0.0
    for obs, start in flight:
        a = core.predict(obs, episode_start=start)[0]
        b = torch_policy.predict(obs, episode_start=start)[0]
        worst = max(worst, float(np.abs(a - b).max()))
    assert worst <= 1e-5, f"{env_id}: |core - torch| up to {worst}"


@pytest.mark.train
def test_export_writes_the_same_file_again(tmp_path):
    pytest.importorskip("stable_baselines3")
    from propfail.training.export_network import export_network, main

    folder = _copy_policy(tmp_path, "LoseOne-v0")
    before = (folder / NETWORK_FILE).read_bytes()
    (folder / NETWORK_FILE).unlink()
    assert main([str(folder)]) == 0
    assert (folder / NETWORK_FILE).read_bytes() == before
    assert export_network(folder).read_bytes() == before


@pytest.mark.train
def test_sampled_actions_use_the_same_inputs():
    pytest.importorskip("stable_baselines3")
    p = propfail.load_policy("propfail/MidFlightOne-v0")
    obs = _flight("propfail/MidFlightOne-v0", 2, 1, seed=8)[0][0]
    a, _ = p.predict(obs, deterministic=False)
    assert a.shape == (2, 4) and np.isfinite(a).all() and (np.abs(a) <= 1).all()
