"""The envs' render hooks: a trail per rendered env, snapshots from the core batch, and the
`rgb_array` / `human` outputs. Imports pygame (through `_scene`) only when a view is made."""

from __future__ import annotations

import os
import sys
from typing import Any, Sequence

import numpy as np

from .._layout import STATE
from .frame import TRAIL_SECONDS, Trail, import_pygame, parse_size, snapshots

def _is_macos() -> bool:
    return sys.platform == "darwin"


class _Window:
    """The `human` window (one per view), opened on first use."""

    def __init__(self, fps: float, title: str):
        self.pygame = import_pygame()
        self.fps = fps
        self.title = title
        self.screen: Any = None
        self.clock: Any = None
        #: Closed by the user: `show` does nothing until the next reset.
        self.dismissed = False

    def show(self, surfaces: list[Any]) -> None:
        if self.dismissed:
            return
        pg = self.pygame
        w = sum(s.get_width() for s in surfaces)
        h = max(s.get_height() for s in surfaces)
        if self.screen is None:
            if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or os.environ.get("SDL_VIDEODRIVER")):
                if os.name == "posix" and not _is_macos():
                    # No display: a window that goes nowhere (e.g. check_env's human-mode check in CI).
                    os.environ["SDL_VIDEODRIVER"] = "dummy"
            pg.display.init()
            pg.display.set_caption(self.title)
            self.screen = pg.display.set_mode((w, h))
            self.clock = pg.time.Clock()
        x = 0
        for s in surfaces:
            self.screen.blit(s, (x, 0))
            x += s.get_width()
        for event in pg.event.get():
            if event.type == pg.QUIT:  # the window's close button: stop showing until reset
                self.close()
                self.dismissed = True
                return
        pg.display.flip()
        self.clock.tick(self.fps)

    def close(self) -> None:
        if self.screen is not None:
            self.pygame.display.quit()
            self.screen = None


class VectorView:
    """Renders envs 0..n-1 of a core batch: trails updated on reset and step; `legend`: a key
    to the symbols in each frame (`propfail animate`'s)."""

    def __init__(self, batch: Any, config: Any, mode: str, n: int = 1, *, size: Any = 480, fps: float = 100.0,
                 labels: Sequence[str | None] | None = None, legend: bool = False):
        import_pygame()
        from ._scene import Scene

        self.batch = batch
        self.mode = mode
        self.n = int(n)
        self.width, self.height = parse_size(size)
        f_max = float(config.vehicle.f_max)
        arm = float(config.vehicle.arm_length)
        labels = list(labels) if labels is not None else [None] * self.n
        self.scenes = [Scene((self.width, self.height), arm_length=arm, f_max=f_max, label=labels[i], legend=legend)
                       for i in range(self.n)]
        capacity = int(round(TRAIL_SECONDS * float(config.control_hz))) + 1
        self.trails = [Trail(capacity) for _ in range(self.n)]
        self._window = _Window(fps, "propfail") if mode == "human" else None

    def restore_trails(self, trails: Sequence[Trail]) -> None:
        """Takes over the trails of a copied or unpickled view (one per rendered env, the same
        capacity; anything else leaves this view's own, fresh ones)."""
        trails = list(trails)
        if len(trails) == len(self.trails) and all(isinstance(t, Trail) and t.capacity == o.capacity
                                                   for t, o in zip(trails, self.trails)):
            self.trails = trails

    def _record(self, only: np.ndarray | None = None) -> None:
        states = self.batch.states()
        for i, trail in enumerate(self.trails):
            if only is not None and not only[i]:
                continue
            trail.append(states[i, STATE["pos"]])

    def on_reset(self, mask: np.ndarray | None = None) -> None:
        for i, trail in enumerate(self.trails):
            if mask is None or mask[i]:
                trail.clear()
        self._record(None if mask is None else np.asarray(mask[: self.n], dtype=bool))
        if self._window is not None:
            self._window.dismissed = False
        if self.mode == "human":
            self.render()

    def on_step(self, reset: np.ndarray | None = None) -> None:
        if reset is not None:
            for i, trail in enumerate(self.trails):
                if reset[i]:
                    trail.clear()
        self._record()
        if self.mode == "human":
            self.render()

    def surfaces(self) -> list[Any]:
        snaps = snapshots(self.batch, range(self.n))
        return [scene.draw(snap, trail.points()) for scene, snap, trail in zip(self.scenes, snaps, self.trails)]

    def frames(self) -> tuple[np.ndarray, ...]:
        """One (H, W, 3) uint8 frame per rendered env."""
        snaps = snapshots(self.batch, range(self.n))
        return tuple(scene.frame(snap, trail.points()) for scene, snap, trail in zip(self.scenes, snaps, self.trails))

    def render(self) -> Any:
        if self.mode == "rgb_array":
            return self.frames()
        assert self._window is not None
        self._window.show(self.surfaces())
        return None

    def close(self) -> None:
        if self._window is not None:
            self._window.close()


class EnvView(VectorView):
    """The single env's view: `render()` returns one frame instead of a tuple."""

    def __init__(self, batch: Any, config: Any, mode: str, *, size: Any = 480, fps: float = 100.0, label: str | None = None,
                 legend: bool = False):
        super().__init__(batch, config, mode, 1, size=size, fps=fps, labels=[label], legend=legend)

    def on_reset(self, mask: np.ndarray | None = None) -> None:
        super().on_reset(None)

    def render(self) -> Any:
        if self.mode == "rgb_array":
            return self.frames()[0]
        return super().render()
