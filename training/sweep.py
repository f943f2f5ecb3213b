"""Seeds x hyperparameters as Ray Tune trials, each a normal train.py run folder under `--out`,
then a summary table; see `propfail.training.sweep` (or `--help`). Needs the `sweep` extra.

    python training/sweep.py --env-id propfail/LoseOne-v0 --algo ppo --seeds 0 1 2 \\
        --grid '{"learning_rate": [3e-4, 1e-4]}' --out sweeps/lr --total-steps 2000000

Local Ray by default (`--cpus`, default all); `--address auto` (or HOST:PORT) joins a cluster.
"""

import sys

from propfail._arguments import guarded
from propfail.training.sweep import main

if __name__ == "__main__":
    # A bad argument: one line, exit status 2; a failed run or trial: one line, exit status 1.
    sys.exit(guarded(lambda: bool(main()) and 0, "sweep.py"))
