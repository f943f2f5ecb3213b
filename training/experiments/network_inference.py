"""Per-step inference cost of a network policy folder at batch 1 on one core: the core's whole
decision (`load_policy`: features, normalisation, network, clip; no torch) and the same
network through torch on CPU (the SB3 actor's mean action, `torch.set_num_threads(1)`), both
over the observations of a flight the policy itself flew, so that each sees the same inputs.

    python training/experiments/network_inference.py runs/LoseThree-v0__dagger__0 --env-id propfail/LoseThree-v0

Prints a JSON line: median and p90 per step (us) of each, over `--steps` steps, after a warm-up
flight. Time it on a quiet machine (nothing else compiling or training) and say what ran beside.
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np
import torch

import propfail
from propfail.policies.features import HistoryFeatures
from propfail.policies.learned import read_normalizer
from propfail.policies.paths import read_yaml
from stable_baselines3 import PPO


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder")
    ap.add_argument("--env-id", default="propfail/LoseThree-v0")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=3)
    args = ap.parse_args()
    torch.set_num_threads(1)
    policy = propfail.load_policy(args.env_id, args.folder)
    env = gym.make_vec(args.env_id, num_envs=1, vectorization_mode="vector_entry_point")
    obs, _ = env.reset(seed=args.seed)
    record = []
    start = np.ones(1, bool)
    for _ in range(args.steps):
        record.append(obs.copy())
        act, _ = policy.predict(obs, episode_start=start)
        obs, _, term, trunc, _ = env.step(act)
        start = term | trunc
    env.close()
    cfg = read_yaml(f"{args.folder}/config.yml")
    feats_cfg = {k: v for k, v in cfg["features"].items() if k != "kind"}
    norm = read_normalizer(args.folder)
    mean, scale = norm.mean.astype(np.float32), (1.0 / np.sqrt(norm.var + norm.epsilon)).astype(np.float32)
    actor = PPO.load(f"{args.folder}/model.zip", device="cpu").policy

    def torch_step(feats: HistoryFeatures, o: np.ndarray, first: bool) -> np.ndarray:
        x = np.clip((feats(o, episode_start=np.array([first])) - mean) * scale, -norm.clip_obs, norm.clip_obs)
        with torch.no_grad():
            t = torch.as_tensor(x, dtype=torch.float32)
            a = actor.action_net(actor.mlp_extractor.forward_actor(actor.extract_features(t)))
        return np.clip(a.numpy(), -1.0, 1.0)

    out = {}
    for name in ("core", "torch"):
        times = []
        for rep in range(2):  # the first pass warms caches and allocations
            feats = HistoryFeatures(100.0, **feats_cfg)
            times = []
            for k, o in enumerate(record):
                t0 = time.perf_counter_ns()
                if name == "core":
                    policy.predict(o, episode_start=np.array([k == 0]))
                else:
                    torch_step(feats, o, k == 0)
                times.append(time.perf_counter_ns() - t0)
        us = np.asarray(times) / 1e3
        out[name] = {"median_us": round(float(np.median(us)), 1), "p90_us": round(float(np.percentile(us, 90)), 1)}
    print(json.dumps({"folder": args.folder, "env_id": args.env_id, "steps": args.steps, **out}))


if __name__ == "__main__":
    main()
