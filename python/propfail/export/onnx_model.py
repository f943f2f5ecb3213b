"""A `Graph` as an ONNX model (opset 17), batched: inputs `obs` (N, obs_size), `state` (N, S)
and `start` (N, 1: 1.0 at an episode's first step, where the state is taken as the initial
state instead); outputs `action` (N, 4) and `next_state` (N, S). Float32 throughout; the
model's metadata holds the initial state, so a runtime needs nothing else."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from .graph import Graph

__all__ = ["to_onnx", "OPSET"]

OPSET = 17

_BINARY = {"add": "Add", "sub": "Sub", "mul": "Mul", "div": "Div", "min": "Min", "max": "Max"}
_UNARY = {"neg": "Neg", "abs": "Abs", "sqrt": "Sqrt", "tanh": "Tanh", "exp": "Exp"}
_COMPARE = {"gt": "Greater", "ge": "GreaterOrEqual", "lt": "Less", "le": "LessOrEqual"}


def to_onnx(graph: Graph, name: str, metadata: dict[str, Any]) -> Any:
    """The ONNX `ModelProto` of `graph` (checked by `onnx.checker`)."""
    try:
        import onnx
        from onnx import TensorProto, helper, numpy_helper
    except ImportError:
        raise ImportError("the ONNX export needs onnx: pip install \"propfail[export]\"") from None

    nodes: list[Any] = []
    inits: list[Any] = []
    counter = [0]

    def fresh(stem: str) -> str:
        counter[0] += 1
        return f"{stem}_{counter[0]}"

    def initializer(arr: np.ndarray, stem: str = "c") -> str:
        nm = fresh(stem)
        inits.append(numpy_helper.from_array(arr, nm))
        return nm

    def node(op: str, inputs: list[str], **attrs: Any) -> str:
        out = fresh(op.lower())
        nodes.append(helper.make_node(op, inputs, [out], **attrs))
        return out

    s = graph.state_size
    init = graph.initial_state
    names: dict[int, str] = {}
    batched: dict[int, bool] = {}
    # the state the call uses: the initial state where an episode starts
    start_flag = node("Greater", ["start", initializer(np.array([0.5], np.float32))])
    state = node("Where", [start_flag, initializer(init[None, :] if s else np.zeros((1, 0), np.float32), "initial_state"),
                           "state"]) if s else "state"
    rows = node("Shape", ["obs"])
    n1 = node("Slice", [rows, initializer(np.array([0], np.int64)), initializer(np.array([1], np.int64))])

    def as_batch(k: int) -> str:
        """Node k's tensor with the batch dimension (constants are (1, size): expanded)."""
        if batched[k]:
            return names[k]
        shape = node("Concat", [n1, initializer(np.array([graph.nodes[k].size], np.int64))], axis=0)
        return node("Expand", [names[k], shape])

    def gather(src: str, idx: list[int]) -> str:
        if idx == list(range(idx[0], idx[0] + len(idx))):
            return node("Slice", [src, initializer(np.array([idx[0]], np.int64)),
                                  initializer(np.array([idx[0] + len(idx)], np.int64)), initializer(np.array([1], np.int64))])
        return node("Gather", [src, initializer(np.array(idx, np.int64))], axis=1)

    for k in graph.live():
        n = graph.nodes[k]
        a = [names[i] for i in n.args]
        batched[k] = n.op not in ("const",) and (n.op in ("obs", "state") or any(batched[i] for i in n.args))
        if n.op == "obs":
            names[k] = "obs"
        elif n.op == "state":
            off = n.attr[1]
            names[k] = gather(state, list(range(off, off + n.size)))
        elif n.op == "const":
            names[k] = initializer(n.value[None, :])
        elif n.op == "slice":
            names[k] = gather(a[0], list(range(*n.attr)))
        elif n.op == "take":
            names[k] = gather(a[0], list(n.attr))
        elif n.op == "concat":
            names[k] = node("Concat", [as_batch(i) for i in n.args], axis=1)
        elif n.op in _BINARY:
            names[k] = node(_BINARY[n.op], a)
        elif n.op in _UNARY:
            names[k] = node(_UNARY[n.op], a)
        elif n.op in _COMPARE:
            names[k] = node("Cast", [node(_COMPARE[n.op], a)], to=TensorProto.FLOAT)
        elif n.op == "where":
            flag = node("Greater", [a[0], initializer(np.array([0.5], np.float32))])
            names[k] = node("Where", [flag, a[1], a[2]])
        elif n.op == "matvec":
            names[k] = node("MatMul", [a[0], initializer(np.ascontiguousarray(n.attr.T), "w")])
        elif n.op == "sum":
            names[k] = node("ReduceSum", [a[0], initializer(np.array([1], np.int64))], keepdims=1)
        else:
            raise ValueError(f"onnx: unknown operation {n.op!r}")

    assert graph.action is not None
    nodes.append(helper.make_node("Identity", [as_batch(graph.action)], ["action"]))
    if s:
        parts = []
        for slot in graph.slots:
            assert slot.next is not None
            k = slot.next
            parts.append(as_batch(k))
        nodes.append(helper.make_node("Concat", parts, ["next_state"], axis=1) if len(parts) > 1
                     else helper.make_node("Identity", parts, ["next_state"]))
    else:
        nodes.append(helper.make_node("Identity", ["state"], ["next_state"]))
    action_size = graph.nodes[graph.action].size
    g = helper.make_graph(
        nodes, name,
        [helper.make_tensor_value_info("obs", TensorProto.FLOAT, ["N", graph.obs_size]),
         helper.make_tensor_value_info("state", TensorProto.FLOAT, ["N", s]),
         helper.make_tensor_value_info("start", TensorProto.FLOAT, ["N", 1])],
        [helper.make_tensor_value_info("action", TensorProto.FLOAT, ["N", action_size]),
         helper.make_tensor_value_info("next_state", TensorProto.FLOAT, ["N", s])],
        inits)
    model = helper.make_model(g, producer_name="propfail.export", opset_imports=[helper.make_opsetid("", OPSET)])
    model.ir_version = 8
    meta = {**metadata, "initial_state": [float(x) for x in init]}
    for key, value in meta.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = key, value if isinstance(value, str) else json.dumps(value)
    onnx.checker.check_model(model, full_check=True)
    return model
