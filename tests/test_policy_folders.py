"""Policy folders and `load_policy`: a bad id is a TypeError / ValueError naming `env_id`, an
unknown one a FileNotFoundError listing the ids that ship, every malformed folder one
`PolicyFolderError` naming the folder and the file, a plain install an ImportError saying what to
install, and nothing in a folder (a crafted `vecnormalize.pkl` or `model.zip`, reached through
`PROPFAIL_POLICIES`) runs code. The normalisation statistics are an .npz holding the same numbers
as SB3's pickle, bit for bit."""

from __future__ import annotations

import base64
import json
import pathlib
import pickle
import importlib.util
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import propfail
from propfail.policies import POLICY_ROOT, ObsNormalizer, PolicyFolderError, load_policy, shipped_ids
from propfail.policies.learned import NORM_FILE, NORM_PICKLE, norm_stats, read_norm_stats, save_norm_stats

REPO = Path(__file__).resolve().parents[1]
#: The shipped SB3 folders (the networks) and the shipped policy-search folder.
NETWORKS = sorted(p.name for p in POLICY_ROOT.iterdir() if (p / "model.zip").is_file() and not p.name.endswith("-robust"))
#: The folders of `kind="robust"` (`<EnvName>-robust/`): no ids of their own.
ROBUST = sorted(p.name for p in POLICY_ROOT.iterdir() if (p / "model.zip").is_file() and p.name.endswith("-robust"))
SEARCHED = "LoseThree-v0"


def _sb3():
    return pytest.importorskip("stable_baselines3")


def _copy(tmp_path: Path, name: str = "LoseOne-v0") -> Path:
    """A copy of the shipped folder `name` under `tmp_path/policies/` (a `PROPFAIL_POLICIES` root)."""
    dest = tmp_path / "policies" / name
    shutil.copytree(POLICY_ROOT / name, dest)
    return dest


def _sb3_folder(tmp_path: Path, name: str = "LoseOne-v0") -> Path:
    """`_copy` without the torch-free `network.npz`: a folder that flies through SB3's model."""
    dest = _copy(tmp_path, name)
    (dest / "network.npz").unlink()
    return dest


class _Touch:
    """Unpickling this creates `path` (what a crafted pickle could do instead)."""

    def __init__(self, path: Path):
        self.path = path

    def __reduce__(self):
        return pathlib.Path.touch, (pathlib.Path(self.path),)


def _stats(vn_like_size: int = 26, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)

    class Rms:
        def __init__(self, shape):
            self.mean, self.var, self.count = rng.normal(size=shape), rng.uniform(0.0, 3.0, shape), float(rng.integers(1, 10**7)) + 1e-4

    class Vn:
        obs_rms, ret_rms = Rms((vn_like_size,)), Rms(())
        clip_obs, clip_reward, gamma, epsilon, norm_obs, norm_reward = 10.0, 10.0, 0.99, 1e-8, True, True

    return norm_stats(Vn())


# --- the id ------------------------------------------------------------------------------------

@pytest.mark.parametrize("bad", [None, b"propfail/LoseOne-v0", 3, ["propfail/LoseOne-v0"], Path("propfail/LoseOne-v0")])
def test_an_env_id_that_is_not_a_str_is_a_type_error_naming_it(bad):
    with pytest.raises(TypeError, match="env_id"):
        load_policy(bad)


@pytest.mark.parametrize("bad", ["x" * 5000, "propfail/" + "L" * 300, "", "propfail/..", "propfail/", "propfail/a\0b",
                                 "propfail/a\\b"])
def test_an_env_id_of_no_sane_length_or_folder_is_a_value_error_naming_it(bad):
    with pytest.raises(ValueError, match="env_id"):
        load_policy(bad)


def test_an_unknown_id_lists_the_ids_that_ship(monkeypatch):
    monkeypatch.delenv("PROPFAIL_POLICIES", raising=False)
    with pytest.raises(FileNotFoundError) as e:
        load_policy("propfail/LoseFour-v0")
    msg = str(e.value)
    assert "propfail/LoseFour-v0" in msg and "missing config.yml" not in msg
    for name in [SEARCHED, *NETWORKS]:
        assert f"propfail/{name}" in msg
    assert shipped_ids() == sorted(f"propfail/{p.name}" for p in POLICY_ROOT.iterdir()
                                   if (p / "config.yml").is_file() and not p.name.endswith("-robust"))


