#!/usr/bin/env bash
# The bar on one kind of CPU (thirty-first session; named in data/experiments.md before it ran): the
# shipped play file (E33, plan T=8 stored) read on eval seeds 0, 1 and 2 on the family-25 AMD EPYC,
# where noisy's G7 was read, one thread, one seed after another. Play's shipped file does not change.
# A read stopped at a session's end continues from its partial file when this script is run again.
# Usage: nohup data/logs/play_amd_thirtyfirst.sh > data/logs/play_amd_thirtyfirst.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
for seed in 0 1 2; do
  out=data/results/pad_cpu_cube-single-play-T8-evalseed$seed-amd.json
  [ -e $out ] || data/logs/eval_run.sh pad_cpu_cube-single-play --refine-steps 8 --seed $seed --out $out \
    >> data/logs/eval_play_T8_evalseed${seed}_amd_thirtyfirst.out 2>&1
done
