"""Rendering: rgb_array frames, the human window headless, the vector env's tuple of
frames, and `propfail.cli.animate`. Headless throughout; skipped without pygame-ce."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # human mode must not need a display here
pygame = pytest.importorskip("pygame", reason="rendering needs pygame-ce (pip install 'propfail[render]')")

import propfail  # noqa: E402
from propfail.envs import QuadrocopterEnv, QuadrocopterVectorEnv  # noqa: E402
from propfail.render import _scene  # noqa: E402

IDS = ["propfail/Quadrocopter-v0", "propfail/LoseOne-v0", "propfail/LoseTwo-v0", "propfail/LoseThree-v0"]


def n_colours(frame: np.ndarray) -> int:
    return len(np.unique(frame.reshape(-1, 3), axis=0))


def near(frame: np.ndarray, colour, tol: int = 30) -> int:
    """How many pixels are within `tol` (per channel) of `colour`."""
    return int(np.all(np.abs(frame.astype(int) - np.array(colour)) <= tol, axis=-1).sum())


def hover_action(env) -> np.ndarray:
    v = env.unwrapped.config.vehicle
    f = v.mass * v.gravity / 4.0
    return np.full(4, 2.0 * (f - v.f_min) / (v.f_max - v.f_min) - 1.0, dtype=np.float32)


# ---------------------------------------------------------------- frames


@pytest.mark.parametrize("env_id", IDS)
def test_frame_shape_dtype_not_blank(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert isinstance(frame, np.ndarray)
    assert frame.shape == (480, 480, 3) and frame.dtype == np.uint8
    assert frame.flags.writeable and frame.flags.c_contiguous
    # Sky, ground, grid, vehicle, anti-aliased edges and text: many colours, not one fill.
    assert n_colours(frame) > 200
    assert frame.std() > 10
    # The vehicle's body (dark) is drawn near the centre of the view.
    h, w, _ = frame.shape
    centre = frame[h // 2 - 40 : h // 2 + 40, w // 2 - 40 : w // 2 + 40]
    assert near(centre, _scene.BODY, 12) > 30


def test_render_size():
    env = QuadrocopterEnv(render_mode="rgb_array", render_size=(320, 200))
    env.reset(seed=0)
    assert env.render().shape == (200, 320, 3)
    env = QuadrocopterEnv(render_mode="rgb_array", render_size=96)
    env.reset(seed=0)
    assert env.render().shape == (96, 96, 3)
    for bad in (0, (10, 5000), (1, 2, 3)):
        with pytest.raises(ValueError, match="render_size"):
            QuadrocopterEnv(render_mode="rgb_array", render_size=bad)
    with pytest.raises(TypeError, match="render_size"):
        QuadrocopterEnv(render_mode="rgb_array", render_size="big")


def test_frames_change_with_the_state():
    env = gym.make("propfail/LoseTwo-v0", render_mode="rgb_array")
    env.reset(seed=1)
    f0 = env.render()
    assert np.array_equal(f0, env.render())  # same state, same frame
    for _ in range(60):
        env.step(hover_action(env))
    f1 = env.render()
    changed = np.any(f0 != f1, axis=-1).mean()
    assert changed > 0.01, changed


def test_frames_follow_the_attitude():
    """Same position, two attitudes (set directly in the core): different frames; the readout
    alone (same time, height and yaw rate) cannot make the difference."""
    env = QuadrocopterEnv(render_mode="rgb_array")
    env.reset(seed=0)
    s = env.batch.states()[0].copy()
    s[propfail.STATE["quat"]] = [1.0, 0.0, 0.0, 0.0]
    env.batch.set_state(0, s)
    a = env.render()
    c, sn = np.cos(np.pi / 8), np.sin(np.pi / 8)
    s[propfail.STATE["quat"]] = [c, sn, 0.0, 0.0]  # 45 degrees about x
    env.batch.set_state(0, s)
    b = env.render()
    assert np.any(a != b, axis=-1).sum() > 500


def test_lost_propellers_are_drawn_differently():
    """Same seed and start, propeller 4 lost or not: only the lost one shows the red cross."""
    healthy = QuadrocopterEnv(render_mode="rgb_array")
    lost = QuadrocopterEnv(render_mode="rgb_array", lost=(4,))
    healthy.reset(seed=3)
    obs, _ = lost.reset(seed=3)
    assert obs[propfail.OBS["lost"]][3] == 1.0
    fh, fl = healthy.render(), lost.render()
    assert near(fh, _scene.CROSS, 25) < 5
    assert near(fl, _scene.CROSS, 25) > 40
    # The lost disc is grey: more grey pixels, and no thrust arrow for it (fewer green ones).
    assert near(fl, _scene.LOST, 12) > near(fh, _scene.LOST, 12) + 50
    assert near(fl, _scene.THRUST, 25) < near(fh, _scene.THRUST, 25)


def test_thrust_arrows_scale_with_thrust():
    env = QuadrocopterEnv(render_mode="rgb_array")
    env.reset(seed=0)
    low = hover_action(env) * 0 - 1.0  # f_min
    high = np.ones(4, dtype=np.float32)  # f_max
    s0 = env.batch.states()[0].copy()
    counts = []
    for a in (low, high):
        env.reset(seed=0)
        for _ in range(30):
            env.step(a)
        s = env.batch.states()[0].copy()
        pose = slice(propfail.STATE["pos"].start, propfail.STATE["quat"].stop)
        s[pose] = s0[pose]  # same pose, only the propeller speeds differ
        s[propfail.STATE["rates"]] = 0.0
        env.batch.set_state(0, s)
        counts.append(near(env.render(), _scene.THRUST, 25))
    assert counts[1] > 2 * counts[0] + 50, counts


def test_trail_is_drawn_and_cleared_on_reset():
    env = QuadrocopterEnv(render_mode="rgb_array", lost=(2, 4))
    env.reset(seed=5)
    first = env.render()
    for _ in range(80):
        env.step(np.full(4, -1.0, dtype=np.float32))  # falls: a trail above the vehicle
    frame = env.render()
    top = frame[: frame.shape[0] // 3, frame.shape[1] // 3 :]  # above the vehicle, right of the readout
    assert near(top, _scene.TRAIL_NEW, 30) > 20
    assert near(first, _scene.TRAIL_NEW, 30) == 0
    env.reset(seed=5)
    assert np.array_equal(env.render(), first)


def test_render_without_mode_returns_none():
    env = QuadrocopterEnv()
    env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert env.render() is None


@pytest.mark.parametrize("cls", [QuadrocopterEnv, QuadrocopterVectorEnv])
def test_bad_render_mode_names_it(cls):
    with pytest.raises(ValueError, match=r"render_mode.*rgb_array.*'ansi'"):
        cls(render_mode="ansi")


def test_human_mode_headless():
    env = gym.make("propfail/LoseOne-v0", render_mode="human")
    env.reset(seed=0)
    for _ in range(3):
        env.step(hover_action(env))
    assert env.render() is None
    env.close()


def test_human_window_closed_by_the_user_stays_closed_until_reset():
    env = QuadrocopterEnv(render_mode="human", render_size=64)
    env.reset(seed=0)
    window = env._view._window
    assert window.screen is not None
    pygame.event.post(pygame.event.Event(pygame.QUIT))
    env.step(np.zeros(4, dtype=np.float32))
    assert window.screen is None
    env.step(np.zeros(4, dtype=np.float32))
    assert window.screen is None
    env.reset(seed=1)
    assert window.screen is not None
    env.close()
    assert window.screen is None


@pytest.mark.parametrize("env_id", ["propfail/LoseOne-v0", "propfail/LoseThree-v0"])
def test_check_env_with_rendering(env_id):
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=r".*Box observation space (minimum|maximum) value is -?infinity")
        warnings.filterwarnings("ignore", message=r".*is different from the unwrapped version")
        check_env(gym.make(env_id, render_mode="rgb_array").unwrapped)


def test_core_import_does_not_import_pygame():
    code = (
        "import sys, gymnasium as gym, propfail\n"
        "env = gym.make('propfail/LoseOne-v0'); env.reset(seed=0); env.step(env.action_space.sample())\n"
        "gym.make_vec('propfail/LoseOne-v0', 2).reset(seed=0)\n"
        "assert 'pygame' not in sys.modules, 'pygame imported'\n"
        "import propfail.render\n"
        "assert 'pygame' not in sys.modules, 'pygame imported by propfail.render'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# ---------------------------------------------------------------- vector env


def test_vector_render_is_a_tuple_of_the_first_envs():
    env = gym.make_vec("propfail/LoseTwo-v0", 4, vectorization_mode="vector_entry_point", render_mode="rgb_array")
    env.reset(seed=10)
    frames = env.render()
    assert isinstance(frames, tuple) and len(frames) == 1
    env = gym.make_vec("propfail/LoseTwo-v0", 4, vectorization_mode="vector_entry_point", render_mode="rgb_array",
                       render_envs=3)
    env.reset(seed=10)
    for _ in range(20):
        env.step(np.zeros((4, 4), dtype=np.float32))
    frames = env.render()
    assert isinstance(frames, tuple) and len(frames) == 3
    assert all(f.shape == (480, 480, 3) and f.dtype == np.uint8 for f in frames)
    # Env i seeded with seed + i is the single env seeded with seed + i: so are its frames.
    for i in (0, 2):
        single = gym.make("propfail/LoseTwo-v0", render_mode="rgb_array")
        single.reset(seed=10 + i)
        for _ in range(20):
            single.step(np.zeros(4, dtype=np.float32))
        assert np.array_equal(frames[i], single.render()), i
    assert not np.array_equal(frames[0], frames[1])
    # More than num_envs: all of them.
    env = QuadrocopterVectorEnv(2, render_mode="rgb_array", render_envs=5)
    env.reset(seed=0)
    assert len(env.render()) == 2
    with pytest.raises(ValueError, match="render_envs"):
        QuadrocopterVectorEnv(2, render_mode="rgb_array", render_envs=0)
    for wrong in ("2", 2.0, True):  # a wrong type is a TypeError, whatever else is wrong
        with pytest.raises(TypeError, match="render_envs"):
            QuadrocopterVectorEnv(2, render_mode="rgb_array", render_envs=wrong, wind={"mean": [1, 0, 0]})
    assert QuadrocopterVectorEnv(2).render() is None


@pytest.mark.parametrize("mode", ["next_step", "same_step"])
def test_vector_trail_restarts_with_the_episode(mode):
    """After an autoreset the env's frame is the frame of a fresh episode: no trail from the
    last one."""
    kw = dict(lost=(2, 4), max_episode_steps=40, init_pos_max=0.0, init_tilt_max=0.0, init_rate_max=0.0, init_vel_max=0.0)
    env = QuadrocopterVectorEnv(1, autoreset_mode=mode, render_mode="rgb_array", **kw)
    env.reset(seed=0)
    fresh = env.render()[0]
    a = np.full((1, 4), -1.0, dtype=np.float32)
    for _ in range(39):
        env.step(a)
    assert not np.array_equal(env.render()[0], fresh)
    env.step(a)  # truncated (and reset, with same_step)
    if mode == "next_step":
        env.step(a)  # the reset step
    assert np.array_equal(env.render()[0], fresh)


def test_vector_human_mode_headless():
    env = QuadrocopterVectorEnv(3, render_mode="human", render_envs=2, render_size=64)
    env.reset(seed=0)
    env.step(np.zeros((3, 4), dtype=np.float32))
    assert env.render() is None
    env.close()


# ---------------------------------------------------------------- animate


def test_animate_writes_a_gif(tmp_path, capsys):
    import imageio.v3 as iio

    from propfail.cli import animate

    out = tmp_path / "lqr.gif"
    assert animate.main(["--env-id", "propfail/LoseOne-v0", "--policy", "lqr", "--seconds", "0.5", "--fps", "10",
                         "--size", "64", "--seed", "2", "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip().endswith(str(out))
    frames = iio.imread(out, index=None)
    assert frames.shape[0] == 5 and frames.shape[1:3] == (64, 64)
    assert not np.array_equal(frames[0], frames[-1])  # the clock and the vehicle move
    assert out.stat().st_size < 200_000


def test_readout_values_and_the_animation_key():
    """Readout values in at most four digits; `propfail animate`'s frames add a key at the
    bottom left (and nothing else), the env's frames have none, a frame too small for it
    neither."""
    from propfail.cli import animate
    from propfail.render.view import EnvView

    assert [_scene._fixed(v) for v in (250.0, 99.94, -0.44, 1234.5, float("nan"))] == ["250", "99.9", "-0.4", "1234", "-"]
    env = gym.make("propfail/LoseThree-v0")
    env.reset(seed=0)
    core = env.unwrapped
    plain = EnvView(core.batch, core.config, "rgb_array", size=240)
    keyed = EnvView(core.batch, core.config, "rgb_array", size=240, legend=True)
    a, b = plain.render(), keyed.render()
    rows = np.flatnonzero(np.any(a != b, axis=(1, 2)))
    cols = np.flatnonzero(np.any(a != b, axis=(0, 2)))
    assert rows.size and rows.min() > 240 * 3 // 4 and cols.max() < 240 - 4, (rows.min(), cols.max())
    assert near(b[rows.min():], _scene.THRUST, 25) > near(a[rows.min():], _scene.THRUST, 25)
    frames = animate.episode_frames("propfail/LoseThree-v0", "lqr", seed=0, seconds=0.1, fps=10, size=240)
    assert np.array_equal(frames[0], b)
    small = EnvView(core.batch, core.config, "rgb_array", size=48, legend=True)
    assert np.array_equal(small.render(), EnvView(core.batch, core.config, "rgb_array", size=48).render())


def test_animate_side_by_side_matches_the_single_panels():
    from propfail.cli import animate

    kw = dict(seed=1, seconds=0.3, fps=10, size=48)
    lqr = animate.episode_frames("propfail/LoseTwo-v0", "lqr", label="LQR", **kw)
    assert len(lqr) == 3 and all(f.shape == (48, 48, 3) for f in lqr)
    both = animate.side_by_side([lqr, lqr], gap=2)
    assert len(both) == 3 and both[0].shape == (48, 98, 3)
    assert np.array_equal(both[1][:, :48], lqr[1]) and np.array_equal(both[1][:, 50:], lqr[1])


def test_animate_learned_and_both(tmp_path):
    pytest.importorskip("stable_baselines3", reason="the learned policy needs the train extra")
    from propfail.cli import animate

    out = tmp_path / "both.mp4"
    pytest.importorskip("imageio_ffmpeg", reason="MP4 needs imageio-ffmpeg")
    animate.main(["--env-id", "propfail/LoseThree-v0", "--policy", "both", "--seconds", "0.4", "--fps", "10",
                  "--size", "63", "--out", str(out)])
    import imageio.v3 as iio

    frames = iio.imread(out, plugin="FFMPEG", index=None)
    assert frames.shape == (4, 64, 128, 3)  # two 63 px panels and the 2 px gap, padded to even


def test_animate_rejects_bad_arguments(tmp_path):
    from propfail.cli import animate

    for argv in (["--out", str(tmp_path / "x.avi")], ["--seconds", "0"], ["--fps", "-1"], ["--size", "4"],
                 ["--policy", "pid"], ["--env-id", "propfail/LoseFive-v0"]):
        with pytest.raises(SystemExit):
            animate.main(argv)


def test_animate_reports_a_policy_it_cannot_make(tmp_path, capsys):
    from propfail.cli import animate

    out = tmp_path / "none.gif"
    # The LQR baseline needs a lost set; the healthy vehicle has none.
    rc = animate.main(["--env-id", "propfail/Quadrocopter-v0", "--policy", "lqr", "--seconds", "0.1", "--out", str(out)])
    assert rc == 1 and "lost" in capsys.readouterr().err and not out.exists()


def test_animate_runs_as_a_module(tmp_path):
    out = tmp_path / "m.gif"
    r = subprocess.run([sys.executable, "-m", "propfail.cli.animate", "--env-id", "propfail/LoseOne-v0", "--policy",
                        "lqr", "--seconds", "0.2", "--fps", "10", "--size", "32", "--out", str(out)],
                       check=True, capture_output=True, text=True)
    assert r.stdout.strip() == str(out) and out.is_file()
