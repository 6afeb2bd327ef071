#!/usr/bin/env bash
# Secondary read (thirty-third session; named in data/experiments.md before it ran): the shipped noisy
# file (G7, plan T=8 stored) on eval seed 3 on the family-25 AMD, one thread, as the thirty-second
# session read it on family 26. Not part of the bar's rule (eval seeds 0-2). A read stopped at a
# session's end continues from its partial file when this script is run again.
# Usage: nohup data/logs/noisy_seed3_thirtythird.sh > data/logs/noisy_seed3_thirtythird.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
out=data/results/pad_cpu_cube-single-noisy-T8-evalseed3-amd.json
[ -e $out ] || data/logs/eval_run.sh pad_cpu_cube-single-noisy --refine-steps 8 --seed 3 --out $out \
  >> data/logs/eval_noisy_T8_evalseed3_amd_thirtythird.out 2>&1
