"""Hand-over settings of the earlier (PPO residual, now archived) LoseThree policy on a seed other than the evaluation seed:
both yawing-failure scenarios, 100 episodes each.

    python training/experiments/handover_sweep_three.py policies/archive/LoseThree-v0-ppo-residual 777
"""
import os
import shutil
import sys
import tempfile
from pathlib import Path

import yaml

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from evaluate import SCENARIOS, metrics, run_scenario, summarise  # noqa: E402

import propfail  # noqa: E402

src, seed = Path(sys.argv[1]), int(sys.argv[2])
settings = [None, (25.0, 0.85, 3.0), (20.0, 0.85, 3.0), (25.0, 0.9, 2.0), (30.0, 0.85, 3.0)]
for h in settings:
    d = Path(tempfile.mkdtemp()) / "policy"
    shutil.copytree(src, d)
    cfg = yaml.safe_load(open(d / "config.yml"))
    cfg["residual"]["handover"] = None if h is None else {"min_yaw_rate": h[0], "min_up": h[1], "max_speed": h[2], "hold_s": 0.5}
    yaml.safe_dump(cfg, open(d / "config.yml", "w"))
    for sc in SCENARIOS[3:5]:
        pol = propfail.load_policy(sc.env_id, d)
        s = summarise(metrics(sc, run_scenario(sc, pol, 100, seed)))
        print(h, sc.name, f"success {s['success_rate']:.2f} within3m {s['altitude_loss_within_3m_rate']:.2f} "
              f"median {s['altitude_loss_median_m']:.2f} p90 {s['altitude_loss_p90_m']:.2f}", flush=True)
