#!/usr/bin/env bash
# G8 / G9 (thirtieth session; named in data/experiments.md before they ran): the near-goal stage
# (G7's recipe: E36's 48K file + 4,000 updates with G2's flags and --goal-min 1) on another draw of
# training windows, on one core, then its eval-seed-2 read at T=8 (one thread).
#   SEED 1: G8, G5's draws (G8 - G5 on eval seed 2 is the lever's effect on a second draw; G7 - G2: +5)
#   SEED 2: G9, the draw G6 was to have had; with G7 and G8, three siblings for a weight average
# A stage stopped at a session's end resumes from its last checkpoint when this script is run again
# (continue_cpu.sh trains with --resume; a finished stage writes nothing); a finished read is
# skipped, a partial one continues from its last finished task.
# Needs ...-48k-widefirst24lr1.pt (data/logs/confirm_goal_twentyfifth.sh regenerates it).
# Usage: nohup data/logs/goal_draw_thirtieth.sh [SEED, default 2] > data/logs/goal_draw_thirtieth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
seed=${1:-2}
tag=widegoal12lr1-seed$seed-near1
data/logs/branch_cpu.sh noisy -48k-widefirst24lr1 52000 $tag --lr 1e-4 --lr-min 1e-5 --first-weight 24 \
  --preset cpu-wide --goal-weight 12 --seed $seed --goal-min 1 >> data/logs/wide_52k_${tag}_thirtieth.out 2>&1
out=data/results/pad_cpu_cube-single-noisy-52k-$tag-T8-evalseed2.json
[ -e $out ] || data/logs/eval_run.sh pad_cpu_cube-single-noisy-52k-$tag --refine-steps 8 --seed 2 --out $out \
  >> data/logs/eval_noisy_52k_${tag}_T8_evalseed2_thirtieth.out 2>&1
