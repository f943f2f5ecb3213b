"""The core's side of the second hardening pass: memory counted and capped (MemoryError, never an
abort), endless failure iterables stop at the limit, fixed randomisation scales apply, a motor
time scale range meets the stiffness limit, failures are permanent, `failures` does not take
`failure_time` and a successive draw needs a gap, seeds in [0, 2**64) never alias, errors name the
field given wrong, a misspelt keyword gets "did you mean", and `BatchEnv.setpoints()`."""

from __future__ import annotations

import inspect
import itertools
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import propfail  # noqa: F401  (registers the envs)
from propfail._core import BatchEnv, EnvConfig
from propfail.envs import QuadrocopterEnv, QuadrocopterVectorEnv
from propfail.render import frame

ONE = "propfail/Quadrocopter-v0"
ROOT = Path(__file__).resolve().parents[1]
#: The issue's configuration: the longest delay lines there are (1e4 physics steps, one a step).
DELAYED = dict(control_hz=1000.0, obs_delay=10.0, action_delay=10.0, episode_seconds=60.0)
WORST = dict(control_hz=10000.0, physics_dt=1e-4, obs_delay=1.0, action_delay=1.0)


# ---------------------------------------------------------------- memory


def test_every_per_env_buffer_is_counted():
    default, delayed = EnvConfig().bytes_per_env(), EnvConfig(**DELAYED).bytes_per_env()
    assert 500 < default < 2000
    # 10,002 kept states of 144 bytes and 10,001 commands of 32: the issue measured 1.76 MB.
    assert 1_760_000 < delayed < 1_770_000
    assert EnvConfig(**WORST).bytes_per_env() == delayed, "the same lines: one substep a control step"
    assert EnvConfig(obs_delay=0.005).bytes_per_env() == default, "shorter than a step: kept in the slot"
    assert (1 << 20) * default <= EnvConfig.max_batch_bytes()


def test_a_batch_beyond_the_memory_cap_is_a_memory_error_before_anything_is_allocated():
    cfg = EnvConfig(**DELAYED)
    n = EnvConfig.max_batch_bytes() // cfg.bytes_per_env() + 1
    with pytest.raises(MemoryError, match=r"num_envs: .*bytes per env.*MAX_BATCH_BYTES"):
        BatchEnv(cfg, n, 0)
    with pytest.raises(MemoryError, match="num_envs"):
        gym.make_vec(ONE, num_envs=n, **DELAYED)
    BatchEnv(cfg, 2, 0)  # below the cap


