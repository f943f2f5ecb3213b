"""The repository's benchmarks (`benchmarks/bench.py`: the throughput benchmark with its numpy and
numba reference models). They live in the source checkout, not in the wheel: the wheel carries
the physics once, in the core."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from types import ModuleType

#: The checkout's benchmarks folder, seen from this file (python/propfail/ in the checkout).
BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


def load_bench() -> ModuleType:
    """`benchmarks/bench.py` of the checkout this package runs from; ImportError, saying so, in an
    installed wheel."""
    if not (BENCHMARKS / "bench.py").is_file():
        raise ImportError("the benchmark and its reference models are in the source checkout's benchmarks/, not in "
                          "the wheel: run `propfail bench` (or python benchmarks/throughput.py) from an editable "
                          "install of a clone (pip install -e .)")
    if str(BENCHMARKS) not in sys.path:
        sys.path.insert(0, str(BENCHMARKS))
    return importlib.import_module("bench")
