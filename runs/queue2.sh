#!/bin/bash
# After runs/queue.sh: continues the shipped LoseThree policy on the hardest failures (level
# hover, r0 in [0, 4] rad/s: the 20M checkpoint recovered from r0 >= 6 but not from r0 <= 3),
# ending on the whole 0-35 range, then re-selects among the main run's and the continuation's
# models by the seeded quick check (runs/select_and_ship.py). Log: runs/queue2.log
cd /work/main
export PYTHONPATH=/work/main/python
WAIT_PID=$1
while kill -0 "$WAIT_PID" 2>/dev/null; do sleep 20; done
C=runs/LoseThree-v0__ppo__0__cont
mkdir -p $C
python training/train.py --env-id propfail/LoseThree-v0 --algo ppo --seed 1 --out $C --trained-agent policies/LoseThree-v0 \
  --total-steps 20000000 --checkpoint-steps 2000000 --no-progress-bar --log-interval 5 \
  --params '{"curriculum": [{"fraction": 0.7, "env_kwargs": {"start_yaw_rate": [0.0, 4.0]}}, {"fraction": 0.3, "env_kwargs": {"start_yaw_rate": [0.0, 35.0]}}]}' \
  > $C/stdout.log 2>&1
python runs/select_and_ship.py propfail/LoseThree-v0 --checkpoints 8 runs/LoseThree-v0__ppo__0__main $C
echo queue2 done
