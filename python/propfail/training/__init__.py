"""The library behind `propfail train`/`evaluate` and `training/train.py`/`evaluate.py` (the
scripts are thin entries). Importing it needs neither torch nor stable-baselines3; the modules
that train do.

- `metrics`: the success rule and the episode statistics evaluation, search and training share;
- `evaluation`: the seeded evaluation scenarios, flying them, and the results table;
  `plots`: its figures; `evaluate_cli`: the command line of `propfail evaluate`;
- `hyperparams`: the hyperparameter file (`hyperparams.yml`, package data), env kwargs and
  curricula;
- `runs`: run folders (YAML/JSON records) and shipping a finished run into `policies/shipped/` (package data);
- `cli`: `training/train.py`'s arguments and dispatch; `sb3`: training with SB3 (PPO, SAC) and
  `wrappers` (its VecEnv wrappers and callback); `search`: the CMA-ES spin-up search.
- `sweep`: seeds x hyperparameters as Ray Tune trials, each a `cli` run folder, and their
  summary table (`training/sweep.py`, `propfail sweep`; the `sweep` extra).
"""