def test_an_empty_policies_root_says_so_and_names_the_variable(tmp_path, monkeypatch):
    monkeypatch.setenv("PROPFAIL_POLICIES", str(tmp_path))
    with pytest.raises(FileNotFoundError, match="PROPFAIL_POLICIES") as e:
        load_policy("propfail/LoseOne-v0")
    assert "no policy folder is there" in str(e.value)


def test_a_missing_folder_or_file_stays_a_file_not_found_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="propfail/LoseOne-v0"):
        load_policy("propfail/LoseOne-v0", path=tmp_path / "nowhere")
    folder = _copy(tmp_path)
    (folder / "model.zip").unlink()
    with pytest.raises(FileNotFoundError, match="model.zip"):
        load_policy("propfail/LoseOne-v0", path=folder)
    folder = _copy(tmp_path, "LoseTwo-v0")
    (folder / NORM_FILE).unlink()
    with pytest.raises(FileNotFoundError, match=NORM_FILE):
        load_policy("propfail/LoseTwo-v0", path=folder)


@pytest.mark.parametrize("name, value", [("path", 3), ("allow_pickle", 1), ("allow_pickle", "yes")])
def test_the_other_arguments_are_checked(name, value):
    with pytest.raises(TypeError, match=name):
        load_policy("propfail/LoseThree-v0", **{name: value})


def test_policy_folder_error_is_a_value_error_exported_and_pickles():
    assert propfail.PolicyFolderError is PolicyFolderError and issubclass(PolicyFolderError, ValueError)
    e = PolicyFolderError(Path("/x/A-v0"), "config.yml", "bad")
    assert e.folder == Path("/x/A-v0") and e.file == "config.yml" and str(e) == f"{Path('/x/A-v0') / 'config.yml'}: bad"
    again = pickle.loads(pickle.dumps(e))
    assert (again.folder, again.file, str(again)) == (e.folder, e.file, str(e))


# --- malformed folders -------------------------------------------------------------------------

def _check(err: pytest.ExceptionInfo, folder: Path, file: str) -> str:
    assert err.type is PolicyFolderError, err.value
    assert err.value.folder == folder and err.value.file == file
    msg = str(err.value)
    assert str(folder / file) in msg
    return msg


@pytest.mark.parametrize("text, says", [
    ("- a\n- b\n", "mapping"),                       # a list: was an AttributeError
    ("just a sentence\n", "mapping"),
    ("env_id: [1, 2\nalgo: ppo\n", "line"),          # was a yaml ParserError
    ("a: b: c\n", "line"),
    ("env_id: 3\n", "env_id"),
    ("algo: [ppo]\n", "algo"),
    ("algo: dqn\n", "algo"),
    ("env_id: propfail/LoseOne-v0\nenv_kwargs: [1]\n", "env_kwargs"),
    ("env_id: propfail/LoseOne-v0\nresidual: [1]\n", "residual"),
    ("[" * 5000 + "\n", ""),
])
def test_a_bad_config_yml_is_a_policy_folder_error(tmp_path, text, says):
    folder = tmp_path / "A"
    folder.mkdir()
    (folder / "config.yml").write_text(text)
    with pytest.raises(Exception) as err:
        load_policy("propfail/LoseOne-v0", path=folder)
    assert says in _check(err, folder, "config.yml")


def test_a_config_yml_that_is_not_utf8_is_a_policy_folder_error(tmp_path):
    folder = tmp_path / "A"
    folder.mkdir()
    (folder / "config.yml").write_bytes(b"algo: ppo\n\xff\xfe\x00\x81")
    with pytest.raises(Exception) as err:  # was a UnicodeDecodeError
        load_policy("propfail/LoseOne-v0", path=folder)
    assert "UTF-8" in _check(err, folder, "config.yml")


