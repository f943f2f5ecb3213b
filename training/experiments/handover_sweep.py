"""Chooses the hand-over of a residual policy to the plain LQR (inference only) on a seed other
than the evaluation seed: LoseOne-v0, 100 episodes, three (min_yaw_rate, min_up, max_speed) settings.

    python training/experiments/handover_sweep.py policies/LoseOne-v0 777
"""
import os, shutil, sys, tempfile

import yaml
from pathlib import Path
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from evaluate import SCENARIOS, run_scenario, metrics, summarise
import propfail
src = Path(sys.argv[1]); seed = int(sys.argv[2])
sc = SCENARIOS[0]
for yr, up, sp in [(15,0.85,3.0),(18,0.9,2.0),(12,0.8,3.0)]:
    d = Path(tempfile.mkdtemp()) / 'policy'; shutil.rmtree(d, ignore_errors=True); shutil.copytree(src, d)
    cfg = yaml.safe_load(open(d/'config.yml'))
    cfg['residual']['handover'] = {'min_yaw_rate': yr, 'min_up': up, 'max_speed': sp, 'hold_s': 0.5}
    yaml.safe_dump(cfg, open(d/'config.yml','w'))
    pol = propfail.load_policy(sc.env_id, d)
    s = summarise(metrics(sc, run_scenario(sc, pol, 100, seed)))
    print(yr, up, sp, s['success_rate'], s['altitude_loss_median_m'], s['altitude_loss_max_m'], s['rms_after_recovery_median_m'], s['time_to_recover_median_s'])
