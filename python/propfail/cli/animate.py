"""`propfail animate`: an episode (or two side by side) to a GIF or MP4.

    python -m propfail animate --env-id propfail/LoseThree-v0 --policy both \\
        --seconds 4 --fps 15 --size 240 --out figures/spinup_lqr_vs_learned.gif

Each policy flies its own env from the same seed (`--seed`), so with `both` the LQR baseline
(`propfail.baselines.LqrPolicy`) and the shipped learned policy (`propfail.load_policy`, needs
the `train` extra) start from the same state. A frame is drawn every control_hz / fps control
steps; an episode that ends early holds its last frame. Each panel has a readout (time, height,
yaw rate, |omega|, lost propellers) and a key to its arrows and discs. GIF through imageio's pillow plugin,
MP4 (H.264) through imageio-ffmpeg.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import sys
from pathlib import Path
from typing import Any, Sequence

import gymnasium as gym
import numpy as np

from .. import _arguments as arguments
from ..policies import LqrPolicy, load_policy
from ..render.frame import MAX_SIZE, MIN_SIZE
from ..render.view import EnvView

POLICIES = ("lqr", "learned", "both")
LABELS = {"lqr": "LQR", "learned": "learned"}
#: `--fps` at most this (a frame more often than the control rate only repeats one).
MAX_FPS = 120.0
#: `--seconds` x `--fps` at most this many frames (each panel's frames are held in memory).
MAX_FRAMES = 10_000


def _policy(name: str, env_id: str, env: Any) -> Any:
    if name == "lqr":
        return LqrPolicy.for_env(env)
    return load_policy(env_id)


def episode_frames(env_id: str, policy: str, *, seed: int = 0, seconds: float = 4.0, fps: float = 15.0,
                   size: Any = 240, label: str | None = None, env_kwargs: dict[str, Any] | None = None,
                   loaded: Any = None) -> list[np.ndarray]:
    """`round(seconds * fps)` frames of one seeded episode of `env_id` flown by `policy`
    ("lqr" or "learned"; `loaded`: that policy, already loaded); the first frame is the reset
    state."""
    env = gym.make(env_id, **(env_kwargs or {}))
    core: Any = env.unwrapped
    view = EnvView(core.batch, core.config, "rgb_array", size=size, label=label, legend=True)
    pol = loaded if loaded is not None else _policy(policy, env_id, env)
    n_frames = max(1, int(round(seconds * fps)))
    control_hz = float(core.config.control_hz)
    obs, _ = env.reset(seed=seed)
    view.on_reset()
    start = True
    done = False
    frames = [view.render()]
    steps = 0
    while len(frames) < n_frames:
        # Step until the control time reaches the next frame's time.
        target = int(math.floor(len(frames) * control_hz / fps + 1e-9))
        stepped = False
        while not done and steps < target:
            action, _ = pol.predict(obs, episode_start=np.array([start]), deterministic=True)
            start = False
            obs, _, terminated, truncated, _ = env.step(action)
            view.on_step()
            steps += 1
            done = bool(terminated or truncated)
            stepped = True
        frames.append(view.render() if stepped else frames[-1])
    env.close()
    return frames


def side_by_side(panels: Sequence[Sequence[np.ndarray]], gap: int = 2) -> list[np.ndarray]:
    """Frames of several episodes next to each other (same length), with a `gap` px dark bar."""
    out = []
    for frames in zip(*panels):
        h = frames[0].shape[0]
        bar = np.full((h, gap, 3), 40, dtype=np.uint8)
        parts: list[np.ndarray] = []
        for i, f in enumerate(frames):
            if i:
                parts.append(bar)
            parts.append(f)
        out.append(np.concatenate(parts, axis=1))
    return out


def write(path: str | Path, frames: Sequence[np.ndarray], fps: float) -> Path:
    """Writes `frames` to `path` (.gif or .mp4) at `fps` frames per second."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"--out: expected a .gif or .mp4 path, got {str(path)!r}")
    try:
        import imageio.v3 as iio
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError("animate needs imageio: pip install 'propfail[render]'") from exc
    path.parent.mkdir(parents=True, exist_ok=True)
    stack = np.stack(list(frames))
    if suffix == ".gif":
        iio.imwrite(path, stack, extension=".gif", duration=1000.0 / fps, loop=0)
    else:
        h, w = stack.shape[1:3]
        if h % 2 or w % 2:  # H.264 with yuv420p needs even sizes
            stack = np.pad(stack, ((0, 0), (0, h % 2), (0, w % 2), (0, 0)), mode="edge")
        iio.imwrite(path, stack, plugin="FFMPEG", fps=fps, codec="libx264", macro_block_size=2, pixelformat="yuv420p")
    return path


