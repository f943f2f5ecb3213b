#!/usr/bin/env python
"""Throughput of the environments against a plain-numpy batched RK4 of the same model: the
library is `propfail.bench` (the same as `propfail bench`, which also writes a JSON by default).

    python benchmarks/throughput.py                       # N = 1, 64, 1024, 4096, 5 repeats
    python benchmarks/throughput.py --sizes 1 64 --repeats 1 --min-time 0.2   # a quick check
    python benchmarks/throughput.py --json results/benchmarks/throughput.json
"""

import sys

from propfail.bench import main

if __name__ == "__main__":
    sys.exit(main())
