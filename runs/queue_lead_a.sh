#!/bin/bash
# Restarted by the lead after the helper's queue was ended with its session: the residual
# LoseOne / LoseTwo runs of runs/queue.sh, each shipped by the seeded quick check.
cd /work/main
for ENV in LoseOne-v0 LoseTwo-v0; do
  B=runs/${ENV}__ppo__0__residual
  mkdir -p $B
  python training/train.py --env-id propfail/$ENV --algo ppo --seed 0 --out $B --total-steps 4000000 --checkpoint-steps 2000000 --no-progress-bar --log-interval 5 \
    --params '{"residual": {"base": "lqr", "scale": 1.0, "penalty": 0.2}, "curriculum": null}' > $B/stdout.log 2>&1
  python runs/select_and_ship.py propfail/$ENV --checkpoints 1 $B
done
echo queue_a done
