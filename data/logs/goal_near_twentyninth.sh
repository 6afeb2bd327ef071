#!/usr/bin/env bash
# G7 (twenty-ninth session; named in data/experiments.md before it ran): G2's stage with the nearest
# goal one latent ahead instead of P_max = 4 (--goal-min 1: G in [1, H] for [P_max, H], Sec. 4.3),
# on one core, then its eval-seed-2 read at T=8 (one thread), beside G5 (goal_draws_twentyninth.sh).
#   G7: E36's 48K file + 4,000 updates with G2's flags (its seed, so G2's draws of windows) and --goal-min 1
# Needs ...-48k-widefirst24lr1.pt (data/logs/confirm_goal_twentyfifth.sh regenerates it).
# Usage: nohup data/logs/goal_near_twentyninth.sh > data/logs/goal_near_twentyninth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
tag=widegoal12lr1-near1
data/logs/branch_cpu.sh noisy -48k-widefirst24lr1 52000 $tag --lr 1e-4 --lr-min 1e-5 --first-weight 24 \
  --preset cpu-wide --goal-weight 12 --goal-min 1 > data/logs/wide_52k_${tag}_twentyninth.out 2>&1
data/logs/eval_run.sh pad_cpu_cube-single-noisy-52k-$tag --refine-steps 8 --seed 2 \
  --out data/results/pad_cpu_cube-single-noisy-52k-$tag-T8-evalseed2.json \
  > data/logs/eval_noisy_52k_${tag}_T8_evalseed2_twentyninth.out 2>&1
