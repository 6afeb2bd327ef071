#!/usr/bin/env bash
# I1 (thirty-sixth session; named in data/experiments.md before it ran): the shipped noisy file's
# weights (G7, its full file) read on eval seed 2 at T=8 with B=128 candidates instead of 64 (the
# paper's B is 768), one thread. A stopped read continues from its last finished task.
# Usage: nohup data/logs/g7_b128_thirtysixth.sh > data/logs/g7_b128_thirtysixth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
out=data/results/pad_cpu_cube-single-noisy-52k-widegoal12lr1-near1-T8-B128-evalseed2.json
[ -e $out ] || data/logs/eval_run.sh pad_cpu_cube-single-noisy-52k-widegoal12lr1-near1 --refine-steps 8 --seed 2 \
  --num-candidates 128 --out $out
