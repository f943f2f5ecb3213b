#!/bin/bash
# LoseOne: the residual policy of queue_lead_a survived every episode but drifted ~2 m from the
# setpoint (0 % success vs the LQR's 100 %). Two variants with a stronger position term
# (pos 0.2 per m up to 5 m, so it still never exceeds the alive bonus) and a smaller correction
# range (scale 0.3) or the same (1.0), run in parallel on the two cores.
cd /work/main
V=$1; SCALE=$2
R=runs/LoseOne-v0__ppo__0__residual_$V
mkdir -p $R
python training/train.py --env-id propfail/LoseOne-v0 --algo ppo --seed 0 --out $R --total-steps 4000000 --checkpoint-steps 2000000 --no-progress-bar --log-interval 5 \
  --env-kwargs '{"reward": {"pos": 0.2, "pos_clip": 5.0, "vel": 0.05, "vel_clip": 20.0, "crash": 20.0}}' \
  --params "{\"residual\": {\"base\": \"lqr\", \"scale\": $SCALE, \"penalty\": 0.2}, \"curriculum\": null}" > $R/stdout.log 2>&1
echo done $V
