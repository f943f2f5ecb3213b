"""propfail.envs.success: the one success rule, and its streaming form (training) agreeing
with the evaluation's (no torch)."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from propfail import OBS
from propfail.policies import LqrPolicy
from propfail.training.evaluation import Scenario, run_scenario, scenario
from propfail.envs.success import ARREST, HOLD, EpisodeStats, SuccessRule, episode_metrics, summarise


def test_rule_by_task_and_bad_numbers():
    assert SuccessRule.for_lost((2, 3, 4)) is ARREST and SuccessRule.for_lost((4,)) is HOLD
    assert SuccessRule.for_lost((2, 4)) is HOLD
    assert HOLD.tail_steps(0.01) == 200 and HOLD.tail_steps(10.0) == 1
    for kw, name in (({"radius": 0.0}, "radius"), ({"radius": math.nan}, "radius"),
                     ({"max_altitude_loss": -1.0}, "max_altitude_loss"), ({"tail_s": math.inf}, "tail_s")):
        with pytest.raises(ValueError, match=name):
            SuccessRule(**kw)


def test_settled_and_recovered_by_name():
    obs = np.zeros((3, 26), dtype=np.float32)
    obs[1, OBS["pos"]] = (0.4, 0.0, 0.3)  # 0.5 m off: not within the radius
    obs[2, OBS["vel"]] = (0.9, 0.0, -0.4)  # descent arrested, drifting under 1 m/s
    np.testing.assert_array_equal(HOLD.settled(obs), [True, False, True])
    np.testing.assert_array_equal(ARREST.settled(obs), [True, True, True])
    obs[2, OBS["vel"]] = (1.0, 0.0, -0.4)
    np.testing.assert_array_equal(ARREST.settled(obs), [True, True, False])
    np.testing.assert_array_equal(ARREST.recovered(obs), [True, True, True])  # |v_z| only


def _stream(rule, log):
    """Feeds a logged batch through EpisodeStats, one step at a time, as the training wrapper does."""
    stats = EpisodeStats(rule, float(log["dt"]))
    stats.start(log["first_obs"])
    alive = log["alive"]
    k_end = alive.shape[0] - np.argmax(alive[::-1], axis=0)  # one past each env's last step
    out = {}
    for k in range(alive.shape[0]):
        dones = k == k_end - 1
        ended = np.flatnonzero(dones)
        done = stats.step(log["obs"][k], dones, {int(i): log["obs"][k, i] for i in ended},
                          {int(i): not log["terminated"][i] for i in ended})
        out.update(done)
    return out


# (durations where the LQR succeeds in some episodes and fails in others)
@pytest.mark.parametrize("name, seconds", [("LoseOne-v0", 8.0), ("LoseThree-v0 r0 20-35", 6.0), ("LoseThree-v0", 3.0)])
def test_streamed_statistics_match_the_evaluation(name, seconds):
    base = scenario(name)
    sc = Scenario(base.name, base.env_id, {**base.env_kwargs, "episode_seconds": seconds}, base.rule)
    import gymnasium as gym

    log = run_scenario(sc, LqrPolicy.for_env(gym.make(sc.env_id, **sc.env_kwargs)), 12, 5)
    m = episode_metrics(sc.rule, log)
    streamed = _stream(sc.rule, log)
    assert sorted(streamed) == list(range(12))
    np.testing.assert_array_equal([streamed[i]["success"] for i in range(12)], m["success"])
    np.testing.assert_allclose([streamed[i]["alt_loss"] for i in range(12)], m["altitude_loss"], atol=1e-4)
    assert m["success"].any() != (name == "LoseThree-v0")  # (from a hover the LQR falls)
    assert not m["success"].all()
    s = summarise(m)
    assert s["episodes"] == 12 and 0.0 <= s["success_rate"] <= 1.0


def test_success_needs_the_whole_tail_and_the_altitude_limit():
    """Three hand-made episodes of 300 steps at 100 Hz: settled throughout; unsettled 1 s before
    the end; settled but 120 m lower (three lost: more than 100 m)."""
    t, n = 300, 3
    obs = np.zeros((t, n, 26), dtype=np.float32)
    obs[200, 1, OBS["vel"]] = (0.0, 0.0, -0.6)
    z = np.full((t, n), 250.0)
    z[:, 2] = 130.0
    log = {"obs": obs, "z": z, "alive": np.ones((t, n), dtype=bool), "terminated": np.zeros(n, dtype=bool),
           "start_z": np.full(n, 250.0), "dt": np.array(0.01)}
    m = episode_metrics(ARREST, log)
    np.testing.assert_array_equal(m["success"], [True, False, False])
    np.testing.assert_allclose(m["altitude_loss"], [0.0, 0.0, 120.0])
    assert m["time_to_recover"][0] == 0.0
    np.testing.assert_array_equal(episode_metrics(HOLD, log)["success"], [True, True, True])  # no limit, no v_z rule
    log["terminated"][0] = True
    assert not episode_metrics(ARREST, log)["success"][0]


def test_metrics_need_no_torch():
    import subprocess

    code = "import sys, propfail.envs.success, propfail.training.evaluation, propfail.policies; print('torch' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip() == "False"


def test_response_delay_of_a_network():
    """The detection of a network: the first step at or after the failure whose action
    differs by more than 0.2 from the unfailed flight's."""
    from propfail.envs.success import response_delay

    dt = 0.01
    a = np.zeros((100, 3, 4), np.float32)
    b = np.zeros((100, 3, 4), np.float32)
    a[:20, 0] = 0.5  # differs before the failure: not a response
    a[33:, 0, 2] = 0.25  # env 0: failure at 0.315 s, first difference > 0.2 at step 33
    a[40:, 1, 1] = 0.15  # env 1: never more than 0.2 apart
    ft = np.array([[np.inf, np.inf, 0.315, np.inf], [0.2, np.inf, np.inf, np.inf], [np.inf] * 4])
    d = response_delay(a, b, ft, dt, np.array([99, 99, 99]))
    assert d[0] == pytest.approx(15.0)
    assert np.isnan(d[1]) and np.isnan(d[2])
    assert np.isnan(response_delay(a, b, ft, dt, np.array([30, 99, 99]))[0])  # the episode ended first


def test_healthy_spin_up():
    from propfail import OBS
    from propfail.envs.success import healthy_spin_up

    obs = np.zeros((50, 3, 26), np.float32)
    obs[10, 0, OBS["rates"].start + 2] = 6.0  # env 0 spins up while healthy
    obs[30, 1, OBS["rates"].start + 2] = -8.0  # env 1 only after its failure at 0.2 s
    alive = np.ones((50, 3), bool)
    ft = np.array([[np.inf] * 4, [0.2, np.inf, np.inf, np.inf], [np.inf] * 4])
    np.testing.assert_array_equal(healthy_spin_up(obs, alive, ft, 0.01), [True, False, False])
