"""The key to a frame's symbols (`Scene(legend=True)`, as `propfail animate` draws): what the
arrows and discs are. Drawn in the scene's own colours and shapes, flowed into as many rows as
the width needs, at the frame's bottom left."""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

#: (symbol, text) in the order shown; the symbols are drawn by `Legend._symbol`.
ENTRIES = (("thrust", "thrust"), ("axis", "spin axis"), ("prop", "propeller"), ("lost", "lost"), ("setpoint", "setpoint"))


class Legend:
    """A pre-rendered key of `width` pixels at most, blitted each frame by `draw`."""

    def __init__(self, pygame: Any, font: Any, px: float, width: int, colours: dict[str, Any],
                 arrow: Callable[[Any, np.ndarray, np.ndarray, Any, int], None], background: tuple[int, int, int, int]):
        self.pg = pygame
        self.colours = colours
        self.px = px
        icon = max(10, int(round(0.85 * font.get_height())))
        gap, pad = max(4, int(round(10 * px))), 4
        items = [(kind, font.render(text, True, colours["text"])) for kind, text in ENTRIES]
        rows: list[list[tuple[str, Any]]] = [[]]
        x = pad
        for kind, img in items:
            w = icon + 3 + img.get_width()
            if rows[-1] and x + w > width - pad:
                rows.append([])
                x = pad
            rows[-1].append((kind, img))
            x += w + gap
        line = max(icon, font.get_height())
        used = max(pad + sum(icon + 3 + img.get_width() for _, img in row) + gap * (len(row) - 1) + pad for row in rows)
        self.surface = pygame.Surface((min(width, used), len(rows) * line + 2 * pad - 2), pygame.SRCALPHA)
        self.surface.fill(background)
        y = pad
        for row in rows:
            x = pad
            for kind, img in row:
                self._symbol(kind, pygame.Rect(x, y + (line - icon) // 2, icon, icon), arrow)
                self.surface.blit(img, (x + icon + 3, y + (line - img.get_height()) // 2))
                x += icon + 3 + img.get_width() + gap
            y += line

    def _symbol(self, kind: str, r: Any, arrow: Callable[..., None]) -> None:
        pg, s, c = self.pg, self.surface, self.colours
        w = max(2, int(round(3 * self.px)))
        if kind in ("thrust", "axis"):
            a, b = np.array([r.left + 1.0, r.bottom - 1.0]), np.array([r.right - 1.0, r.top + 1.0])
            if kind == "thrust":  # along body z, as the scene draws it: upwards
                a, b = np.array([r.centerx, r.bottom - 1.0]), np.array([r.centerx, r.top + 0.0])
            arrow(s, a, b, c[kind], w)
        elif kind == "prop":
            half = r.inflate(-r.width // 2, 0)
            pg.draw.ellipse(s, (*c["prop13"], 170), half.move(-r.width // 4, 0).inflate(0, -r.height // 3))
            pg.draw.ellipse(s, (*c["prop24"], 170), half.move(r.width // 4, 0).inflate(0, -r.height // 3))
        elif kind == "lost":
            e = r.inflate(0, -r.height // 3)
            pg.draw.ellipse(s, (*c["lost"], 170), e)
            d = 0.3 * e.width
            pg.draw.line(s, c["cross"], (e.centerx - d, e.centery - 0.6 * d), (e.centerx + d, e.centery + 0.6 * d), w)
            pg.draw.line(s, c["cross"], (e.centerx - d, e.centery + 0.6 * d), (e.centerx + d, e.centery - 0.6 * d), w)
        else:  # the setpoint: a circle with a cross through it
            rad = max(3, int(r.width * 0.3))
            cw = max(1, int(round(2 * self.px)))
            pg.draw.circle(s, c["setpoint"], r.center, rad, cw)
            reach = int(math.ceil(1.6 * rad))
            pg.draw.line(s, c["setpoint"], (r.centerx - reach, r.centery), (r.centerx + reach, r.centery), cw)
            pg.draw.line(s, c["setpoint"], (r.centerx, r.centery - reach), (r.centerx, r.centery + reach), cw)

    def draw(self, surf: Any) -> None:
        surf.blit(self.surface, (4, surf.get_height() - self.surface.get_height() - 4))
