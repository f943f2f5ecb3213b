"""One frame of one env, drawn with pygame-ce on an off-screen surface (no display needed).

Camera: a perspective camera at a fixed azimuth and elevation (fixed world-up, no roll) that
follows the vehicle's position at a fixed distance. Primitives of the vehicle are drawn
far-to-near (painter's order by camera depth)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._legend import Legend
from .frame import Snapshot, import_pygame

pygame = import_pygame()
import pygame.gfxdraw  # noqa: E402

SKY = (206, 224, 240)
GROUND = (200, 206, 186)
GRID = (158, 168, 142)
TRAIL_OLD = (150, 200, 200)
TRAIL_NEW = (0, 110, 120)
SETPOINT = (214, 40, 140)
BODY = (40, 44, 52)
ARM = (70, 74, 84)
ARM_FRONT = (190, 70, 70)
PROP = {1: (60, 120, 215), 2: (235, 140, 30), 3: (60, 120, 215), 4: (235, 140, 30)}
LOST = (150, 150, 150)
CROSS = (235, 0, 0)
THRUST = (20, 150, 60)
AXIS = (130, 30, 170)
TEXT = (20, 22, 28)
SHADOW = (150, 156, 138)
PANEL = (255, 255, 255, 150)  # behind the readout and the legend

#: Propeller i's direction in the body frame (1: +x, 2: +y, 3: -x, 4: -y).
ROTOR_DIRS = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])

_NEAR = 0.05
_CIRCLE = np.stack([np.cos(np.linspace(0, 2 * np.pi, 20, endpoint=False)), np.sin(np.linspace(0, 2 * np.pi, 20, endpoint=False))], 1)
_NICE = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0)


def quat_to_rot(q: np.ndarray) -> np.ndarray:
    """Body-to-inertial rotation matrix of the quaternion (w, x, y, z)."""
    n = float(np.dot(q, q))
    if not n > 0.0 or not math.isfinite(n):
        return np.eye(3)
    w, x, y, z = q / math.sqrt(n)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


class Camera:
    """Perspective camera `distance` m from the target, `elevation` above the horizontal, at
    `azimuth` (both degrees; fixed world-up, so the horizon stays level)."""

    def __init__(self, size: tuple[int, int], *, fov_deg: float = 50.0, elevation_deg: float = 28.0,
                 azimuth_deg: float = -60.0, distance: float = 1.6):
        self.w, self.h = size
        self.cx, self.cy = self.w / 2.0, self.h / 2.0
        self.focal = (min(self.w, self.h) / 2.0) / math.tan(math.radians(fov_deg) / 2.0)
        el, az = math.radians(elevation_deg), math.radians(azimuth_deg)
        self.elevation = el
        self.offset = distance * np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        fwd = -self.offset / distance
        right = np.cross(fwd, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, fwd)
        self.basis = np.stack([right, up, fwd])  # rows: camera x (right), y (up), z (depth)
        self.eye = self.offset.copy()
        #: Screen row of the horizon (points at infinity in horizontal directions).
        self.horizon_y = self.cy - self.focal * math.tan(el)

    def follow(self, target: np.ndarray) -> None:
        self.eye = np.asarray(target, dtype=np.float64) + self.offset

    def to_camera(self, pts: np.ndarray) -> np.ndarray:
        return (np.asarray(pts, dtype=np.float64) - self.eye) @ self.basis.T

    def screen(self, cam: np.ndarray) -> np.ndarray:
        """Screen (x, y) of camera-frame points (depth must be positive)."""
        z = cam[..., 2]
        return np.stack([self.cx + self.focal * cam[..., 0] / z, self.cy - self.focal * cam[..., 1] / z], -1)

    def project(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cam = self.to_camera(pts)
        z = np.maximum(cam[..., 2], _NEAR)
        cam = cam.copy()
        cam[..., 2] = z
        return self.screen(cam), z

    def segments(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Screen segments (n, 2, 2) of world segments a -> b clipped at the near plane (the
        ones wholly behind it are dropped)."""
        ca, cb = self.to_camera(a), self.to_camera(b)
        za, zb = ca[:, 2], cb[:, 2]
        keep = (za > _NEAR) | (zb > _NEAR)
        ca, cb, za, zb = ca[keep], cb[keep], za[keep], zb[keep]
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = np.clip((_NEAR - za) / np.where(zb != za, zb - za, 1.0), 0.0, 1.0)[:, None]
            tb = np.clip((_NEAR - zb) / np.where(za != zb, za - zb, 1.0), 0.0, 1.0)[:, None]
        na = np.where((za < _NEAR)[:, None], ca + ta * (cb - ca), ca)
        nb = np.where((zb < _NEAR)[:, None], cb + tb * (ca - cb), cb)
        return np.stack([self.screen(na), self.screen(nb)], 1)


