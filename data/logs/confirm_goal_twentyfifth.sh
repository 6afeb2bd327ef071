#!/usr/bin/env bash
# Twenty-fifth session (named in data/experiments.md before it ran): the fresh read that decides
# whether G2 ships, and G3, one more goal weight.
# 1. E35 (its committed 48K file) on eval seed 2 at T=8, one core, started at once (this session:
#    beside the noisy dataset's generation); E36's 48K file is regenerated from E34's 44K file (the
#    twenty-second session's commands) as soon as the dataset exists; its loss lines are compared with
#    the committed log to show it is the same file.
# 2. Then, side by side on one core each, from E36's 48K file: G2 regenerated (4,000 updates at
#    1e-4 -> 1e-5, --goal-weight 12; the twenty-fourth session's commands) and G3 = G2 with
#    --goal-weight 24.
# 3. G2 on eval seed 2, alone on two threads (the read that decides); then G3 on eval seed 0, one
#    thread (against G2's 76 % and E38's 71 % there).
# Needs data/checkpoints/pad_cpu_cube-single-noisy-44k-widefirst24lr2.pt, in git at commit 2913211
# (git show 2913211:data/checkpoints/pad_cpu_cube-single-noisy-44k-widefirst24lr2.pt > that path),
# and data/datasets/cube-single-noisy-v0.npz (it waits for the file, which is written atomically).
# Usage: nohup data/logs/confirm_goal_twentyfifth.sh > data/logs/confirm_goal_twentyfifth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
wide="--first-weight 24 --preset cpu-wide"
data/logs/eval_run.sh pad_cpu_cube-single-noisy-48k-widefirst24lr2-2 --refine-steps 8 --seed 2 \
  --out data/results/pad_cpu_cube-single-noisy-48k-widefirst24lr2-2-T8-evalseed2.json \
  > data/logs/eval_noisy_48k_widefirst24lr2-2_T8_evalseed2_twentyfifth.out 2>&1 &
e=$!
until [ -e data/datasets/cube-single-noisy-v0.npz ]; do sleep 30; done
data/logs/branch_cpu.sh noisy -44k-widefirst24lr2 48000 widefirst24lr1 --lr 1e-4 --lr-min 1e-5 $wide \
  > data/logs/wide_48k_lr1_twentyfifth.out 2>&1
data/logs/branch_cpu.sh noisy -48k-widefirst24lr1 52000 widegoal12lr1 --lr 1e-4 --lr-min 1e-5 $wide \
  --goal-weight 12 > data/logs/wide_52k_goal12lr1_twentyfifth.out 2>&1 &
a=$!
data/logs/branch_cpu.sh noisy -48k-widefirst24lr1 52000 widegoal24lr1 --lr 1e-4 --lr-min 1e-5 $wide \
  --goal-weight 24 > data/logs/wide_52k_goal24lr1_twentyfifth.out 2>&1 &
b=$!
wait $e; wait $a; wait $b   # a failed step fails the script
data/logs/eval_run.sh pad_cpu_cube-single-noisy-52k-widegoal12lr1 --refine-steps 8 --seed 2 --threads 2 \
  --out data/results/pad_cpu_cube-single-noisy-52k-widegoal12lr1-T8-evalseed2.json \
  > data/logs/eval_noisy_52k_widegoal12lr1_T8_evalseed2_twentyfifth.out 2>&1
data/logs/eval_run.sh pad_cpu_cube-single-noisy-52k-widegoal24lr1 --refine-steps 8 \
  --out data/results/pad_cpu_cube-single-noisy-52k-widegoal24lr1-T8.json \
  > data/logs/eval_noisy_52k_widegoal24lr1_T8_twentyfifth.out 2>&1
