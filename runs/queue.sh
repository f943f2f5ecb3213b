#!/bin/bash
# Runs after the LoseThree main run (one training process at a time on this 2-core machine):
# ships it, then trains LoseOne and LoseTwo (plain PPO, then an LQR-residual variant) and ships
# the better of each by a seeded quick check. Log: runs/queue.log
cd /work/main
export PYTHONPATH=/work/main/python
MAIN_PID=$1
while kill -0 "$MAIN_PID" 2>/dev/null; do sleep 20; done
M=runs/LoseThree-v0__ppo__0__main
if [ -f $M/summary.json ]; then python runs/select_and_ship.py propfail/LoseThree-v0 --checkpoints 8 $M; fi
for ENV in LoseOne-v0 LoseTwo-v0; do
  A=runs/${ENV}__ppo__0__plain; B=runs/${ENV}__ppo__0__residual
  mkdir -p $A $B
  python training/train.py --env-id propfail/$ENV --algo ppo --seed 0 --out $A --checkpoint-steps 2000000 --no-progress-bar --log-interval 5 > $A/stdout.log 2>&1
  python training/train.py --env-id propfail/$ENV --algo ppo --seed 0 --out $B --total-steps 4000000 --checkpoint-steps 2000000 --no-progress-bar --log-interval 5 \
    --params '{"residual": {"base": "lqr", "scale": 1.0, "penalty": 0.2}, "curriculum": null}' > $B/stdout.log 2>&1
  python runs/select_and_ship.py propfail/$ENV --checkpoints 2 $A $B
done
echo queue done
