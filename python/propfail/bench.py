"""Deprecated alias of the checkout's `benchmarks/bench.py` (where `propfail.bench` moved: the
wheel carries no copy of the physics)."""

import sys
import warnings

from propfail._benchmarks import load_bench

warnings.warn("propfail.bench is deprecated; the benchmark is benchmarks/bench.py of the source checkout",
              DeprecationWarning, stacklevel=2)
sys.modules[__name__] = load_bench()
