#!/usr/bin/env bash
# G11 (named in the thirty-fifth session) resumed in the thirty-sixth: its two stages
# (data/logs/g11_stages.sh, the thirty-fifth session's commands and logs; a finished stage writes
# nothing, a stopped one resumes from its last checkpoint), then its eval-seed-2 read at T=8 split
# over the two cores (tasks 1-3 and 4-5, one thread each; a stopped part continues from its last
# finished task), merged by data/logs/merge_task_results.py into the one result.
# Needs the noisy split (fingerprint 165d3358c00265dd) and E34's 44K file
# (git show 2913211:data/checkpoints/pad_cpu_cube-single-noisy-44k-widefirst24lr2.pt).
# Usage: nohup data/logs/g11_thirtysixth.sh > data/logs/g11_thirtysixth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
data/logs/g11_stages.sh   # its two stages (the same commands and logs since the thirty-fifth session)
name=pad_cpu_cube-single-noisy-52k-widegoal12lr1-near1x2-seed1
out=data/results/$name-T8-evalseed2.json
[ -e $out ] && exit 0
for part in "1 2 3" "4 5"; do
  p=data/results/parts/$name-T8-evalseed2-tasks${part// /}.json
  [ -e $p ] || data/logs/eval_run.sh $name --refine-steps 8 --seed 2 --tasks $part --out $p \
    >> data/logs/eval_${name#pad_cpu_cube-single-}_T8_evalseed2_tasks${part// /}_thirtysixth.out 2>&1 &
done
wait
.venv/bin/python data/logs/merge_task_results.py data/results/parts/$name-T8-evalseed2-tasks{123,45}.json --out $out
