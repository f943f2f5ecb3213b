#!/usr/bin/env python
"""Throughput of the environments against a plain-numpy batched RK4 of the same model: the
library is `benchmarks/bench.py` (the same as `propfail bench` run in a checkout, which also writes a
JSON by default).

    python benchmarks/throughput.py                       # N = 1, 64, 1024, 4096, 5 repeats
    python benchmarks/throughput.py --sizes 1 64 --repeats 1 --min-time 0.2   # a quick check
    python benchmarks/throughput.py --json results/benchmarks/throughput.json
"""

import os
import sys

# numpy's idle OpenBLAS threads would spin beside rayon's and numba's on the same cores (set
# before numpy loads; `make bench` sets it for `propfail bench`).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from bench import main  # noqa: E402  (benchmarks/bench.py, beside this script)

if __name__ == "__main__":
    sys.exit(main())