def build_parser(prog: str = "propfail animate") -> argparse.ArgumentParser:
    p = arguments.OneLineParser(prog=prog, description="Render an episode to a GIF or MP4.",
                                epilog="Exit status: 0 done, 2 a bad argument (checked before anything is rendered), 1 a "
                                       "failed run (no policy for the env, a missing extra); the file is written once "
                                       "all frames are drawn.")
    ids = ", ".join(k for k in gym.registry if k.startswith("propfail/"))
    p.add_argument("--env-id", default="propfail/LoseThree-v0", help=f"registered env id (default: %(default)s): {ids}")
    p.add_argument("--policy", choices=POLICIES, default="both", help="lqr, learned, or both side by side (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="reset seed of every env, in [0, 2**63) (default: %(default)s)")
    p.add_argument("--seconds", type=float, default=4.0, help="simulated seconds, > 0 (default: %(default)s)")
    p.add_argument("--fps", type=float, default=15.0,
                   help=f"frames per second of the file, > 0 and <= {MAX_FPS:g}; seconds x fps at most {MAX_FRAMES:,} frames "
                        "(default: %(default)s)")
    p.add_argument("--size", type=int, default=240, help=f"pixels of each square panel, {MIN_SIZE} to {MAX_SIZE} (default: %(default)s)")
    p.add_argument("--out", default="spinup.gif", help="output path, .gif or .mp4 (default: %(default)s)")
    return p


def check_args(args: argparse.Namespace) -> None:
    """Every flag against what it takes (a ValueError starting with the flag's name)."""
    ids = [k for k in gym.registry if k.startswith("propfail/")]
    arguments.choice("--env-id", args.env_id, ids, "env id")
    arguments.seed("--seed", args.seed)
    arguments.number("--seconds", args.seconds, 0.0, low_open=True)
    arguments.number("--fps", args.fps, 0.0, MAX_FPS, low_open=True)
    frames = round(args.seconds * args.fps)
    if frames > MAX_FRAMES:
        raise ValueError(f"--seconds/--fps: {args.seconds:g} s x {args.fps:g} fps is {frames:,} frames; at most {MAX_FRAMES:,}")
    arguments.integer("--size", args.size, MIN_SIZE, MAX_SIZE)
    arguments.output_path("--out", args.out, folder=False, suffixes=(".gif", ".mp4"))


def parse_args(argv: Sequence[str] | None = None, prog: str = "propfail animate") -> argparse.Namespace:
    p = build_parser(prog)
    args = p.parse_args(argv)
    try:
        check_args(args)
    except ValueError as e:
        p.error(str(e))
    return args


def _needs_writer(suffix: str) -> None:
    """An ImportError naming the render extra where the writer of `suffix` is missing."""
    try:
        import imageio.v3  # noqa: F401
    except ImportError:
        raise ImportError("animate needs imageio, which is not installed: pip install \"propfail[render]\"") from None
    if suffix == ".mp4" and importlib.util.find_spec("imageio_ffmpeg") is None:
        raise ImportError("an .mp4 needs imageio-ffmpeg, which is not installed: pip install \"propfail[render]\" "
                          "(or write a .gif)")


def main(argv: Sequence[str] | None = None, prog: str = "propfail animate") -> int:
    """Parses, renders, writes `--out` (through a temporary file beside it); returns the exit
    status. A bad argument exits 2 (one line) before anything is rendered; a learned policy
    that cannot be loaded or a missing extra is an error (one line, status 1) before too."""
    args = parse_args(argv, prog)
    names = ["lqr", "learned"] if args.policy == "both" else [args.policy]
    try:
        _needs_writer(Path(args.out).suffix.lower())
        learned = load_policy(args.env_id) if "learned" in names else None  # (before anything is rendered)
        panels = [
            episode_frames(args.env_id, name, seed=args.seed, seconds=args.seconds, fps=args.fps, size=args.size,
                           label=LABELS[name], loaded=learned if name == "learned" else None)
            for name in names
        ]
    except (ValueError, OSError, ImportError) as exc:  # no policy for this env, a missing extra
        print(f"{prog}: error: {arguments.one_line(exc)}", file=sys.stderr)
        return 1
    frames = side_by_side(panels) if len(panels) > 1 else panels[0]
    with arguments.staged_file(args.out) as tmp:
        write(tmp, frames, args.fps)
    print(Path(args.out))
    return 0


if __name__ == "__main__":
    sys.exit(arguments.guarded(main, "python -m propfail.cli.animate"))
