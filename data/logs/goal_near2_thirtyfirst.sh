#!/usr/bin/env bash
# G10 (thirty-first session; named in data/experiments.md before it ran): the near-goal lever one stage
# earlier. E36's stage with --goal-min 1 (E34's 44K file + 4,000 at 1e-4 -> 1e-5), then G7's stage on
# that file (--goal-weight 12 --goal-min 1), one core each in turn, then the eval-seed-2 read at T=8
# (one thread). A stage stopped at a session's end resumes from its last checkpoint when this script is
# run again (a finished stage writes nothing); a partial read continues from its last finished task.
# Needs ...-44k-widefirst24lr2.pt (git show 2913211:data/checkpoints/pad_cpu_cube-single-noisy-44k-widefirst24lr2.pt).
# Usage: nohup data/logs/goal_near2_thirtyfirst.sh > data/logs/goal_near2_thirtyfirst.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
wide="--lr 1e-4 --lr-min 1e-5 --first-weight 24 --preset cpu-wide --goal-min 1"
data/logs/branch_cpu.sh noisy -44k-widefirst24lr2 48000 widefirst24lr1-near1 $wide \
  >> data/logs/wide_48k_widefirst24lr1-near1_thirtyfirst.out 2>&1
data/logs/branch_cpu.sh noisy -48k-widefirst24lr1-near1 52000 widegoal12lr1-near1x2 $wide --goal-weight 12 \
  >> data/logs/wide_52k_widegoal12lr1-near1x2_thirtyfirst.out 2>&1
out=data/results/pad_cpu_cube-single-noisy-52k-widegoal12lr1-near1x2-T8-evalseed2.json
[ -e $out ] || data/logs/eval_run.sh pad_cpu_cube-single-noisy-52k-widegoal12lr1-near1x2 --refine-steps 8 --seed 2 \
  --out $out >> data/logs/eval_noisy_52k_widegoal12lr1-near1x2_T8_evalseed2_thirtyfirst.out 2>&1
