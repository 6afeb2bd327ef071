#!/usr/bin/env bash
# G9 (thirtieth session; named in data/experiments.md before it ran): a third draw of windows for the
# near-goal stage, G7's recipe with --seed 2 (the draw G6 was to have without --goal-min), on one
# core, then its eval-seed-2 read at T=8 (one thread). With G7 (seed 0) and G8 (seed 1) it gives
# the lever's spread over three draws, and three siblings for a weight average next.
#   G9: E36's 48K file + 4,000 updates with G2's flags, --seed 2 and --goal-min 1
# A stage stopped at a session's end resumes from its last checkpoint when this script is run again
# (continue_cpu.sh trains with --resume); a finished read is skipped, a partial one continues.
# Needs ...-48k-widefirst24lr1.pt (data/logs/confirm_goal_twentyfifth.sh regenerates it).
# Usage: nohup data/logs/goal_draw_thirtieth.sh > data/logs/goal_draw_thirtieth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
tag=widegoal12lr1-seed2-near1
data/logs/branch_cpu.sh noisy -48k-widefirst24lr1 52000 $tag --lr 1e-4 --lr-min 1e-5 --first-weight 24 \
  --preset cpu-wide --goal-weight 12 --seed 2 --goal-min 1 >> data/logs/wide_52k_${tag}_thirtieth.out 2>&1
out=data/results/pad_cpu_cube-single-noisy-52k-$tag-T8-evalseed2.json
[ -e $out ] || data/logs/eval_run.sh pad_cpu_cube-single-noisy-52k-$tag --refine-steps 8 --seed 2 --out $out \
  >> data/logs/eval_noisy_52k_${tag}_T8_evalseed2_thirtieth.out 2>&1
