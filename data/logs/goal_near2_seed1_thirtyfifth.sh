#!/usr/bin/env bash
# G11 (thirty-fifth session; named in data/experiments.md before it ran): G10's recipe
# (data/logs/goal_near2_thirtyfirst.sh) on a second draw of windows, --seed 1 in both stages, one
# core, then the eval-seed-2 read at T=8 (one thread). A stage stopped at a session's end resumes from
# its last checkpoint when this script is run again (a finished stage writes nothing); a partial read
# continues from its last finished task.
# Needs ...-44k-widefirst24lr2.pt (git show 2913211:data/checkpoints/pad_cpu_cube-single-noisy-44k-widefirst24lr2.pt).
# Usage: nohup data/logs/goal_near2_seed1_thirtyfifth.sh > data/logs/goal_near2_seed1_thirtyfifth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
data/logs/g11_stages.sh   # its two stages (the same commands and logs since the thirty-fifth session)
out=data/results/pad_cpu_cube-single-noisy-52k-widegoal12lr1-near1x2-seed1-T8-evalseed2.json
[ -e $out ] || data/logs/eval_run.sh pad_cpu_cube-single-noisy-52k-widegoal12lr1-near1x2-seed1 --refine-steps 8 --seed 2 \
  --out $out >> data/logs/eval_noisy_52k_widegoal12lr1-near1x2-seed1_T8_evalseed2_thirtyfifth.out 2>&1
