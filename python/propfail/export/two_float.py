"""Two-float arithmetic in a `Graph`: a number as an unevaluated sum hi + lo of two float32
(about 48 bits), by the error-free transformations of Dekker and Knuth (TwoSum, TwoProduct by
Veltkamp's split). For the few quantities whose float32 rounding the code after them amplifies
(the spin-up's vehicle readings). Exact only where the compiler keeps each operation as written:
no fused multiply-add contraction and no reassociation (ISO C `-std=c99`, not `-ffast-math`)."""

from __future__ import annotations

import numpy as np

from .graph import Graph, Value

__all__ = ["two_sum", "prod", "add", "div", "sqrt", "const", "dot"]

Pair = tuple[Value, Value]


def const(g: Graph, x: float) -> Pair:
    hi = np.float32(x)
    return g.const(float(hi)), g.const(float(np.float32(x - float(hi))))


def two_sum(g: Graph, a: Value, b: Value) -> Pair:
    s = g.add(a, b)
    bb = g.sub(s, a)
    return s, g.add(g.sub(a, g.sub(s, bb)), g.sub(b, bb))


def _split(g: Graph, a: Value) -> Pair:
    c = g.mul(a, 4097.0)  # 2^12 + 1: the high half has 12 of float32's 24 bits
    hi = g.sub(c, g.sub(c, a))
    return hi, g.sub(a, hi)


def prod(g: Graph, a: Value, b: Value) -> Pair:
    """a b exactly, as p + e."""
    p = g.mul(a, b)
    ah, al = _split(g, a)
    bh, bl = _split(g, b)
    e = g.add(g.add(g.add(g.sub(g.mul(ah, bh), p), g.mul(ah, bl)), g.mul(al, bh)), g.mul(al, bl))
    return p, e


def add(g: Graph, a: Pair, b: Pair) -> Pair:
    s, e = two_sum(g, a[0], b[0])
    e = g.add(e, g.add(a[1], b[1]))
    return two_sum(g, s, e)


def div(g: Graph, a: Pair, b: Pair) -> Pair:
    q1 = g.div(a[0], b[0])
    p, e = prod(g, q1, b[0])
    r = g.sub(g.add(g.sub(g.sub(a[0], p), e), a[1]), g.mul(q1, b[1]))
    return two_sum(g, q1, g.div(r, b[0]))


def sqrt(g: Graph, a: Pair) -> Pair:
    s = g.sqrt(a[0])
    p, e = prod(g, s, s)
    r = g.add(g.sub(g.sub(a[0], p), e), a[1])
    t = g.where(g.gt(s, 0.0), g.div(r, g.mul(s, 2.0)), 0.0)
    return two_sum(g, s, t)


def dot(g: Graph, x: Value, w: Value, w_lo: Value | None = None) -> Value:
    """sum_i x_i (w_i + w_lo_i), each product exact (TwoProduct) and the sum compensated; one
    rounding at the end."""
    p, e = prod(g, x, w)
    if w_lo is not None:
        e = g.add(e, g.mul(x, w_lo))
    s, c = p, e
    total, err = g.slice(s, 0, 1), g.slice(c, 0, 1)
    for i in range(1, x.size):
        total, t_err = two_sum(g, total, g.slice(s, i, i + 1))
        err = g.add(err, g.add(t_err, g.slice(c, i, i + 1)))
    return g.add(total, err)
