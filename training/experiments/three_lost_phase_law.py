"""Exploratory (docs/three-lost-spin-up.md): a three-phase spin-up law for LoseThree-v0 from hover.

    python training/experiments/three_lost_phase_law.py R1S FLOS RSWS QSWS   (comma-separated grids)

Phase 0: full thrust until r > r1; phase 1: the tumble-damping law (f_max when q > 0, else
f_lo); phase 2: the LQR once r > r_sw and |q| < q_sw. 64 episodes of the evaluation set.
"""
import sys, numpy as np, gymnasium as gym, propfail
import os; sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from evaluate import SCENARIOS, run_scenario, metrics, summarise
from propfail.baselines import LqrPolicy
sc = SCENARIOS[2]
def a_of(f, fmin=0.2, fmax=7.6): return 2*(f-fmin)/(fmax-fmin)-1
class Heur:
    def __init__(self, env, r1, flo, r_sw, q_sw):
        self.lqr = LqrPolicy.for_env(env); self.r1=r1; self.flo=flo; self.r_sw=r_sw; self.q_sw=q_sw
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        n=obs.shape[0]
        if episode_start is not None and np.all(episode_start):
            self.phase=np.zeros(n,int)
        a_l,_ = self.lqr.predict(obs, episode_start=episode_start)
        p,q,r = obs[:,15],obs[:,16],obs[:,17]
        self.phase[(self.phase==0)&(r>self.r1)] = 1
        self.phase[(self.phase==1)&(r>self.r_sw)&(np.abs(q)<self.q_sw)] = 2
        a = np.full((n,4), -1.0, np.float32)
        f = np.where(self.phase==0, 7.6, np.where(q>0, 7.6, self.flo))
        a[:,0] = a_of(f)
        out = np.where((self.phase==2)[:,None], a_l, a)
        return out, None
probe = gym.make(sc.env_id)
import itertools
for r1, flo, rsw, qsw in itertools.product(*[[float(x) for x in a.split(',')] for a in sys.argv[1:5]]):
    h=Heur(probe, r1, flo, rsw, qsw)
    log=run_scenario(sc, h, 64, 2026)
    s = summarise(metrics(sc, log))
    print(r1, flo, rsw, qsw, 'succ', s["success_rate"], 'term', s["terminated_rate"], 'alt', s["altitude_loss_median_m"], s["altitude_loss_p90_m"], 'phase2 frac', (h.phase==2).mean())
