#!/usr/bin/env bash
# E35 / E36 (twenty-second session; named in data/experiments.md before they ran): E34's 44K file
# (cpu-wide) + 4,000 more weighted updates at 2e-4 -> 2e-5 (E35) or 1e-4 -> 1e-5 (E36), side by
# side on one core each, then each read on the protocol at T=8 (eval seed 0), side by side.
# Needs data/checkpoints/pad_cpu_cube-single-noisy-44k-widefirst24lr2.pt, in git at commit 2913211
# (git show 2913211:data/checkpoints/pad_cpu_cube-single-noisy-44k-widefirst24lr2.pt > that path).
# Usage: nohup data/logs/wide_48k_twentysecond.sh > data/logs/wide_48k_twentysecond.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
flags="--first-weight 24 --preset cpu-wide"
data/logs/branch_cpu.sh noisy -44k-widefirst24lr2 48000 widefirst24lr2-2 --lr 2e-4 --lr-min 2e-5 $flags \
  > data/logs/wide_48k_lr2_twentysecond.out 2>&1 &
a=$!
data/logs/branch_cpu.sh noisy -44k-widefirst24lr2 48000 widefirst24lr1 --lr 1e-4 --lr-min 1e-5 $flags \
  > data/logs/wide_48k_lr1_twentysecond.out 2>&1 &
b=$!
wait $a; wait $b
for run in widefirst24lr2-2 widefirst24lr1; do
  data/logs/eval_run.sh pad_cpu_cube-single-noisy-48k-$run --refine-steps 8 \
    --out data/results/pad_cpu_cube-single-noisy-48k-$run-T8.json > data/logs/eval_noisy_48k_${run}_T8_twentysecond.out 2>&1 &
done
wait