def test_a_policy_trained_on_another_id_is_a_policy_folder_error(tmp_path):
    folder = _copy(tmp_path, SEARCHED)
    with pytest.raises(Exception) as err:
        load_policy("propfail/LoseOne-v0", path=folder)
    assert "trained on" in _check(err, folder, "config.yml")


def test_a_field_id_takes_the_policies_of_its_nominal_task_and_only_those():
    from propfail.policies.paths import policy_dir

    nominal = policy_dir("propfail/MidFlightOne-v0")
    assert load_policy("propfail/MidFlightOne-Field-v0", path=nominal) is not None
    if not (nominal.parent / "MidFlightOne-Field-v0").is_dir():  # no field folder: the nominal one
        assert policy_dir("propfail/MidFlightOne-Field-v0") == nominal
    with pytest.raises(Exception) as err:
        load_policy("propfail/MidFlightTwo-Field-v0", path=nominal)
    assert "trained on" in _check(err, nominal, "config.yml")


def _policy_json(folder: Path, edit) -> None:
    d = json.loads((folder / "policy.json").read_text())
    (folder / "policy.json").write_text(edit(d) if callable(edit) else edit)


@pytest.mark.parametrize("edit, says", [
    (lambda d: json.dumps({k: v for k, v in d.items() if k != "regimes"}), "regimes"),
    (lambda d: json.dumps({**d, "regimes": [{**r, "law": {k: v for k, v in r["law"].items() if k != "weights"}}
                                            for r in d["regimes"]]}), "weights"),   # was KeyError('weights')
    (lambda d: json.dumps({**d, "regimes": [{**r, "law": {**r["law"], "weights": [float("nan")] * len(r["law"]["weights"])}}
                                            for r in d["regimes"]]}), "finite"),
    (lambda d: json.dumps({**d, "regimes": [{**r, "law": [1, 2]} for r in d["regimes"]]}), "policy.json"),
    (lambda d: json.dumps({**d, "regimes": 5}), "policy.json"),
    (lambda d: json.dumps({**d, "kind": "other"}), "kind"),
    ("{", "line 1"),                                   # was a bare JSONDecodeError
    ("[1, 2]", "JSON object"),
    ("[" * 100000, "deeply"),
])
def test_a_bad_policy_json_is_a_policy_folder_error(tmp_path, edit, says):
    folder = _copy(tmp_path, SEARCHED)
    _policy_json(folder, edit)
    with pytest.raises(Exception) as err:
        load_policy(f"propfail/{SEARCHED}", path=folder)
    assert says in _check(err, folder, "policy.json")


def test_a_policy_json_that_is_not_utf8_is_a_policy_folder_error(tmp_path):
    folder = _copy(tmp_path, SEARCHED)
    (folder / "policy.json").write_bytes(b'{"kind": "\xff"}')
    with pytest.raises(Exception) as err:
        load_policy(f"propfail/{SEARCHED}", path=folder)
    _check(err, folder, "policy.json")


def _zip(path: Path, entries: dict[str, bytes]) -> None:
    with zipfile.ZipFile(path, "w") as z:
        for name, data in entries.items():
            z.writestr(name, data)


def _model_entries(name: str = "LoseOne-v0") -> dict[str, bytes]:
    with zipfile.ZipFile(POLICY_ROOT / name / "model.zip") as z:
        return {n: z.read(n) for n in z.namelist()}


