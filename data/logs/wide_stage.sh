#!/usr/bin/env bash
# One stage of a cpu-wide noisy line, then its read: data/logs/branch_cpu.sh from FROM_SUFFIX to
# TO_STEPS with the weighted recipe (--first-weight 24, LR -> LR_MIN), then the protocol at T=8
# (eval seed 0) on the new file. One core; the session scripts run two of these side by side.
# Usage: data/logs/wide_stage.sh FROM_SUFFIX TO_STEPS TAG LR LR_MIN LABEL SESSION [train flags...]
#   data/logs/wide_stage.sh -48k-widefirst24lr2-2 52000 widefirst24lr2-3 2e-4 2e-5 lr2 twentythird
#   -> data/checkpoints/pad_cpu_cube-single-noisy-52k-widefirst24lr2-3.pt (log: data/logs/wide_52k_lr2_twentythird.out)
#   -> data/results/pad_cpu_cube-single-noisy-52k-widefirst24lr2-3-T8.json (log: data/logs/eval_noisy_52k_widefirst24lr2-3_T8_twentythird.out)
set -e
cd "$(dirname "$0")/../.."
from=$1; to=$2; tag=$3; lr=$4; lr_min=$5; label=$6; session=$7; shift 7   # the rest: more train flags
k=$((to / 1000))k
data/logs/branch_cpu.sh noisy $from $to $tag --lr $lr --lr-min $lr_min --first-weight 24 --preset cpu-wide "$@" \
  > data/logs/wide_${k}_${label}_$session.out 2>&1
data/logs/eval_run.sh pad_cpu_cube-single-noisy-$k-$tag --refine-steps 8 \
  --out data/results/pad_cpu_cube-single-noisy-$k-$tag-T8.json > data/logs/eval_noisy_${k}_${tag}_T8_$session.out 2>&1
