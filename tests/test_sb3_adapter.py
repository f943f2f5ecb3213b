"""The Stable-Baselines3 adapter (`propfail.sb3.PropfailVecEnv`) against SB3's contract:
check_env on the single env, same-step reset with each env's own `terminal_observation` and
`TimeLimit.truncated`, and the usual wrappers around a few PPO steps."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import propfail  # noqa: F401  (registers the ids)

sb3 = pytest.importorskip("stable_baselines3")

from gymnasium.vector import AutoresetMode  # noqa: E402
from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize  # noqa: E402

from propfail.envs.vector import QuadrocopterVectorEnv  # noqa: E402
from propfail.sb3 import PropfailVecEnv  # noqa: E402

pytestmark = pytest.mark.train

IDS = ["propfail/LoseOne-v0", "propfail/LoseTwo-v0", "propfail/LoseThree-v0", "propfail/Quadrocopter-v0"]

#: Episodes that end quickly and at different steps in different envs: a start 0.3 m above the
#: ground with random velocities crashes within a few tens of steps (or not, depending on the
#: draw and the actions), and a 30-step limit truncates the survivors.
SHORT = {"start_height": 0.3, "init_vel_max": 1.0, "init_rate_max": 2.0, "max_episode_steps": 30}


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env_single(env_id):
    env = gym.make(env_id).unwrapped
    check_env(env, warn=True, skip_render_check=True)


def test_adapter_spaces_and_seeding_match_single_env():
    venv = PropfailVecEnv("propfail/LoseOne-v0", num_envs=3, seed=7)
    assert venv.num_envs == 3
    assert venv.observation_space.shape == (26,) and venv.action_space.shape == (4,)
    obs = venv.reset()
    assert obs.shape == (3, 26) and obs.dtype == np.float32
    for i in range(3):
        single, _ = gym.make("propfail/LoseOne-v0").reset(seed=7 + i)
        np.testing.assert_array_equal(obs[i], single)


@pytest.mark.parametrize("env_id", ["propfail/LoseOne-v0", "propfail/LoseThree-v0"])
def test_terminal_observation_per_env_matches_same_step_vector_env(env_id):
    n, seed = 8, 3
    adapter = PropfailVecEnv(env_id, num_envs=n, seed=seed, **SHORT)
    ref = QuadrocopterVectorEnv(n, autoreset_mode=AutoresetMode.SAME_STEP, **adapter.env_kwargs)
    obs = adapter.reset()
    ref_obs, _ = ref.reset(seed=seed)
    np.testing.assert_array_equal(obs, ref_obs)
    rng = np.random.default_rng(0)
    ended_terminated = ended_truncated = 0
    done_steps = set()
    for step in range(100):
        actions = rng.uniform(-1, 1, (n, 4)).astype(np.float32)
        obs, rew, dones, infos = adapter.step(actions)
        r_obs, r_rew, r_term, r_trunc, r_info = ref.step(actions)
        np.testing.assert_array_equal(obs, r_obs)  # finished envs already hold the next episode's first obs
        np.testing.assert_allclose(rew, r_rew.astype(np.float32))
        np.testing.assert_array_equal(dones, r_term | r_trunc)
        assert len(infos) == n
        for i in range(n):
            if not dones[i]:
                assert "terminal_observation" not in infos[i] and "TimeLimit.truncated" not in infos[i]
                continue
            done_steps.add(step)
            term_obs = infos[i]["terminal_observation"]
            assert term_obs.shape == (26,) and term_obs.dtype == np.float32
            np.testing.assert_array_equal(term_obs, r_info["final_obs"][i])
            assert not np.array_equal(term_obs, obs[i])
            assert infos[i]["TimeLimit.truncated"] == bool(r_trunc[i] and not r_term[i])
            if r_term[i]:
                ended_terminated += 1
                assert infos[i]["termination"] in propfail.REASONS
                assert infos[i]["termination"] == propfail.REASONS[r_info["final_info"]["termination"][i]]
            else:
                ended_truncated += 1
                assert "termination" not in infos[i]
    # The scenario exercises both ends, at different steps in different envs.
    assert ended_terminated > 0 and ended_truncated > 0
    assert len(done_steps) > 2


def test_truncation_only_episodes():
    venv = PropfailVecEnv("propfail/LoseOne-v0", num_envs=4, seed=0, max_episode_steps=5)
    venv.reset()
    for step in range(5):
        _, _, dones, infos = venv.step(np.zeros((4, 4), dtype=np.float32))
    assert dones.all()
    assert all(info["TimeLimit.truncated"] for info in infos)
    assert all("terminal_observation" in info for info in infos)


def test_vecnormalize_vecmonitor_ppo_steps(tmp_path):
    from stable_baselines3 import PPO

    venv = PropfailVecEnv("propfail/LoseOne-v0", num_envs=4, seed=0, max_episode_steps=20)
    venv = VecNormalize(VecMonitor(venv, filename=str(tmp_path / "m")), norm_obs=True, norm_reward=True)
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu",
                policy_kwargs={"net_arch": [16, 16]})
    model.learn(256)
    assert model.num_timesteps >= 256
    assert len(model.ep_info_buffer) > 0  # VecMonitor saw whole episodes (20 steps each)
    assert all(e["l"] == 20 for e in model.ep_info_buffer)
    assert np.all(np.isfinite(venv.obs_rms.mean)) and venv.obs_rms.count > 256
    lines = (tmp_path / "m.monitor.csv").read_text().splitlines()
    assert len(lines) > 2
    venv.save(str(tmp_path / "vn.pkl"))
    action, _ = model.predict(venv.normalize_obs(venv.get_original_obs()), deterministic=True)
    assert action.shape == (4, 4)


def test_sac_runs_on_adapter():
    from stable_baselines3 import SAC

    venv = VecNormalize(VecMonitor(PropfailVecEnv("propfail/LoseOne-v0", num_envs=2, seed=0, max_episode_steps=10)))
    model = SAC("MlpPolicy", venv, learning_starts=16, batch_size=16, buffer_size=1000, seed=0, device="cpu",
                policy_kwargs={"net_arch": [16, 16]})
    model.learn(64)
    assert model.num_timesteps >= 64