@pytest.mark.parametrize("make, says", [
    (lambda p: p.write_bytes(b"not a zip at all"), "zip"),
    (lambda p: p.write_bytes(b""), "zip"),
    (lambda p: p.write_bytes((POLICY_ROOT / "LoseOne-v0" / "model.zip").read_bytes()[:20000]), "zip"),
    (lambda p: _zip(p, {"policy.pth": b""}), "data"),                       # was AssertionError "No data found"
    (lambda p: _zip(p, {**_model_entries(), "data": b"{not json"}), "JSON"),
    (lambda p: _zip(p, {**_model_entries(), "data": b"\xff\xfe"}), "UTF-8"),
    (lambda p: _zip(p, {**_model_entries(), "data": b"[1]"}), "object"),
    (lambda p: _zip(p, {k: v for k, v in _model_entries().items() if k != "policy.pth"}), "policy.pth"),
    (lambda p: _zip(p, {**_model_entries(), "policy.pth": b"garbage"}), "SB3 cannot load"),
    (lambda p: _zip(p, {**_model_entries(), "data": json.dumps({**json.loads(_model_entries()["data"]),
                                                                  "observation_space": {":serialized:": "!!"}}).encode()}),
     "observation_space"),
    (lambda p: _zip(p, {**_model_entries(), "data": json.dumps({k: v for k, v in json.loads(_model_entries()["data"]).items()
                                                                  if k != "action_space"}).encode()}), "SB3 cannot load"),
    (lambda p: _zip(p, _model_entries("MidFlightOne-v0")), "inputs of shape"),   # another network (49 inputs)
])
def test_a_model_zip_sb3_cannot_read_is_a_policy_folder_error(tmp_path, make, says):
    _sb3()
    folder = _sb3_folder(tmp_path)
    make(folder / "model.zip")
    with pytest.raises(Exception) as err:
        load_policy("propfail/LoseOne-v0", path=folder)
    assert says in _check(err, folder, "model.zip")


def _write_npz(path: Path, **arrays) -> None:
    with open(path, "wb") as f:
        np.savez(f, **arrays)


@pytest.mark.parametrize("edit, says", [
    (lambda s: {**s, "obs_mean": np.full_like(s["obs_mean"], np.nan)}, "finite"),     # NaN statistics: failed inside torch
    (lambda s: {**s, "obs_var": np.where(np.arange(26) == 3, np.inf, s["obs_var"])}, "finite"),
    (lambda s: {**s, "obs_var": -s["obs_var"] - 1.0}, ">= 0"),
    (lambda s: {**s, "obs_mean": s["obs_mean"][:25], "obs_var": s["obs_var"][:25]}, "25 entries"),
    (lambda s: {**s, "obs_mean": s["obs_mean"].reshape(2, 13), "obs_var": s["obs_var"].reshape(2, 13)}, "vector"),
    (lambda s: {**s, "obs_var": s["obs_var"][:20]}, "same length"),
    (lambda s: {**s, "obs_mean": s["obs_mean"].astype(np.float32)}, "float64"),
    (lambda s: {**s, "clip_obs": np.array(0.0)}, "clip_obs"),
    (lambda s: {**s, "clip_obs": np.array(np.nan)}, "clip_obs"),
    (lambda s: {**s, "epsilon": np.array(-1.0)}, "epsilon"),
    (lambda s: {**s, "norm_obs": np.array(1.0)}, "norm_obs"),
    (lambda s: {**s, "format": np.array(2)}, "format"),
    (lambda s: {k: v for k, v in s.items() if k != "obs_var"}, "missing obs_var"),
    (lambda s: {**s, "obs_mean": np.array([object()] * 26, dtype=object)}, "pickle"),
])
def test_bad_normalisation_statistics_are_a_policy_folder_error_at_load(tmp_path, edit, says):
    folder = _copy(tmp_path)
    stats = read_norm_stats(folder / NORM_FILE)
    _write_npz(folder / NORM_FILE, **edit(stats))
    with pytest.raises(Exception) as err:
        load_policy("propfail/LoseOne-v0", path=folder)
    assert says in _check(err, folder, NORM_FILE)


@pytest.mark.parametrize("data", [b"", b"garbage", b"PK\x03\x04" + b"\0" * 40, None])
def test_a_corrupt_npz_is_a_policy_folder_error(tmp_path, data):
    folder = _copy(tmp_path)
    if data is None:
        np.save(folder / NORM_FILE, np.zeros(26))  # an .npy, not an archive
        (folder / (NORM_FILE + ".npy")).replace(folder / NORM_FILE)
    else:
        (folder / NORM_FILE).write_bytes(data)
    with pytest.raises(Exception) as err:
        load_policy("propfail/LoseOne-v0", path=folder)
    _check(err, folder, NORM_FILE)


# --- nothing in a folder runs code -------------------------------------------------------------

