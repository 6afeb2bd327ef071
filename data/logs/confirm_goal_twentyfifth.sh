#!/usr/bin/env bash
# Twenty-fifth session (named in data/experiments.md before it ran): G2 regenerated and read on eval
# seed 2, the fresh read that decides whether it ships (against E35 on eval seed 2, the eval_run.sh
# line beside this one in data/README.md, run at the same time on the other core).
# 1. E36's 48K file regenerated from E34's 44K file (the twenty-second session's commands), one core.
# 2. G2 regenerated from it (4,000 updates at 1e-4 -> 1e-5, --goal-weight 12; the twenty-fourth
#    session's commands), one core.
# 3. G2 on eval seed 2 at T=8, alone on two threads.
# The loss lines of both logs are compared with the committed ones to show they are the same files.
# Needs data/checkpoints/pad_cpu_cube-single-noisy-44k-widefirst24lr2.pt, in git at commit 2913211
# (git show 2913211:data/checkpoints/pad_cpu_cube-single-noisy-44k-widefirst24lr2.pt > that path),
# and data/datasets/cube-single-noisy-v0.npz (it waits for the file, which is written atomically).
# Usage: nohup data/logs/confirm_goal_twentyfifth.sh [SESSION] > data/logs/confirm_goal_SESSION.out 2>&1 &
#   SESSION (default twentyfifth) names the logs, so that a later session's run keeps the earlier ones.
set -e
cd "$(dirname "$0")/../.."
wide="--first-weight 24 --preset cpu-wide"
s=${1:-twentyfifth}
until [ -e data/datasets/cube-single-noisy-v0.npz ]; do sleep 30; done
data/logs/branch_cpu.sh noisy -44k-widefirst24lr2 48000 widefirst24lr1 --lr 1e-4 --lr-min 1e-5 $wide \
  > data/logs/wide_48k_lr1_$s.out 2>&1
data/logs/branch_cpu.sh noisy -48k-widefirst24lr1 52000 widegoal12lr1 --lr 1e-4 --lr-min 1e-5 $wide \
  --goal-weight 12 > data/logs/wide_52k_goal12lr1_$s.out 2>&1
data/logs/eval_run.sh pad_cpu_cube-single-noisy-52k-widegoal12lr1 --refine-steps 8 --seed 2 --threads 2 \
  --out data/results/pad_cpu_cube-single-noisy-52k-widegoal12lr1-T8-evalseed2.json \
  > data/logs/eval_noisy_52k_widegoal12lr1_T8_evalseed2_$s.out 2>&1
