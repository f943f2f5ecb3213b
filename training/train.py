"""Trains a Stable-Baselines3 agent (PPO or SAC) or searches the three-lost spin-up law (CMA-ES)
on a propfail task; see `propfail.training.cli` (or `--help`) for the arguments.

    python training/train.py --env-id propfail/LoseThree-v0 --algo ppo --seed 0

One experiment per invocation (cleanrl style); hyperparameters are data in
`python/propfail/training/hyperparams.yml`, keyed by env id and algorithm (rl-baselines3-zoo
style). Every run folder (`runs/{env}__{algo}__{seed}__{time}` by default) holds what is needed
to reproduce and use it: `command.txt`, `args.yml`, `config.yml` (resolved hyperparameters, env
kwargs and curriculum), the policy, the logs and `summary.json`. `--ship` copies the finished
run into `python/propfail/policies/shipped/<EnvName>/` (or `$PROPFAIL_POLICIES/<EnvName>/`), where `propfail.load_policy(env_id)` finds it.
"""

import sys

from propfail._arguments import guarded
from propfail.training.cli import main

if __name__ == "__main__":
    # A bad argument: one line, exit status 2; a failed run: one line, exit status 1.
    sys.exit(guarded(lambda: bool(main()) and 0, "train.py"))