@pytest.fixture
def crafted_pickle_folder(tmp_path, monkeypatch):
    """A PROPFAIL_POLICIES root whose LoseOne-v0 folder holds a crafted vecnormalize.pkl (and no
    .npz); unpickling it would create the marker file."""
    folder = _copy(tmp_path)
    (folder / NORM_FILE).unlink(missing_ok=True)
    marker = tmp_path / "pwned"
    (folder / NORM_PICKLE).write_bytes(pickle.dumps(_Touch(marker)))
    monkeypatch.setenv("PROPFAIL_POLICIES", str(tmp_path / "policies"))
    return folder, marker


def test_a_crafted_vecnormalize_pkl_under_propfail_policies_runs_nothing(crafted_pickle_folder):
    folder, marker = crafted_pickle_folder
    with pytest.raises(Exception) as err:
        load_policy("propfail/LoseOne-v0")
    msg = _check(err, folder, NORM_PICKLE)
    assert "allow_pickle=True" in msg and "runs code" in msg
    assert not marker.exists()


def test_allow_pickle_does_unpickle_as_documented(crafted_pickle_folder):
    """`allow_pickle=True` is what lets a pickle run: the marker appears (and the file, not being
    a VecNormalize, is still a PolicyFolderError)."""
    folder, marker = crafted_pickle_folder
    with pytest.raises(Exception) as err:
        load_policy("propfail/LoseOne-v0", allow_pickle=True)
    _check(err, folder, NORM_PICKLE)
    assert marker.exists()


@pytest.mark.parametrize("allow", [False, True])
@pytest.mark.parametrize("data, says", [(b"", "EOFError"), (b"garbage", "UnpicklingError"), (pickle.dumps({"a": 1}), "obs_rms")])
def test_a_bad_pickle_is_a_policy_folder_error(tmp_path, data, says, allow):
    folder = _copy(tmp_path)
    (folder / NORM_FILE).unlink(missing_ok=True)
    (folder / NORM_PICKLE).write_bytes(data)
    with pytest.raises(Exception) as err:  # were EOFError, UnpicklingError, AttributeError
        load_policy("propfail/LoseOne-v0", path=folder, **({"allow_pickle": True} if allow else {}))
    assert (says if allow else "allow_pickle=True") in _check(err, folder, NORM_PICKLE)


def _crafted_model(path: Path, marker: Path, key: str) -> None:
    entries = _model_entries()
    data = json.loads(entries["data"])
    data[key] = {":type:": "<class 'gymnasium.spaces.box.Box'>",
                 ":serialized:": base64.b64encode(pickle.dumps(_Touch(marker))).decode()}
    _zip(path, {**entries, "data": json.dumps(data).encode()})


def test_sb3_itself_runs_code_from_a_crafted_model_zip(tmp_path):
    """The threat `propfail.policies.sb3_model` guards against: SB3's own `PPO.load` unpickles
    the cloudpickled entries of `data`."""
    sb3 = _sb3()
    marker = tmp_path / "pwned"
    _crafted_model(tmp_path / "model.zip", marker, "observation_space")
    try:
        sb3.PPO.load(str(tmp_path / "model.zip"), device="cpu")
    except Exception:
        pass
    assert marker.exists()


@pytest.mark.parametrize("key", ["observation_space", "policy_class", "policy_kwargs", "an_entry_of_its_own"])
def test_a_crafted_model_zip_runs_nothing_and_is_a_policy_folder_error(tmp_path, monkeypatch, key):
    _sb3()
    folder = _sb3_folder(tmp_path)
    marker = tmp_path / "pwned"
    _crafted_model(folder / "model.zip", marker, key)
    monkeypatch.setenv("PROPFAIL_POLICIES", str(tmp_path / "policies"))
    with pytest.raises(Exception) as err:
        load_policy("propfail/LoseOne-v0")
    assert key in _check(err, folder, "model.zip") and "running code" in str(err.value)
    assert not marker.exists()


