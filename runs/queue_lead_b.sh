#!/bin/bash
# Restarted by the lead: runs/queue2.sh's continuation of the LoseThree policy on the hardest
# failures (level hover, r0 in [0, 4] rad/s), ending on the whole 0-35 range.
cd /work/main
C=runs/LoseThree-v0__ppo__0__cont
mkdir -p $C
python training/train.py --env-id propfail/LoseThree-v0 --algo ppo --seed 1 --out $C --trained-agent policies/LoseThree-v0 \
  --total-steps 20000000 --checkpoint-steps 2000000 --no-progress-bar --log-interval 5 \
  --params '{"curriculum": [{"fraction": 0.7, "env_kwargs": {"start_yaw_rate": [0.0, 4.0]}}, {"fraction": 0.3, "env_kwargs": {"start_yaw_rate": [0.0, 35.0]}}]}' \
  > $C/stdout.log 2>&1
python runs/select_and_ship.py propfail/LoseThree-v0 --checkpoints 8 runs/LoseThree-v0__ppo__0__main $C
echo queue_b done
