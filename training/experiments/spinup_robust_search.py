"""The three-lost spin-up search (`training/train.py --algo cmaes`) on a randomised vehicle, with
the policy flying on the *nominal* vehicle (RESULTS.md's vehicle-spread row).

`propfail.training.search` builds each regime's policy from the vehicle of that regime's env
kwargs; with `f_max` given as a range that vehicle has f_max = the range's upper end (8.0 N for
(7.0, 8.0)), while the evaluation (`propfail.load_policy`) builds the shipped policy from the run's
top-level env kwargs (the task's 7.6 N). So a search on `f_max: [7.0, 8.0]` through a regime's
`env_kwargs` would learn features (thrust / f_max) and an LQR thrust mapping that the evaluation
never flies. This wrapper makes every candidate fly, as the evaluation does, on the vehicle of the
run's top-level env kwargs (the task's nominal vehicle); the randomised mass, inertia and f_max of
each episode stay unknown to the policy. Everything else is `training/train.py`'s: same arguments,
same run folder.

The run behind it (hover regime re-searched on the robust spread from the shipped law, the yawing
laws kept: 0 generations; 350 generations, 1222 s on the shared 2-core machine):

    nice -n 19 env OMP_NUM_THREADS=1 RAYON_NUM_THREADS=1 python training/experiments/spinup_robust_search.py \
        --env-id propfail/LoseThree-v0 --algo cmaes --seed 0 --out runs/LoseThree-v0__cmaes_robust__0 --no-progress-bar \
        --trained-agent python/propfail/policies/shipped/LoseThree-v0 --params '{"regimes": [
          {"name": "hover", "below_yaw_rate": 8.0, "generations": 350, "open_loop": true,
           "env_kwargs": {"mass_scale": [0.9, 1.1], "inertia_scale": [0.9, 1.1], "f_max": [7.0, 8.0]}},
          {"name": "yawing_slow", "below_yaw_rate": 20.0, "generations": 0, "open_loop": false, "env_kwargs": {"start_yaw_rate": [8.0, 20.0]}},
          {"name": "yawing_fast", "generations": 0, "open_loop": false, "env_kwargs": {"start_yaw_rate": [20.0, 35.0]}}]}'
"""

from __future__ import annotations

import json

import gymnasium as gym

import propfail  # noqa: F401  (registers the envs)
from propfail.training import cli, search
from propfail.training.hyperparams import merge_env_kwargs


def main(argv: list[str] | None = None) -> None:
    args = cli.parse_args(argv, prog="spinup_robust_search.py")
    if args.algo != "cmaes":
        raise SystemExit("--algo: this wrapper is for cmaes only")
    hp = cli.hyperparams(args)
    base = merge_env_kwargs(hp.get("env_kwargs"), json.loads(args.env_kwargs))
    probe = gym.make(args.env_id, **base)
    nominal = probe.unwrapped.config.vehicle
    probe.close()
    fly = search.fly

    def fly_nominal(space, thetas, sc, episodes, seed, vehicle, control_hz):
        return fly(space, thetas, sc, episodes, seed, nominal, control_hz)

    search.fly = fly_nominal
    print(f"[robust] policies fly on the nominal vehicle: mass {nominal.mass} kg, f_max {nominal.f_max} N", flush=True)
    cli.main(argv, prog="spinup_robust_search.py")  # (argv None: command.txt records this script's command line)


if __name__ == "__main__":
    main()