def test_a_crafted_model_zip_beside_network_npz_runs_nothing(tmp_path, monkeypatch):
    """The torch-free path reads only the hash of model.zip's state dict; the model itself (its
    crafted `data`) is read, through the allowlisting unpickler, only when something asks for it."""
    folder = _copy(tmp_path)
    marker = tmp_path / "pwned"
    _crafted_model(folder / "model.zip", marker, "observation_space")
    policy = load_policy("propfail/LoseOne-v0", path=folder)
    policy.predict(np.zeros(26, dtype=np.float32))
    assert not marker.exists()
    if importlib.util.find_spec("stable_baselines3") is not None:
        with pytest.raises(PolicyFolderError, match="running code"):
            policy.model
        assert not marker.exists()


@pytest.mark.parametrize("key", ["lr_schedule", "clip_range", "ep_info_buffer", "_last_obs"])
def test_a_crafted_training_only_entry_is_replaced_and_runs_nothing(tmp_path, key):
    _sb3()
    folder = _copy(tmp_path)
    marker = tmp_path / "pwned"
    _crafted_model(folder / "model.zip", marker, key)
    policy = load_policy("propfail/LoseOne-v0", path=folder)
    assert not marker.exists()
    import gymnasium as gym

    obs = np.stack([gym.make("propfail/LoseOne-v0").reset(seed=s)[0] for s in range(3)])
    shipped = load_policy("propfail/LoseOne-v0")
    np.testing.assert_array_equal(policy.predict(obs, episode_start=np.ones(3, bool))[0],
                                  shipped.predict(obs, episode_start=np.ones(3, bool))[0])


def test_a_crafted_env_entry_is_not_made(tmp_path):
    """A stored `env` (an id SB3 would `gym.make`, importing a module named in it) is dropped."""
    _sb3()
    folder = _copy(tmp_path)
    entries = _model_entries()
    data = {**json.loads(entries["data"]), "env": "no_such_module_here:Evil-v0"}
    _zip(folder / "model.zip", {**entries, "data": json.dumps(data).encode()})
    assert load_policy("propfail/LoseOne-v0", path=folder) is not None


# --- the statistics without pickle -------------------------------------------------------------

def test_the_npz_round_trips_a_vecnormalize_bit_for_bit(tmp_path):
    """SB3's VecNormalize (its statistics set to random numbers) saved both ways: the same arrays
    back, and the same normalised observations from the pickle and from the .npz."""
    _sb3()
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    class Env(gym.Env):
        observation_space = gym.spaces.Box(-np.inf, np.inf, (26,), np.float32)
        action_space = gym.spaces.Box(-1.0, 1.0, (4,), np.float32)

    rng = np.random.default_rng(7)
    vn = VecNormalize(DummyVecEnv([Env]), clip_obs=5.0, epsilon=1e-6)
    vn.obs_rms.mean, vn.obs_rms.var, vn.obs_rms.count = rng.normal(size=26), rng.uniform(0, 4, 26), 12345.678
    vn.ret_rms.mean, vn.ret_rms.var = np.float64(rng.normal()), np.float64(rng.uniform())
    vn.save(str(tmp_path / NORM_PICKLE))
    stats = norm_stats(vn)
    save_norm_stats(tmp_path / NORM_FILE, stats)
    back = read_norm_stats(tmp_path / NORM_FILE)
    assert sorted(back) == sorted(stats)
    for k in stats:
        assert back[k].dtype == stats[k].dtype and back[k].tobytes() == stats[k].tobytes(), k
    assert back["obs_mean"].tobytes() == np.asarray(vn.obs_rms.mean, np.float64).tobytes()
    a = ObsNormalizer.from_pickle(tmp_path / NORM_PICKLE, allow_pickle=True)
    b = ObsNormalizer.from_npz(tmp_path / NORM_FILE)
    x = rng.normal(size=(500, 26)) * 10
    assert a(x).tobytes() == b(x).tobytes() == vn.normalize_obs(x).astype(np.float32).tobytes()
    first = (tmp_path / NORM_FILE).read_bytes()
    save_norm_stats(tmp_path / NORM_FILE, stats)
    assert (tmp_path / NORM_FILE).read_bytes() == first  # byte for byte the same file


