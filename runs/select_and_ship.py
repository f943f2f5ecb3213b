"""Queue helper (not part of the package): compares candidate policies for one env id on a
seeded quick check (training/common.py quick_eval: 32 episodes of the registered task, seed
10000 -- a different seed from the project's evaluation) and ships the best into
policies/<EnvName>/. Candidates: each run folder's final model and, with --checkpoints K, its
last K checkpoints. Key: survival rate, then (LoseThree) less altitude lost, then survival and altitude lost
after yawing failures (r0 10-20 rad/s) / (others) lower position RMS.

    python runs/select_and_ship.py ENV_ID [--checkpoints K] RUN_DIR [RUN_DIR ...]
"""
import argparse
import json
import re
import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "training"))
import common  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("env_id")
ap.add_argument("runs", nargs="+")
ap.add_argument("--checkpoints", type=int, default=0)
args = ap.parse_args()

candidates = {}
for r in map(Path, args.runs):
    if not (r / "model.zip").is_file():
        continue
    candidates[str(r)] = r
    cks = sorted((r / "checkpoints").glob("model_*_steps.zip"), key=lambda p: int(re.findall(r"\d+", p.name)[0]))
    for ck in cks[-args.checkpoints:] if args.checkpoints else []:
        steps = re.findall(r"\d+", ck.name)[0]
        d = r / "candidates" / steps
        d.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ck, d / "model.zip")
        shutil.copy2(r / "checkpoints" / f"model_vecnormalize_{steps}_steps.pkl", d / "vecnormalize.pkl")
        for name in ("config.yml", "args.yml", "command.txt", "progress.csv"):
            shutil.copy2(r / name, d / name)
        summary = json.loads((r / "summary.json").read_text())
        summary["checkpoint_env_steps"] = int(steps)
        common.write_json(d / "summary.json", summary)
        candidates[f"{r}@{steps}"] = d
if not candidates:
    sys.exit(f"no finished run for {args.env_id}")
three = "LoseThree" in args.env_id
scores = {}
for name, d in candidates.items():
    scores[name] = common.quick_eval(args.env_id, d)
    if three:  # also the yawing failures (r0 10-20 rad/s), the tie-breaker while none recovers from hover
        scores[name]["yaw10_20"] = common.quick_eval(args.env_id, d, start_yaw_rate=(10.0, 20.0))
    print(args.env_id, name, json.dumps(scores[name]), flush=True)


def key(n):
    s = scores[n]
    if three:
        y = s["yaw10_20"]
        return (round(s["survival"], 2), -round(s["alt_loss_median"]), round(y["survival"], 2), -y["alt_loss_median"])
    return (round(s["survival"], 2), -s["pos_rms"])


best = max(scores, key=key)
out = common.ship(candidates[best])
common.write_json(out / "selection.json", {"env_id": args.env_id, "quick_eval": "training/common.py quick_eval, 32 episodes, seed 10000",
                                           "scores": scores, "chosen": best})
print("shipped", best, "->", out, flush=True)