def test_running_out_of_memory_is_a_memory_error_not_an_abort():
    """The issue's reproducer under a 1.5 GB address-space limit: 2048 envs of 1.76 MB (3.6 GB, below
    the cap) cannot be allocated; the allocation fails as a MemoryError and the process goes on."""
    code = textwrap.dedent(f"""
        import resource
        resource.setrlimit(resource.RLIMIT_AS, (1_500_000_000, 1_500_000_000))
        import gymnasium as gym
        import numpy as np
        import propfail
        try:
            env = gym.make_vec("{ONE}", num_envs=2048, **{DELAYED!r})
            env.reset(seed=0)
            for _ in range(20):
                env.step(np.zeros((2048, 4), dtype=np.float32))
            print("STEPPED")
        except MemoryError as e:
            print("MEMORYERROR", e)
        small = gym.make_vec("{ONE}", num_envs=2, **{DELAYED!r})
        small.reset(seed=0)
        small.step(np.zeros((2, 4), dtype=np.float32))
        print("ALIVE")
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                       env={**os.environ, "RAYON_NUM_THREADS": "2"})
    assert r.returncode == 0, (r.returncode, r.stdout, r.stderr[-2000:])
    assert "MEMORYERROR num_envs" in r.stdout and "ALIVE" in r.stdout, r.stdout


def test_the_documented_memory_figures_are_the_cores():
    text = (ROOT / "docs" / "environments.md").read_text(encoding="utf-8")
    section = text[text.index("## Memory"):]
    numbers = {int(n.replace(",", "")) for n in re.findall(r"(\d[\d,]*) bytes", section)}
    assert EnvConfig().bytes_per_env() in numbers and EnvConfig(**WORST).bytes_per_env() in numbers, numbers
    assert EnvConfig.max_batch_bytes() in numbers


# ---------------------------------------------------------------- failure schedules

EVENT = {"time": 1.0, "propeller": 1, "effectiveness": 0.5}


def test_an_endless_failure_iterable_stops_at_the_limit():
    read = []

    def events():
        for k in itertools.count():
            if k > 20:
                raise AssertionError("read past the limit")
            read.append(k)
            yield dict(EVENT)

    with pytest.raises(ValueError, match="failures: at most 8 events"):
        EnvConfig(failures=events())
    assert len(read) == 9
    with pytest.raises(ValueError, match="failures: at most 8 events"):
        EnvConfig(failures=itertools.repeat(EVENT))
    EnvConfig(failures=iter([EVENT] * 8))


def test_a_failure_is_permanent():
    lose, restore = ({"time": 1.0, "propeller": 4, "effectiveness": 0.0},
                     {"time": 2.0, "propeller": 4, "effectiveness": 1.0})
    with pytest.raises(ValueError, match=r"^failures: a failure is permanent: .* 2\.0 s raises propeller 4"):
        EnvConfig(failures=[lose, restore])
    around = [lose, restore] + [{"time": 3.0, "propeller": p, "effectiveness": 0.0} for p in (1, 2, 3)]
    with pytest.raises(ValueError, match="^failures: "):
        EnvConfig(failures=around)
    with pytest.raises(ValueError, match="permanent"):
        EnvConfig(failures=[{"time": 1.0, "propeller": 2, "effectiveness": 0.2},
                            {"time": 2.0, "propeller": 2, "effectiveness": 0.6}])
    # Lowering it in steps is fine, in time order whatever the listed order.
    cfg = EnvConfig(failures=[{"time": 2.0, "propeller": 2, "effectiveness": 0.0},
                              {"time": 1.0, "propeller": 2, "effectiveness": 0.5}])
    assert cfg.lost == (2,)


def test_info_and_physics_agree_on_an_event_that_changes_nothing():
    env = QuadrocopterEnv(failures=[{"time": 0.05, "propeller": 3, "effectiveness": 1.0},
                                    {"time": 0.1, "propeller": 1, "effectiveness": 0.0}])
    env.reset(seed=0)
    hover = np.zeros(4, dtype=np.float32)
    for _ in range(15):
        _, _, _, _, info = env.step(hover)
    assert info["effectiveness"] == (0.0, 1.0, 1.0, 1.0)
    assert info["failure_time"][0] == pytest.approx(0.1) and info["failure_time"][1:] == (np.inf,) * 3
    assert env.batch.states()[0][13] == 0.0, "the lost propeller stopped"


def test_failures_and_failure_time_together_are_refused():
    with pytest.raises(ValueError, match=r"^failures: .*failure_time = 3\.0 s would be unused"):
        EnvConfig(failures=[{"time": 1.0, "propeller": 1}], failure_time=3.0)
    EnvConfig(failures=[{"time": 1.0, "propeller": 1}], failure_time=0.0)


@pytest.mark.parametrize("case", ["any", "successive"])
def test_a_draw_of_successive_failures_needs_a_gap(case):
    with pytest.raises(ValueError, match="failures: .*'gap'"):
        EnvConfig(failures={"case": case, "time": [0.5, 0.5]} if case == "any" else
                  {"case": case, "time": [0.5, 0.5], "gap": [0.0, 0.0]})
    EnvConfig(failures={"case": case, "time": [0.5, 0.5], "gap": [0.1, 0.2]})


def test_a_draw_without_successive_failures_needs_no_gap():
    EnvConfig(failures={"case": "any-one", "time": [0.5, 0.5]})
    EnvConfig(failures={"case": "any", "time": [0.5, 0.5], "weights": {"successive": 0.0}})


# ---------------------------------------------------------------- randomisation


@pytest.mark.parametrize("sensors", ["ideal", "mocap"])
def test_a_fixed_scale_always_applies(sensors):
    base = QuadrocopterVectorEnv(1, sensors=sensors)
    base.reset(seed=3)
    env = QuadrocopterVectorEnv(1, sensors=sensors, motor_time_scale=5.0, arm_length_scale=1.5, kappa_f_scale=2.0)
    env.reset(seed=3)
    v, v0 = env.batch.vehicles()[0], base.batch.vehicles()[0]
    assert v.sigma_mot == v0.sigma_mot * 5.0 == pytest.approx(0.075)
    assert v.arm_length == v0.arm_length * 1.5
    # The thrust coefficient doubled: the start's thrusts kept by speeds sqrt(2) lower.
    np.testing.assert_array_equal(env.batch.states()[0][13:17], base.batch.states()[0][13:17] / np.sqrt(2.0))


def test_a_motor_time_scale_range_meets_the_stiffness_limit():
    with pytest.raises(ValueError, match=r"^motor_time_scale: lo = 0\.01 .*too stiff"):
        EnvConfig(motor_time_scale=(0.01, 0.02))
    with pytest.raises(ValueError, match="^motor_time_scale: "):
        EnvConfig(motor_time_scale=(0.0, 1.0))
    with pytest.raises(ValueError, match="^motor_time_scale: "):
        EnvConfig(motor_time_scale=0.01)
    with pytest.raises(ValueError, match="^vehicle: "):
        EnvConfig(vehicle={"sigma_mot": 2e-4})
    EnvConfig(motor_time_scale=(0.8, 1.2))
    EnvConfig(motor_time_scale=0.0)  # instant motors


# ---------------------------------------------------------------- seeds


def _first_obs_single(seed):
    env = QuadrocopterEnv(init_pos_max=0.5, init_rate_max=1.0, sensors="mocap")
    return env.reset(seed=seed)[0]


@pytest.mark.parametrize("seed", [2**63 - 2, 2**63, 2**64 - 2])
def test_vector_env_i_is_the_single_env_of_seed_plus_i(seed):
    venv = QuadrocopterVectorEnv(3, init_pos_max=0.5, init_rate_max=1.0, sensors="mocap")
    obs, _ = venv.reset(seed=seed)
    for i in range(3):
        # seed + i wraps modulo 2**64 (the core's documented choice).
        np.testing.assert_array_equal(obs[i], _first_obs_single((seed + i) % 2**64))


def test_seeds_beyond_i64_do_not_alias():
    a, b = _first_obs_single(2**63), _first_obs_single(2**63 + 1)
    c = _first_obs_single(2**64 - 1)
    assert not np.array_equal(a, b) and not np.array_equal(b, c)
    cfg = EnvConfig(init_pos_max=0.5)
    assert not np.array_equal(BatchEnv(cfg, 1, 2**63).reset(), BatchEnv(cfg, 1, 2**64 - 1).reset())
    for bad in (2**64, -1, 2**70):
        with pytest.raises(ValueError, match="seed"):
            BatchEnv(cfg, 1, bad)
        with pytest.raises(ValueError, match="seed"):
            QuadrocopterEnv().reset(seed=bad)


# ---------------------------------------------------------------- errors name the field


def test_errors_name_the_field_given_wrong_with_its_range():
    with pytest.raises(ValueError, match=r"^physics_dt: must be in \(0, control period = 0\.01 s\], got 0\.0"):
        EnvConfig(physics_dt=0.0)
    with pytest.raises(ValueError, match=r"^physics_dt: "):
        EnvConfig(physics_dt=0.0, obs_delay=0.01)
    with pytest.raises(ValueError, match=r"^control_hz: must be finite and in \[0\.001, 10000\.0\] Hz, got 1e-300"):
        EnvConfig(control_hz=1e-300)
    with pytest.raises(ValueError, match=r"^episode_seconds: gives 0\.0 env steps"):
        EnvConfig(episode_seconds=1e-4)
    with pytest.raises(ValueError, match="^max_episode_steps: "):
        EnvConfig(max_episode_steps=0)


def test_a_misspelt_keyword_gets_the_closest_names_first():
    with pytest.raises(TypeError, match=r"^unexpected keyword argument 'contrl_hz' \(did you mean 'control_hz'\?\); known: "):
        EnvConfig(contrl_hz=100.0)
    with pytest.raises(TypeError, match=r"'obs_dealy' \(did you mean 'obs_delay'\?\)"):
        EnvConfig(obs_dealy=0.01)
    with pytest.raises(TypeError, match=r"^unexpected keyword argument 'qqqqqqqqqq'; known: "):
        EnvConfig(qqqqqqqqqq=1)


# ---------------------------------------------------------------- setpoints


def test_batch_env_setpoints_are_the_slots():
    batch = BatchEnv(EnvConfig(setpoint=(1.0, 2.0, 3.0), start_height=3.0), 3, 0)
    sp = batch.setpoints()
    assert sp.shape == (3, 3) and sp.dtype == np.float64
    np.testing.assert_array_equal(sp, [[1.0, 2.0, 3.0]] * 3)
    batch.set_setpoint([0.5, -0.5, 2.5], 1)
    np.testing.assert_array_equal(batch.setpoints()[1], [0.5, -0.5, 2.5])
    np.testing.assert_array_equal(frame.setpoints(batch), batch.setpoints())
    assert "FALLBACK-UNTIL-CORE" not in inspect.getsource(frame)