def test_from_pickle_needs_allow_pickle(tmp_path):
    (tmp_path / NORM_PICKLE).write_bytes(pickle.dumps(_Touch(tmp_path / "pwned")))
    with pytest.raises(PolicyFolderError, match="allow_pickle"):
        ObsNormalizer.from_pickle(tmp_path / NORM_PICKLE)
    with pytest.raises(PolicyFolderError, match="allow_pickle"):
        ObsNormalizer.from_pickle(tmp_path / NORM_PICKLE, allow_pickle=1)
    assert not (tmp_path / "pwned").exists()


def test_save_norm_stats_refuses_what_would_not_load(tmp_path):
    stats = _stats()
    with pytest.raises(PolicyFolderError, match="finite"):
        save_norm_stats(tmp_path / NORM_FILE, {**stats, "obs_var": np.full(26, np.nan)})
    assert not (tmp_path / NORM_FILE).exists()


@pytest.mark.parametrize("kwargs, error", [
    ({"mean": np.zeros(3), "var": np.ones(2)}, ValueError), ({"mean": [0.0] * 3, "var": np.ones(3)}, TypeError),
    ({"mean": np.zeros(3), "var": np.array([1.0, np.nan, 1.0])}, ValueError), ({"mean": np.zeros(3), "var": -np.ones(3)}, ValueError),
    ({"mean": np.zeros(3), "var": np.zeros(3), "epsilon": 0.0}, ValueError), ({"mean": np.zeros(3), "var": np.ones(3), "clip_obs": -1.0}, ValueError),
    ({"mean": np.zeros(3), "var": np.ones(3), "clip_obs": "10"}, TypeError), ({"mean": np.zeros(3), "var": np.ones(3), "enabled": 1}, TypeError),
])
def test_obs_normalizer_checks_its_numbers(kwargs, error):
    with pytest.raises(error):
        ObsNormalizer(**{"clip_obs": 10.0, "epsilon": 1e-8, **kwargs})


def test_every_shipped_network_ships_npz_statistics_and_no_pickle():
    assert NETWORKS
    pickles = sorted(str(p.relative_to(POLICY_ROOT)) for p in POLICY_ROOT.rglob("*.pkl"))
    assert pickles == [], "the wheel must carry no pickle"
    for name in NETWORKS + ROBUST:
        stats = read_norm_stats(POLICY_ROOT / name / NORM_FILE)
        assert np.isfinite(stats["obs_mean"]).all() and (stats["obs_var"] >= 0).all()


@pytest.mark.parametrize("name", NETWORKS + ROBUST)
def test_every_shipped_network_loads_its_statistics_without_pickle(name, monkeypatch):
    _sb3()
    monkeypatch.delenv("PROPFAIL_POLICIES", raising=False)
    monkeypatch.setattr(pickle, "load", lambda *a, **k: pytest.fail("pickle.load called"))
    robust = name.endswith("-robust")
    policy = load_policy(f"propfail/{name.removesuffix('-robust')}", kind="robust" if robust else None)
    assert policy.normalizer.size == policy.model.observation_space.shape[0]


def test_ship_writes_npz_from_the_runs_pickle(tmp_path):
    """`ship` on a run folder that has only SB3's pickle converts it: the shipped folder holds the
    same statistics as an .npz, no pickle, and flies as the run does."""
    _sb3()
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from propfail.training import runs

    run = _copy(tmp_path)
    stats = read_norm_stats(run / NORM_FILE)

    class Env(gym.Env):
        observation_space = gym.spaces.Box(-np.inf, np.inf, (26,), np.float32)
        action_space = gym.spaces.Box(-1.0, 1.0, (4,), np.float32)

    vn = VecNormalize(DummyVecEnv([Env]), clip_obs=float(stats["clip_obs"]), epsilon=float(stats["epsilon"]))
    vn.obs_rms.mean, vn.obs_rms.var = stats["obs_mean"].copy(), stats["obs_var"].copy()
    vn.save(str(run / NORM_PICKLE))
    (run / NORM_FILE).unlink()
    (run / "progress.csv").write_text("time/total_timesteps,rollout/ep_rew_mean\n8192,1.0\n")
    dest = runs.ship(run, tmp_path / "shipped")
    assert sorted(p.name for p in dest.iterdir()) == sorted([*runs.SHIPPED_FILES, "network.npz"])  # the weights the core flies too
    assert not (run / NORM_FILE).exists()  # the run folder is left as it was
    shipped = read_norm_stats(dest / NORM_FILE)
    assert shipped["obs_mean"].tobytes() == stats["obs_mean"].tobytes() and shipped["obs_var"].tobytes() == stats["obs_var"].tobytes()
    a = load_policy("propfail/LoseOne-v0", path=dest)
    b = load_policy("propfail/LoseOne-v0")
    x = np.random.default_rng(0).normal(size=(100, 26))
    assert a.normalizer(x).tobytes() == b.normalizer(x).tobytes()