def clip_segments(segs: np.ndarray, x0: float, y0: float, x1: float, y1: float, *, index: bool = False) -> Any:
    """Screen segments (n, 2, 2) clipped to the rectangle [x0, x1] x [y0, y1] (Liang-Barsky);
    the ones outside it are dropped (with `index`, also returns the kept ones' indices)."""
    if len(segs) == 0:
        return (segs, np.zeros(0, dtype=int)) if index else segs
    a = segs[:, 0]
    d = segs[:, 1] - a
    lo = np.zeros(len(segs))
    hi = np.ones(len(segs))
    ok = np.all(np.isfinite(segs.reshape(len(segs), 4)), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        for p, q in ((-d[:, 0], a[:, 0] - x0), (d[:, 0], x1 - a[:, 0]), (-d[:, 1], a[:, 1] - y0), (d[:, 1], y1 - a[:, 1])):
            par = p == 0
            ok &= ~(par & (q < 0))
            r = np.where(par, 0.0, q / np.where(par, 1.0, p))
            lo = np.where(~par & (p < 0), np.maximum(lo, r), lo)
            hi = np.where(~par & (p > 0), np.minimum(hi, r), hi)
    ok &= lo <= hi
    a, d, lo, hi = a[ok], d[ok], lo[ok, None], hi[ok, None]
    out = np.stack([a + lo * d, a + hi * d], 1)
    return (out, np.flatnonzero(ok)) if index else out


def _nice_step(x: float) -> float:
    for s in _NICE:
        if s >= x:
            return s
    return _NICE[-1]


def _mix(a: tuple[int, int, int], b: tuple[int, int, int], t: float) -> tuple[int, int, int]:
    return (int(a[0] + (b[0] - a[0]) * t), int(a[1] + (b[1] - a[1]) * t), int(a[2] + (b[2] - a[2]) * t))


class Scene:
    """Draws frames of one vehicle at `size` (width, height) pixels."""

    def __init__(self, size: tuple[int, int] = (480, 480), *, arm_length: float = 0.17, f_max: float = 3.8,
                 label: str | None = None, distance: float | None = None, legend: bool = False):
        self.w, self.h = int(size[0]), int(size[1])
        self.arm = float(arm_length)
        self.f_max = float(f_max)
        self.label = label
        self.camera = Camera((self.w, self.h), distance=distance if distance is not None else 8.5 * self.arm)
        # 24-bit with R in the lowest byte: the pixel buffer is the RGB frame row by row.
        self.surface = pygame.Surface((self.w, self.h), 0, 24, (0xFF, 0xFF00, 0xFF0000, 0))
        self.px = min(self.w, self.h) / 480.0  # pixel scale of line widths and text
        if not pygame.font.get_init():
            pygame.font.init()
        # pygame's bold default font merges glyphs below ~15 px ("250.0 m" read "2500m"): the
        # text scales with the frame but not below that.
        self.font = pygame.font.Font(None, max(15, int(round(22 * self.px))))
        self.label_font = pygame.font.Font(None, max(15, int(round(28 * self.px))))
        self.line_h = self.font.get_linesize()
        # The readout's columns: name, value right-aligned, unit (no reliance on a space's width).
        f = self.font
        self._name_w = max(f.size(n)[0] for n in ("t", "z", "r", "\u03c9")) + f.size("  ")[0]
        self._value_w = f.size("-888.8")[0]
        self._unit_x = self._name_w + self._value_w + f.size(" ")[0]
        panel_w = max(self._unit_x + f.size("rad/s")[0], f.size("lost  1 2 3")[0]) + 12
        self._panel = pygame.Surface((panel_w, 5 * self.line_h + 8), pygame.SRCALPHA)
        self._panel.fill(PANEL)
        self._label_img = self.label_font.render(label, True, TEXT) if label else None
        self._legend = None
        if legend:
            colours = {"text": TEXT, "thrust": THRUST, "axis": AXIS, "prop13": PROP[1], "prop24": PROP[2], "lost": LOST,
                       "cross": CROSS, "setpoint": SETPOINT}
            legend_font = pygame.font.Font(None, max(15, int(round(18 * self.px))))
            key = Legend(pygame, legend_font, self.px, self.w - 8, colours, self._arrow, PANEL)
            # Left out where it would cover more than a quarter of a small frame.
            if key.surface.get_height() <= 0.25 * self.h and key.surface.get_width() <= self.w - 8:
                self._legend = key

    # ------------------------------------------------------------------ public

    def draw(self, snap: Snapshot, trail: np.ndarray | None = None) -> Any:
        """Draws the frame on `self.surface` and returns it."""
        pos = np.asarray(snap.pos, dtype=np.float64)
        if not np.all(np.isfinite(pos)):
            pos = np.zeros(3)
        cam = self.camera
        cam.follow(pos)
        surf = self.surface
        self._background(surf, pos)
        self._setpoint(surf, np.asarray(snap.setpoint, dtype=np.float64))
        if trail is not None and len(trail) > 1:
            self._trail(surf, trail)
        self._vehicle(surf, snap, pos)
        self._readout(surf, snap, pos)
        if self._legend is not None:
            self._legend.draw(surf)
        return surf

    def frame(self, snap: Snapshot, trail: np.ndarray | None = None) -> np.ndarray:
        """The frame as a (height, width, 3) uint8 array."""
        surf = self.draw(snap, trail)
        if surf.get_bytesize() == 3 and surf.get_masks()[:3] == (0xFF, 0xFF00, 0xFF0000):
            proxy = surf.get_buffer()
            raw = np.frombuffer(proxy, dtype=np.uint8).reshape(self.h, surf.get_pitch())
            out = raw[:, : 3 * self.w].reshape(self.h, self.w, 3).copy()
            del raw, proxy  # unlocks the surface
            return out
        return np.frombuffer(pygame.image.tobytes(surf, "RGB"), dtype=np.uint8).reshape(self.h, self.w, 3).copy()

    # ------------------------------------------------------------------ parts

    def _background(self, surf: Any, pos: np.ndarray) -> None:
        cam = self.camera
        eye_h = float(cam.eye[2])
        if eye_h <= 0.0:
            surf.fill(GROUND)
            return
        surf.fill(SKY)
        hy = int(round(cam.horizon_y))
        if hy < self.h:
            surf.fill(GROUND, pygame.Rect(0, max(hy, 0), self.w, self.h - max(hy, 0)))
        # Grid lines on z = 0 around the point the view's centre ray hits, spaced for the height.
        step = _nice_step(max(1.0, eye_h / 6.0))
        ahead = eye_h / math.tan(cam.elevation)
        fwd_h = cam.basis[2, :2] / max(np.linalg.norm(cam.basis[2, :2]), 1e-9)
        centre = cam.eye[:2] + ahead * fwd_h
        k = 12
        half = k * step
        x0 = math.floor((centre[0] - half) / step) * step
        y0 = math.floor((centre[1] - half) / step) * step
        n = 2 * k + 2
        xs = x0 + step * np.arange(n)
        ys = y0 + step * np.arange(n)
        a = np.concatenate([np.stack([xs, np.full(n, ys[0]), np.zeros(n)], 1), np.stack([np.full(n, xs[0]), ys, np.zeros(n)], 1)])
        b = np.concatenate([np.stack([xs, np.full(n, ys[-1]), np.zeros(n)], 1), np.stack([np.full(n, xs[-1]), ys, np.zeros(n)], 1)])
        segs = clip_segments(cam.segments(a, b), -2.0, max(hy, 0) - 2.0, self.w + 2.0, self.h + 2.0)
        w = max(1, int(round(self.px)))
        for (p, q) in segs:
            pygame.draw.line(surf, GRID, p, q, w)
        # The shadow below the vehicle and a drop line to it, when the ground is near.
        if 0.0 < pos[2] < 40.0 * self.arm:
            (g, d) = cam.project(np.array([[pos[0], pos[1], 0.0]]))
            if d[0] > _NEAR and -50 < g[0, 0] < self.w + 50 and -50 < g[0, 1] < self.h + 50:
                r = max(3, int(self.camera.focal * self.arm / d[0]))
                pygame.draw.ellipse(surf, SHADOW, pygame.Rect(int(g[0, 0] - r), int(g[0, 1] - r * 0.4), 2 * r, int(0.8 * r) + 1))
                (v, _) = cam.project(pos[None])
                pygame.draw.aaline(surf, SHADOW, v[0], g[0], w)

    def _setpoint(self, surf: Any, sp: np.ndarray) -> None:
        if not np.all(np.isfinite(sp)):
            return
        cam = self.camera
        c = cam.to_camera(sp[None])[0]
        if c[2] <= _NEAR:
            return
        (p,) = cam.screen(c[None])
        if not (-20 < p[0] < self.w + 20 and -20 < p[1] < self.h + 20):
            return
        r = max(4, int(min(30 * self.px, cam.focal * 0.35 * self.arm / c[2])))
        w = max(1, int(round(2 * self.px)))
        pygame.draw.circle(surf, SETPOINT, p, r, w)
        pygame.draw.line(surf, SETPOINT, (p[0] - 1.6 * r, p[1]), (p[0] + 1.6 * r, p[1]), w)
        pygame.draw.line(surf, SETPOINT, (p[0], p[1] - 1.6 * r), (p[0], p[1] + 1.6 * r), w)

    def _trail(self, surf: Any, trail: np.ndarray) -> None:
        pts = np.asarray(trail, dtype=np.float64)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if len(pts) > 120:
            idx = np.unique(np.concatenate([np.linspace(0, len(pts) - 1, 120).astype(int), [len(pts) - 1]]))
            pts = pts[idx]
        if len(pts) < 2:
            return
        segs = self.camera.segments(pts[:-1], pts[1:])
        if len(segs) == 0:
            return
        chunks = 6
        w = max(1, int(round(2 * self.px)))
        x0, y0, x1, y1 = -2.0 * self.w, -2.0 * self.h, 3.0 * self.w, 3.0 * self.h
        inside = np.all((segs[..., 0] >= x0) & (segs[..., 0] <= x1) & (segs[..., 1] >= y0) & (segs[..., 1] <= y1), axis=1)
        joined = np.ones(len(segs), dtype=bool)
        joined[1:] = np.all(segs[1:, 0] == segs[:-1, 1], axis=1)
        clipped = kept = None
        bounds = np.linspace(0, len(segs), chunks + 1).astype(int)
        for c in range(chunks):
            lo, hi = bounds[c], bounds[c + 1]
            if hi <= lo:
                continue
            colour = _mix(TRAIL_OLD, TRAIL_NEW, (c + 1) / chunks)
            part = segs[lo:hi]
            if inside[lo:hi].all() and joined[lo + 1 : hi].all():
                pygame.draw.lines(surf, colour, False, np.concatenate([part[:, 0], part[-1:, 1]]), w)
                continue
            # Clipped at the near plane or far off screen: separate lines.
            if clipped is None:
                clipped, kept = clip_segments(segs, x0, y0, x1, y1, index=True)
            for p, q in clipped[(kept >= lo) & (kept < hi)]:
                pygame.draw.line(surf, colour, p, q, w)

    def _arrow(self, surf: Any, a: np.ndarray, b: np.ndarray, colour: tuple[int, int, int], width: int) -> None:
        d = b - a
        length = float(math.hypot(d[0], d[1]))
        if length < 1.0:
            return
        d = d / length
        n = np.array([-d[1], d[0]])
        hl = min(0.4 * length, 11.0 * self.px)
        hw = 0.55 * hl
        base = b - hl * d
        pygame.draw.line(surf, colour, a, base, width)
        pygame.draw.polygon(surf, colour, [b, base + hw * n, base - hw * n])

    def _vehicle(self, surf: Any, snap: Snapshot, pos: np.ndarray) -> None:
        cam = self.camera
        L = self.arm
        R = quat_to_rot(np.asarray(snap.quat, dtype=np.float64))
        ez = R[:, 2]
        rotors = pos + L * ROTOR_DIRS @ R.T
        thrust = np.nan_to_num(np.asarray(snap.thrust, dtype=np.float64))
        lost = np.asarray(snap.lost, dtype=bool)
        prop_r = 0.42 * L
        lift = 0.08 * L
        # World points of all primitives in one projection.
        disc_local = np.concatenate([_CIRCLE, np.zeros((len(_CIRCLE), 1))], 1)  # (20, 3) in the body xy plane
        discs = (rotors + lift * ez)[:, None, :] + prop_r * (disc_local @ R.T)[None]  # (4, 20, 3)
        body = pos + 0.3 * L * (disc_local @ R.T)  # (20, 3)
        tips = rotors + (lift + 2.0 * L * np.clip(thrust / self.f_max, 0.0, 1.5))[:, None] * ez
        omega = R @ np.nan_to_num(np.asarray(snap.rates, dtype=np.float64))
        wn = float(np.linalg.norm(omega))
        axis_pts = np.zeros((2, 3))
        if wn > 0.5:
            u = omega / wn
            axis_pts = np.stack([pos - 1.1 * L * u, pos + 1.9 * L * u])
        allp = np.concatenate([pos[None], rotors, discs.reshape(-1, 3), body, tips, axis_pts])
        cam_pts = cam.to_camera(allp)
        if np.any(cam_pts[:, 2] <= _NEAR):
            return  # the camera follows the vehicle at a fixed distance: only for absurd states
        scr = cam.screen(cam_pts)
        depth = cam_pts[:, 2]
        i_rot, i_disc = 1, 5
        i_body = i_disc + 80
        i_tip = i_body + 20
        i_axis = i_tip + 4
        items: list[tuple[float, Any]] = []
        centre = scr[0]
        for k in range(4):
            rk = scr[i_rot + k]
            colour = ARM_FRONT if k == 0 else ARM
            items.append(((depth[0] + depth[i_rot + k]) / 2, lambda rk=rk, colour=colour: pygame.draw.line(surf, colour, centre, rk, max(2, int(round(5 * self.px))))))
            poly = scr[i_disc + 20 * k : i_disc + 20 * (k + 1)]
            if lost[k]:
                def draw_lost(poly=poly) -> None:
                    ip = [(int(x), int(y)) for x, y in poly]
                    pygame.gfxdraw.filled_polygon(surf, ip, (*LOST, 110))
                    pygame.gfxdraw.aapolygon(surf, ip, (110, 110, 110))
                    w = max(2, int(round(3 * self.px)))
                    pygame.draw.line(surf, CROSS, poly[2], poly[12], w)
                    pygame.draw.line(surf, CROSS, poly[7], poly[17], w)
                items.append((depth[i_rot + k] - lift, draw_lost))
            else:
                def draw_prop(poly=poly, colour=PROP[k + 1]) -> None:
                    ip = [(int(x), int(y)) for x, y in poly]
                    pygame.gfxdraw.filled_polygon(surf, ip, (*colour, 120))
                    pygame.gfxdraw.aapolygon(surf, ip, colour)
                items.append((depth[i_rot + k] - lift, draw_prop))
                if thrust[k] > 1e-3:
                    a, b = scr[i_rot + k], scr[i_tip + k]
                    items.append(((depth[i_rot + k] + depth[i_tip + k]) / 2 - 1e-3,
                                  lambda a=a, b=b: self._arrow(surf, a, b, THRUST, max(2, int(round(3 * self.px))))))
        body_poly = scr[i_body : i_body + 20]
        items.append((depth[0] - 1e-4, lambda: pygame.draw.polygon(surf, BODY, body_poly)))
        if wn > 0.5:
            a, b = scr[i_axis], scr[i_axis + 1]
            items.append(((depth[i_axis] + depth[i_axis + 1]) / 2 - 2e-3, lambda: self._arrow(surf, a, b, AXIS, max(2, int(round(3 * self.px))))))
        items.sort(key=lambda it: -it[0])
        for _, fn in items:
            fn()

    def _readout(self, surf: Any, snap: Snapshot, pos: np.ndarray) -> None:
        surf.blit(self._panel, (4, 4))
        lost = [str(i + 1) for i in range(4) if snap.lost[i]]
        z = float(snap.pos[2])
        rows = [
            ("t", f"{snap.time:.1f}", "s"),
            ("z", _fixed(z), "m"),
            ("r", _fixed(float(snap.rates[2])), "rad/s"),
            ("\u03c9", _fixed(float(np.linalg.norm(snap.rates))), "rad/s"),
        ]
        x, y = 10, 8
        for name, value, unit in rows:
            surf.blit(self.font.render(name, True, TEXT), (x, y))
            img = self.font.render(value, True, TEXT)
            surf.blit(img, (x + self._name_w + self._value_w - img.get_width(), y))
            surf.blit(self.font.render(unit, True, TEXT), (x + self._unit_x, y))
            y += self.line_h
        surf.blit(self.font.render("lost  " + (" ".join(lost) if lost else "none"), True, TEXT), (x, y))
        if self._label_img is not None:
            surf.blit(self._label_img, (self.w - self._label_img.get_width() - 10, 8))


def _fixed(v: float) -> str:
    """A readout value in at most 4 digits: one decimal below 100, none from there on (a fall
    from 250 m reads "250", not "250.0")."""
    if not math.isfinite(v):
        return "-"
    return f"{v:.1f}" if abs(v) < 99.95 else f"{v:.0f}"
