#!/usr/bin/env bash
# E37 / E38 (twenty-third session; named in data/experiments.md before they ran): the next 4K stage
# of both wide lines: E35's 48K file + 4,000 weighted updates at 2e-4 -> 2e-5 (E37) and E36's 48K
# file + 4,000 at 1e-4 -> 1e-5 (E38), side by side on one core each, then each read on the protocol
# at T=8 (eval seed 0), side by side.
# Needs data/checkpoints/pad_cpu_cube-single-noisy-48k-widefirst24lr2-2.pt (committed) and
# ...-48k-widefirst24lr1.pt (data/logs/wide_48k_twentysecond.sh regenerates it from E34's 44K file).
# Usage: nohup data/logs/wide_52k_twentythird.sh > data/logs/wide_52k_twentythird.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
flags="--first-weight 24 --preset cpu-wide"
data/logs/branch_cpu.sh noisy -48k-widefirst24lr2-2 52000 widefirst24lr2-3 --lr 2e-4 --lr-min 2e-5 $flags \
  > data/logs/wide_52k_lr2_twentythird.out 2>&1 &
a=$!
data/logs/branch_cpu.sh noisy -48k-widefirst24lr1 52000 widefirst24lr1-2 --lr 1e-4 --lr-min 1e-5 $flags \
  > data/logs/wide_52k_lr1_twentythird.out 2>&1 &
b=$!
wait $a; wait $b
for run in widefirst24lr2-3 widefirst24lr1-2; do
  data/logs/eval_run.sh pad_cpu_cube-single-noisy-52k-$run --refine-steps 8 \
    --out data/results/pad_cpu_cube-single-noisy-52k-$run-T8.json > data/logs/eval_noisy_52k_${run}_T8_twentythird.out 2>&1 &
done
wait