# --- a plain install ---------------------------------------------------------------------------

@pytest.mark.parametrize("blocked", ["stable_baselines3", "torch"])
def test_without_the_train_extra_only_a_folder_without_network_npz_says_what_to_install(blocked, tmp_path):
    run = tmp_path / "LoseOne-v0"
    shutil.copytree(POLICY_ROOT / "LoseOne-v0", run)
    (run / "network.npz").unlink()  # a run folder of an SB3 policy that has no torch-free export
    code = (f"import sys; sys.modules[{blocked!r}] = None\n"
            "import propfail\n"
            "try:\n"
            f"    propfail.load_policy('propfail/LoseOne-v0', path={str(run)!r})\n"
            "except ImportError as e:\n"
            "    print('ImportError:', e)\n"
            "print(type(propfail.load_policy('propfail/LoseOne-v0')).__name__)\n"
            "print(type(propfail.load_policy('propfail/LoseThree-v0')).__name__)\n")
    env = {k: v for k, v in __import__("os").environ.items() if k != "PROPFAIL_POLICIES"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env, cwd=REPO)
    assert out.returncode == 0, out.stderr
    assert 'ImportError:' in out.stdout and 'pip install "propfail[train]"' in out.stdout, out.stdout
    # the shipped network flies from network.npz, the spin-up law needs no extra
    assert out.stdout.split()[-2:] == ["LearnedPolicy", "SpinUpPolicy"], out.stdout


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_models_sb3_saves_load_through_the_safe_path_as_with_sb3(tmp_path, algo):
    """A PPO with a learning-rate closure (cloudpickled code, replaced) and a SAC with action
    noise and a train frequency (allowlisted) predict exactly as SB3's own `load` makes them."""
    sb3 = _sb3()
    import gymnasium as gym
    from stable_baselines3.common.noise import NormalActionNoise

    from propfail.policies.sb3_model import load_model, safe_custom_objects

    env = gym.make("Pendulum-v1")
    if algo == "ppo":
        model = sb3.PPO("MlpPolicy", env, n_steps=64, batch_size=64, learning_rate=lambda p: 3e-4 * p, seed=0)
    else:
        model = sb3.SAC("MlpPolicy", env, buffer_size=100, learning_starts=10, seed=0,
                        action_noise=NormalActionNoise(np.zeros(1), np.ones(1)))
    model.learn(64)
    model.save(str(tmp_path / "model.zip"))
    custom = safe_custom_objects(tmp_path / "model.zip")
    if algo == "ppo":
        assert custom["learning_rate"] == 0.0 and custom["lr_schedule"] is None  # the closures
    else:
        assert type(custom["action_noise"]).__name__ == "NormalActionNoise" and custom["train_freq"].frequency == 1
    ours = load_model(tmp_path / "model.zip", algo)
    theirs = getattr(sb3, algo.upper()).load(str(tmp_path / "model.zip"), device="cpu")
    obs = np.random.default_rng(0).normal(size=(16, 3)).astype(np.float32)
    np.testing.assert_array_equal(ours.predict(obs, deterministic=True)[0], theirs.predict(obs, deterministic=True)[0])


@pytest.mark.parametrize("key", ["obs_count", "ret_mean", "ret_var", "ret_count", "gamma", "clip_reward"])
def test_the_return_statistics_are_checked_too(tmp_path, key):
    """What continuing a run reads (`--trained-agent`) must be numbers as well."""
    with pytest.raises(PolicyFolderError, match=key):
        save_norm_stats(tmp_path / NORM_FILE, {**_stats(), key: np.array(np.nan)})
