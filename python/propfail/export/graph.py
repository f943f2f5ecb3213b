"""A policy's decision as a small float32 program: what `propfail.export` writes out as ONNX and
as C, and evaluates itself with numpy (the reference both are checked against).

Every value is a vector of float32 of a fixed length (flags are 0.0 / 1.0); one call of the
program maps an observation and the memory (the *state*) to an action and the next memory. A
value of length 1 broadcasts against any length. Constants are folded as the program is built,
so that only the observation and the state flow through the emitted code.

    g = Graph(obs_size=26)
    x = g.obs
    past = g.state("past", 3, init=[0, 0, 0])
    g.set_state(past, g.slice(x, 0, 3))
    g.output(g.clip(g.matvec(W, x), -1.0, 1.0))
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

__all__ = ["Graph", "Value", "Node", "OPS"]

#: Each operation and its arity (None: any number of value arguments).
OPS: dict[str, int | None] = {
    "obs": 0, "state": 0, "const": 0,
    "slice": 1, "take": 1, "concat": None,
    "add": 2, "sub": 2, "mul": 2, "div": 2, "min": 2, "max": 2,
    "neg": 1, "abs": 1, "sqrt": 1, "tanh": 1, "exp": 1,
    "gt": 2, "ge": 2, "lt": 2, "le": 2,
    "where": 3, "matvec": 1, "sum": 1,
}


@dataclass(frozen=True)
class Value:
    """A node's result: `index` into the graph's nodes, `size` float32 entries."""

    index: int
    size: int


@dataclass
class Node:
    op: str
    args: tuple[int, ...]
    size: int
    #: slice: (start, stop); take: the indices; const: the array; matvec: the matrix (out x in);
    #: state: (name, offset).
    attr: Any = None
    #: A constant: its value (float32), known while building.
    value: np.ndarray | None = None
    #: The float64 numbers a constant or a matrix was rounded from (for `Graph.run` in float64).
    exact: np.ndarray | None = None


@dataclass
class StateSlot:
    name: str
    size: int
    offset: int
    init: np.ndarray
    node: int
    next: int | None = None


@dataclass
class Graph:
    """The program under construction (see the module's docstring)."""

    obs_size: int
    nodes: list[Node] = field(default_factory=list)
    slots: list[StateSlot] = field(default_factory=list)
    action: int | None = None

    def __post_init__(self) -> None:
        self.obs = self._add(Node("obs", (), self.obs_size))

    # -- building -------------------------------------------------------------------------------
    def _add(self, node: Node) -> Value:
        self.nodes.append(node)
        return Value(len(self.nodes) - 1, node.size)

    def const(self, values: Any) -> Value:
        exact = np.atleast_1d(np.asarray(values, dtype=np.float64)).ravel()
        return self._add(Node("const", (), exact.size, value=exact.astype(np.float32), exact=exact))

    def _value(self, x: Value | float | Sequence[float] | np.ndarray) -> Value:
        return x if isinstance(x, Value) else self.const(x)

    def _const_of(self, v: Value) -> np.ndarray | None:
        return self.nodes[v.index].value

    def state(self, name: str, size: int, init: Any) -> Value:
        """The memory `name` (`size` entries) as of the call's start; `init` at an episode's start."""
        if any(s.name == name for s in self.slots):
            raise ValueError(f"state: {name!r} declared twice")
        init = np.broadcast_to(np.asarray(init, dtype=np.float32), (size,)).copy()
        offset = sum(s.size for s in self.slots)
        v = self._add(Node("state", (), size, attr=(name, offset)))
        self.slots.append(StateSlot(name, size, offset, init, v.index))
        return v

    def set_state(self, slot: Value, value: Value | float) -> None:
        """The memory `slot` (a `state` value) for the next call."""
        value = self._value(value)
        s = next(s for s in self.slots if s.node == slot.index)
        if value.size not in (1, s.size):
            raise ValueError(f"state {s.name!r}: {value.size} entries for a slot of {s.size}")
        if value.size != s.size:
            value = self.concat(*[value] * s.size)
        s.next = value.index

    def output(self, action: Value) -> None:
        self.action = action.index

    def _op(self, op: str, args: Sequence[Value | float], size: int | None = None, attr: Any = None) -> Value:
        vals = [self._value(a) for a in args]
        if size is None:
            sizes = {v.size for v in vals if v.size != 1}
            if len(sizes) > 1:
                raise ValueError(f"{op}: sizes {sorted(v.size for v in vals)} do not broadcast")
            size = sizes.pop() if sizes else 1
        node = Node(op, tuple(v.index for v in vals), size, attr)
        consts = [self._const_of(v) for v in vals]
        if vals and all(c is not None for c in consts):  # folded now: no constant arithmetic is emitted
            exact = [self.nodes[v.index].exact if self.nodes[v.index].exact is not None else c for v, c in zip(vals, consts)]
            node = Node("const", (), size, value=evaluate_node(node, consts),
                        exact=np.asarray(evaluate_node(node, exact, np.float64), dtype=np.float64).ravel())
        return self._add(node)

    def slice(self, x: Value, start: int, stop: int) -> Value:
        if not 0 <= start < stop <= x.size:
            raise ValueError(f"slice: [{start}, {stop}) outside a value of {x.size}")
        return self._op("slice", [x], stop - start, (start, stop))

    def take(self, x: Value, indices: Sequence[int]) -> Value:
        idx = tuple(int(i) for i in indices)
        if not idx or not all(0 <= i < x.size for i in idx):
            raise ValueError(f"take: indices {idx} outside a value of {x.size}")
        if idx == tuple(range(idx[0], idx[0] + len(idx))):
            return self.slice(x, idx[0], idx[0] + len(idx))
        return self._op("take", [x], len(idx), idx)

    def concat(self, *xs: Value | float) -> Value:
        vals = [self._value(x) for x in xs]
        if len(vals) == 1:
            return vals[0]
        return self._op("concat", vals, sum(v.size for v in vals))

    def matvec(self, matrix: Any, x: Value) -> Value:
        exact = np.asarray(matrix, dtype=np.float64)
        w = exact.astype(np.float32)
        if w.ndim != 2 or w.shape[1] != x.size:
            raise ValueError(f"matvec: a matrix of shape {w.shape} for a value of {x.size}")
        v = self._op("matvec", [x], w.shape[0], w)
        self.nodes[v.index].exact = exact
        return v

    def sum(self, x: Value) -> Value:
        return self._op("sum", [x], 1)

    def add(self, a, b): return self._op("add", [a, b])  # noqa: E704
    def sub(self, a, b): return self._op("sub", [a, b])  # noqa: E704
    def mul(self, a, b): return self._op("mul", [a, b])  # noqa: E704
    def div(self, a, b): return self._op("div", [a, b])  # noqa: E704
    def min(self, a, b): return self._op("min", [a, b])  # noqa: E704
    def max(self, a, b): return self._op("max", [a, b])  # noqa: E704
    def neg(self, a): return self._op("neg", [a])  # noqa: E704
    def abs(self, a): return self._op("abs", [a])  # noqa: E704
    def sqrt(self, a): return self._op("sqrt", [a])  # noqa: E704
    def tanh(self, a): return self._op("tanh", [a])  # noqa: E704
    def exp(self, a): return self._op("exp", [a])  # noqa: E704
    def gt(self, a, b): return self._op("gt", [a, b])  # noqa: E704
    def ge(self, a, b): return self._op("ge", [a, b])  # noqa: E704
    def lt(self, a, b): return self._op("lt", [a, b])  # noqa: E704
    def le(self, a, b): return self._op("le", [a, b])  # noqa: E704

    def where(self, cond: Value, a: Value | float, b: Value | float) -> Value:
        """a where `cond` (a 0 / 1 flag) is 1, else b."""
        return self._op("where", [cond, a, b])

    def clip(self, x: Value, lo: float | Value, hi: float | Value) -> Value:
        return self.min(self.max(x, lo), hi)

    def logical_and(self, a: Value, b: Value) -> Value:
        return self.mul(a, b)

    def logical_or(self, a: Value, b: Value) -> Value:
        return self.max(a, b)

    def logical_not(self, a: Value) -> Value:
        return self.sub(1.0, a)

    def norm(self, x: Value) -> Value:
        return self.sqrt(self.sum(self.mul(x, x)))

    # -- what the emitters read -----------------------------------------------------------------
    @property
    def state_size(self) -> int:
        return sum(s.size for s in self.slots)

    @property
    def initial_state(self) -> np.ndarray:
        return np.concatenate([s.init for s in self.slots]) if self.slots else np.zeros(0, np.float32)

    def live(self) -> list[int]:
        """The nodes the action and the next state need, in order."""
        if self.action is None:
            raise ValueError("graph: no output")
        missing = [s.name for s in self.slots if s.next is None]
        if missing:
            raise ValueError(f"graph: no next value for the state {missing}")
        need, stack = set(), [self.action] + [s.next for s in self.slots]  # type: ignore[list-item]
        while stack:
            k = stack.pop()
            if k not in need:
                need.add(k)
                stack.extend(self.nodes[k].args)
        return sorted(need)

    def flops(self) -> int:
        """Floating-point operations per call (a multiply-add counts 2; comparisons, selections
        and copies 0): the cost figure of the export's README."""
        total = 0
        for k in self.live():
            n = self.nodes[k]
            if n.op == "matvec":
                total += 2 * n.attr.shape[0] * n.attr.shape[1]
            elif n.op == "sum":
                total += self.nodes[n.args[0]].size - 1
            elif n.op in ("add", "sub", "mul", "div", "min", "max", "neg", "abs", "sqrt", "tanh", "exp"):
                total += n.size
        return total

    # -- the reference ------------------------------------------------------------------------
    def run(self, obs: np.ndarray, state: np.ndarray, dtype: Any = np.float32,
            values: dict[int, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """One call for a batch: obs (N, obs_size), state (N, state_size) -> (action (N, size),
        next state (N, state_size)), in numpy float32 (`dtype` float64: the same program without
        float32 rounding, to see where rounding enters; `values` gets every node's value)."""
        obs = np.asarray(obs, dtype=dtype)
        state = np.asarray(state, dtype=dtype)
        vals: dict[int, np.ndarray] = {}
        for k in self.live():
            n = self.nodes[k]
            if n.op == "obs":
                vals[k] = obs
            elif n.op == "state":
                off = n.attr[1]
                vals[k] = state[:, off:off + n.size]
            elif n.op == "const":
                assert n.value is not None
                vals[k] = (n.value if n.exact is None or dtype == np.float32 else n.exact)[None, :].astype(dtype)
            else:
                vals[k] = evaluate_node(n, [vals[a] for a in n.args], dtype)
        if values is not None:
            values.update(vals)
        nxt = [np.broadcast_to(vals[s.next], (len(obs), s.size)) for s in self.slots]  # type: ignore[index]
        new = np.concatenate(nxt, axis=1) if nxt else np.zeros((len(obs), 0), np.float32)
        return np.asarray(vals[self.action], dtype=dtype), new.astype(dtype)  # type: ignore[index]


def evaluate_node(n: Node, args: list[np.ndarray], dtype: Any = np.float32) -> np.ndarray:
    """One operation on float32 arrays of shape (size,) or (N, size) (or of `dtype`)."""
    f32 = dtype
    with np.errstate(all="ignore"):
        if n.op == "slice":
            return args[0][..., n.attr[0]:n.attr[1]]
        if n.op == "take":
            return args[0][..., list(n.attr)]
        if n.op == "concat":
            batch = max((a.shape[0] for a in args if a.ndim == 2), default=None)
            if batch is None:
                return np.concatenate(args)
            return np.concatenate([np.broadcast_to(a if a.ndim == 2 else a[None], (batch, a.shape[-1])) for a in args], axis=1)
        if n.op == "matvec":
            w = n.attr if n.exact is None or dtype == np.float32 else n.exact
            return (args[0] @ w.astype(f32).T).astype(f32)
        if n.op == "sum":
            return args[0].sum(axis=-1, keepdims=True, dtype=f32)
        if n.op == "where":
            return np.where(args[0] > 0.5, args[1], args[2]).astype(f32)
        unary = {"neg": np.negative, "abs": np.abs, "sqrt": np.sqrt, "tanh": np.tanh, "exp": np.exp}
        if n.op in unary:
            return unary[n.op](args[0]).astype(f32)
        binary = {"add": np.add, "sub": np.subtract, "mul": np.multiply, "div": np.divide, "min": np.minimum,
                  "max": np.maximum}
        if n.op in binary:
            return binary[n.op](args[0], args[1]).astype(f32)
        compare = {"gt": np.greater, "ge": np.greater_equal, "lt": np.less, "le": np.less_equal}
        if n.op in compare:
            return compare[n.op](args[0], args[1]).astype(f32)
    raise ValueError(f"graph: unknown operation {n.op!r}")
