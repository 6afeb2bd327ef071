#!/usr/bin/env bash
# G8 (thirtieth session; named in data/experiments.md before it ran): G5's stage (G2's flags with
# --seed 1, another draw of windows) with the nearest goal one latent ahead (--goal-min 1), on one
# core, then its eval-seed-2 read at T=8 (one thread). G8 is to G5 what G7 is to G2: the same draws
# of windows with only the goal range changed, so G8 - G5 on eval seed 2 is the lever's effect on a
# second draw (G7 - G2 there: +5).
#   G8: E36's 48K file + 4,000 updates with G2's flags, --seed 1 and --goal-min 1
# Needs ...-48k-widefirst24lr1.pt (data/logs/confirm_goal_twentyfifth.sh regenerates it).
# Usage: nohup data/logs/goal_near_thirtieth.sh > data/logs/goal_near_thirtieth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
tag=widegoal12lr1-seed1-near1
data/logs/branch_cpu.sh noisy -48k-widefirst24lr1 52000 $tag --lr 1e-4 --lr-min 1e-5 --first-weight 24 \
  --preset cpu-wide --goal-weight 12 --seed 1 --goal-min 1 > data/logs/wide_52k_${tag}_thirtieth.out 2>&1
data/logs/eval_run.sh pad_cpu_cube-single-noisy-52k-$tag --refine-steps 8 --seed 2 \
  --out data/results/pad_cpu_cube-single-noisy-52k-$tag-T8-evalseed2.json \
  > data/logs/eval_noisy_52k_${tag}_T8_evalseed2_thirtieth.out 2>&1
