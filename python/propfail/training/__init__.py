"""The library behind `propfail train`/`evaluate` and `training/train.py`/`evaluate.py` (the
scripts are thin entries). Importing it needs neither torch nor stable-baselines3; the modules
that train do.

- `evaluation`: flying the seeded evaluation scenarios (`propfail.envs.scenario`, judged by
  `propfail.envs.success`) and the results table; `plots`: its figures (the command line of
  `propfail evaluate` is `propfail.cli.evaluate`);
- `hyperparams`: the hyperparameter file (`hyperparams.yml`, package data), env kwargs and
  curricula;
- `runs`: run folders (YAML/JSON records) and shipping a finished run into `policies/shipped/` (package data);
- `cli`: `training/train.py`'s arguments and dispatch; `rl`: training with SB3 (PPO, SAC) and
  `wrappers` (its VecEnv wrappers and callback); `search`: the CMA-ES spin-up search;
  `imitation`: DAgger for the in-flight networks.
- `sweep`: seeds x hyperparameters as Ray Tune trials, each a `cli` run folder, and their
  summary table (`training/sweep.py`, `propfail sweep`; the `sweep` extra).
"""
