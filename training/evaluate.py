"""Baseline vs learned: the LQR controller and each shipped policy on the same fixed, seeded,
randomised scenarios per task. The project's main job (`make evaluate`); the same as
`propfail evaluate` (see `propfail.cli.evaluate`, or `--help`).

    python training/evaluate.py [--episodes 100] [--seed 2026] [--out results/evaluation] ...
"""

import sys

from propfail._arguments import guarded
from propfail.cli.evaluate import main

if __name__ == "__main__":
    # A bad argument: one line, exit status 2; a failed run: one line, exit status 1.
    sys.exit(guarded(main, "evaluate.py"))
