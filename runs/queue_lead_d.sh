#!/bin/bash
# Last attempt of the session at the level-hover spin-up: continue the shipped LoseThree policy
# with narrow bands of r0 walking down to 0 (A) or a wide-then-narrow schedule (B).
cd /work/main
V=$1; SEED=$2; CURR=$3
C=runs/LoseThree-v0__ppo__${SEED}__cont_$V
mkdir -p $C
python training/train.py --env-id propfail/LoseThree-v0 --algo ppo --seed $SEED --out $C --trained-agent policies/LoseThree-v0 \
  --total-steps 15000000 --checkpoint-steps 3000000 --no-progress-bar --log-interval 5 \
  --params "{\"curriculum\": $CURR}" > $C/stdout.log 2>&1
echo done $V
