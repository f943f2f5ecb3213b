"""training/train.py end to end (a subprocess with a tiny budget, as rl-baselines3-zoo's
tests/test_train.py) and the shipped policies against a uniform random policy."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import propfail

pytest.importorskip("stable_baselines3")
yaml = pytest.importorskip("yaml")

from propfail.envs.vector import QuadrocopterVectorEnv  # noqa: E402
from propfail.policies import load_policy, policy_dir  # noqa: E402

pytestmark = pytest.mark.train

REPO = Path(__file__).resolve().parents[1]
TRAIN = REPO / "training" / "train.py"

RUN_FILES = ("config.yml", "args.yml", "command.txt", "model.zip", "vecnormalize.pkl", "vecnormalize.npz", "progress.csv",
             "summary.json")

TINY = {
    "ppo": {"n_steps": 64, "batch_size": 64, "n_epochs": 1, "policy_kwargs": {"net_arch": [16, 16]}, "curriculum": None},
    "sac": {"learning_starts": 128, "batch_size": 32, "buffer_size": 2000, "policy_kwargs": {"net_arch": [16, 16]},
            "curriculum": None},
    "td3": {"learning_starts": 128, "batch_size": 32, "buffer_size": 2000, "policy_kwargs": {"net_arch": [16, 16]},
            "curriculum": None, "noise_type": "normal", "noise_std": 0.1},
    "recurrentppo": {"n_steps": 64, "batch_size": 64, "n_epochs": 1, "policy_kwargs": {"net_arch": [16], "lstm_hidden_size": 8},
                     "curriculum": None},
    # A correction to the LQR, with a two-stage curriculum (the LoseThree recipe in miniature).
    "ppo-residual": {"n_steps": 64, "batch_size": 64, "n_epochs": 1, "policy_kwargs": {"net_arch": [16, 16]},
                     "residual": {"base": "lqr", "scale": 2.0, "penalty": 0.2},
                     "curriculum": [{"fraction": 0.5, "env_kwargs": {"start": "periodic"}},
                                    {"fraction": 0.5, "env_kwargs": {"start_yaw_rate": [0.0, 20.0]}}]},
}


@pytest.mark.parametrize("variant", list(TINY))
def test_train_smoke_subprocess_and_reload(tmp_path, variant):
    algo = variant.split("-")[0]
    out = tmp_path / "run"
    cmd = [
        sys.executable, str(TRAIN), "--env-id", "propfail/LoseOne-v0", "--algo", algo, "--total-steps", "512",
        "--num-envs", "4", "--seed", "3", "--out", str(out), "--params", json.dumps(TINY[variant]),
        "--env-kwargs", json.dumps({"episode_seconds": 0.5}), "--checkpoint-steps", "256", "--no-progress-bar",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=180, cwd=REPO)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    for name in RUN_FILES:
        assert (out / name).is_file(), f"missing {name}"
    assert list(out.glob("*.monitor.csv")) and list(out.glob("events.out.tfevents*"))
    assert list((out / "checkpoints").glob("model_*_steps.zip"))
    assert "--total-steps 512" in (out / "command.txt").read_text()
    assert (out / "command.txt").read_text().startswith("python training/train.py --env-id")  # no machine's path
    assert yaml.safe_load((out / "args.yml").read_text())["hyperparams"] is None  # the package's file, no machine path
    config = yaml.safe_load((out / "config.yml").read_text())
    assert config["algo"] == algo and config["env_id"] == "propfail/LoseOne-v0"
    assert config["env_kwargs"]["episode_seconds"] == 0.5 and config["env_kwargs"]["lost"] == [4]
    assert config["hyperparams"]["batch_size"] == TINY[variant]["batch_size"]
    if "residual" in TINY[variant]:
        assert TINY[variant]["residual"].items() <= config["residual"].items()
        assert "q_axis" in config["residual"]["lqr_options_at_training"]  # the LQR it was trained on
    else:
        assert config["residual"] is None
    assert len(config["stages"]) == len(TINY[variant].get("curriculum") or [None])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["total_env_steps"] == 512 and summary["env_steps_per_s"] > 0 and summary["wall_clock_s"] > 0

    policy = load_policy("propfail/LoseOne-v0", path=out)
    env = gym.make("propfail/LoseOne-v0")
    obs, _ = env.reset(seed=0)
    action, state = policy.predict(obs)
    assert action.shape == (4,) and action.dtype == np.float32
    assert (state is None) == (algo != "recurrentppo")  # an LSTM's state comes back, to be passed on
    assert np.all(np.abs(action) <= 1.0)
    env.step(action)
    batch = np.stack([obs, obs, obs])
    actions, _ = policy.predict(batch, deterministic=True)
    assert actions.shape == (3, 4)
    if config["residual"] is None:
        np.testing.assert_allclose(actions[0], action, atol=1e-6)
    else:
        # The LQR under the correction keeps memory per env: a fresh batch starts afresh.
        assert policy.residual is not None
        policy.reset()
        again, _ = policy.predict(batch, episode_start=np.ones(3, dtype=bool))
        np.testing.assert_allclose(again[1], again[0], atol=1e-6)
    with pytest.raises(ValueError, match="26"):
        policy.predict(np.zeros(25))


def test_train_cmaes_smoke_subprocess_and_reload(tmp_path):
    """The policy search (`--algo cmaes`, two regimes in miniature) writes a run folder that
    `load_policy` turns into a SpinUpPolicy, and `ship` copies what it needs."""
    out = tmp_path / "run"
    params = {"popsize": 4, "episodes": 2, "checkpoint_every": 1,
              "regimes": [{"name": "hover", "below_yaw_rate": 8.0, "generations": 2},
                          {"name": "fast", "generations": 1, "open_loop": False, "init": {"handover_rate_error": 16.0},
                           "env_kwargs": {"start_yaw_rate": [20.0, 35.0]}}]}
    cmd = [sys.executable, str(TRAIN), "--env-id", "propfail/LoseThree-v0", "--algo", "cmaes", "--seed", "3", "--out", str(out),
           "--params", json.dumps(params), "--env-kwargs", json.dumps({"episode_seconds": 1.0}), "--no-progress-bar"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=REPO)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    for name in ("config.yml", "args.yml", "command.txt", "policy.json", "train_log.csv", "summary.json"):
        assert (out / name).is_file(), f"missing {name}"
    assert list((out / "checkpoints").glob("hover_gen*.json"))
    assert list((out / "tb").glob("events.out.tfevents*"))
    log = (out / "train_log.csv").read_text().splitlines()
    assert len(log) == 1 + 2 + 1 and log[1].startswith("hover,0,") and log[3].startswith("fast,0,")
    config = yaml.safe_load((out / "config.yml").read_text())
    assert config["algo"] == "cmaes" and config["env_kwargs"]["episode_seconds"] == 1.0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["total_env_steps"] == (2 + 1) * 4 * 2 * 100 and set(summary["validation"]) == {"hover", "fast"}

    from propfail.policies.spinup.law import SpinUpPolicy

    policy = load_policy("propfail/LoseThree-v0", path=out)
    assert isinstance(policy, SpinUpPolicy) and len(policy.laws) == 2
    env = gym.make("propfail/LoseThree-v0")
    obs, _ = env.reset(seed=0)
    action, _ = policy.predict(obs)
    assert action.shape == (4,) and action[0] == 1.0  # hover law: full thrust first
    from propfail.training import runs

    dest = tmp_path / "shipped"
    runs.ship(out, dest)
    assert sorted(p.name for p in dest.iterdir()) == sorted(runs.SHIPPED_FILES_CMAES)
    with pytest.raises(ValueError, match="trained on"):
        load_policy("propfail/LoseOne-v0", path=dest)


def test_with_handover_flies_as_a_policy_folder_with_that_setting(tmp_path):
    """`LearnedPolicy.with_handover` (the hand-over sweeps) gives bit for bit the policy of a copied
    folder whose config.yml has that hand-over, and the hand-over changes the flight."""
    import dataclasses
    import shutil

    from propfail.training.evaluation import run_scenario, scenario

    if not _shipped("propfail/LoseOne-v0"):
        pytest.skip("no policy shipped for propfail/LoseOne-v0")
    shipped = load_policy("propfail/LoseOne-v0")
    if shipped.residual is None or not shipped.residual.handover:
        pytest.skip("the shipped LoseOne policy has no hand-over")
    h = {"min_yaw_rate": 12.0, "min_up": 0.8, "max_speed": 3.0, "hold_s": 0.5}
    folder = tmp_path / "policy"
    shutil.copytree(policy_dir("propfail/LoseOne-v0"), folder)
    config = yaml.safe_load((folder / "config.yml").read_text())
    config["residual"]["handover"] = h
    (folder / "config.yml").write_text(yaml.safe_dump(config))
    sc = dataclasses.replace(scenario("LoseOne-v0"), env_kwargs={"episode_seconds": 3.0})
    swept = run_scenario(sc, shipped.with_handover(h), 4, 777)["obs"]
    np.testing.assert_array_equal(swept, run_scenario(sc, load_policy(sc.env_id, folder), 4, 777)["obs"])
    assert not np.array_equal(swept, run_scenario(sc, shipped.with_handover(None), 4, 777)["obs"])


def test_load_policy_missing_names_env(tmp_path):
    with pytest.raises(FileNotFoundError, match="propfail/LoseOne-v0"):
        load_policy("propfail/LoseOne-v0", path=tmp_path)
    with pytest.raises(FileNotFoundError, match="propfail/NoSuch-v0"):
        propfail.load_policy("propfail/NoSuch-v0")


# --- shipped policies vs. uniform random -----------------------------------------------------

EPISODES = 3
SEED = 12345


def _rollout(env_id: str, act, **overrides) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """EPISODES seeded episodes in one batch: (returns, survival time s, max altitude loss m)."""
    kwargs = {**gym.spec(env_id).kwargs, **overrides}
    env = QuadrocopterVectorEnv(EPISODES, autoreset_mode="disabled", **kwargs)
    obs, _ = env.reset(seed=SEED)
    alive = np.ones(EPISODES, dtype=bool)
    ret = np.zeros(EPISODES)
    steps = np.zeros(EPISODES)
    alt_loss = np.zeros(EPISODES)
    for _ in range(env.config.max_episode_steps):
        obs, reward, terminated, truncated, _ = env.step(act(obs))
        ret[alive] += reward[alive]
        steps[alive] += 1
        alt_loss[alive] = np.maximum(alt_loss[alive], -obs[alive, 2])
        alive &= ~(terminated | truncated)
        if not alive.any():
            break
    return ret, steps / env.config.control_hz, alt_loss


def _learned_vs_random(env_id: str, **overrides):
    policy = propfail.load_policy(env_id)
    rng = np.random.default_rng(0)
    random = _rollout(env_id, lambda obs: rng.uniform(-1, 1, (len(obs), 4)).astype(np.float32), **overrides)
    first = [True]

    def learned(obs):
        start = np.full(len(obs), first[0])
        first[0] = False
        return policy.predict(obs, episode_start=start)[0]

    return _rollout(env_id, learned, **overrides), random


def _assert_clearly_better_three_lost(learned, random):
    (l_ret, l_time, l_alt), (r_ret, r_time, r_alt) = learned, random
    # Random free-falls from 250 m (~7.2 s); the learned policy must come down clearly slower
    # (or not at all), lose clearly less altitude and earn more.
    assert r_time.mean() < 0.75 * gym.spec("propfail/LoseThree-v0").kwargs["episode_seconds"]
    assert l_time.mean() > 1.3 * r_time.mean(), (l_time, r_time)
    assert np.median(l_alt) < np.median(r_alt) - 25.0, (l_alt, r_alt)
    assert l_ret.mean() > r_ret.mean() + 2.0, (l_ret, r_ret)


def _shipped(env_id: str) -> bool:
    return (policy_dir(env_id) / "config.yml").is_file()


@pytest.mark.parametrize("env_id", ["propfail/LoseOne-v0", "propfail/LoseTwo-v0"])
def test_shipped_policy_beats_random(env_id):
    if not _shipped(env_id):
        pytest.skip(f"no policy shipped for {env_id}")
    (l_ret, l_time, _), (r_ret, r_time, _) = _learned_vs_random(env_id)
    episode_s = gym.spec(env_id).kwargs["episode_seconds"]
    assert r_time.mean() < 0.75 * episode_s  # random crashes within ~1.5 s
    assert l_time.mean() > 0.8 * episode_s, (l_time, r_time)
    assert l_ret.mean() > r_ret.mean() + 0.3 * episode_s, (l_ret, r_ret)


def test_shipped_three_lost_policy_beats_random_when_yawing():
    """Failure while yawing (r0 in 10-20 rad/s), where the shipped policy recovers."""
    if not _shipped("propfail/LoseThree-v0"):
        pytest.skip("no policy shipped for propfail/LoseThree-v0")
    _assert_clearly_better_three_lost(*_learned_vs_random("propfail/LoseThree-v0", start_yaw_rate=(10.0, 20.0)))


def test_shipped_three_lost_policy_beats_random_from_hover():
    """The task's level hover: random falls the full 250 m, the shipped spin-up stops the fall."""
    if not _shipped("propfail/LoseThree-v0"):
        pytest.skip("no policy shipped for propfail/LoseThree-v0")
    learned, random = _learned_vs_random("propfail/LoseThree-v0")
    _assert_clearly_better_three_lost(learned, random)
    assert np.all(learned[1] == gym.spec("propfail/LoseThree-v0").kwargs["episode_seconds"])  # no crash
