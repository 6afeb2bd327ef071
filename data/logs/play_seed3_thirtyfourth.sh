#!/usr/bin/env bash
# Secondary read (thirty-fourth session; named in data/experiments.md before it ran): the shipped play
# file (E33, plan T=8 stored) on eval seed 3 on the family-25 AMD, one thread, beside noisy's seed-3
# read there (data/logs/noisy_seed3_thirtythird.sh), as the thirty-second session read both on family
# 26. Not part of the bar's rule (eval seeds 0-2). A read stopped at a session's end continues from
# its partial file when this script is run again.
# Usage: nohup data/logs/play_seed3_thirtyfourth.sh > data/logs/play_seed3_thirtyfourth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
out=data/results/pad_cpu_cube-single-play-T8-evalseed3-amd.json
[ -e $out ] || data/logs/eval_run.sh pad_cpu_cube-single-play --refine-steps 8 --seed 3 --out $out \
  >> data/logs/eval_play_T8_evalseed3_amd_thirtyfourth.out 2>&1
