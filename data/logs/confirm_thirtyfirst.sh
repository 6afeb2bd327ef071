#!/usr/bin/env bash
# The thirty-first session's confirmation (its rule, data/experiments.md): the best of A1, G8 and G9 on
# eval seed 2, read on eval seeds 0 and 1 at T=8 on the same kind of CPU (the family-25 AMD), one
# thread each, side by side. It ships only if its three seeds there have more successes than G7's 260.
# A read stopped at a session's end continues from its partial file when this script is run again.
# Usage: nohup data/logs/confirm_thirtyfirst.sh NAME > data/logs/confirm_thirtyfirst.out 2>&1 &
#   NAME: soup3near (A1), 52k-widegoal12lr1-seed2-near1 (G9) or 52k-widegoal12lr1-seed1-near1 (G8)
set -e
cd "$(dirname "$0")/../.."
name=$1
case $name in soup3near|52k-widegoal12lr1-seed2-near1|52k-widegoal12lr1-seed1-near1) ;;
  *) echo "NAME must be soup3near, 52k-widegoal12lr1-seed2-near1 or 52k-widegoal12lr1-seed1-near1, not '$name'" >&2; exit 2;; esac
for seed in 0 1; do
  out=data/results/pad_cpu_cube-single-noisy-$name-T8-evalseed$seed.json
  [ -e $out ] || data/logs/eval_run.sh pad_cpu_cube-single-noisy-$name --refine-steps 8 --seed $seed --out $out \
    >> data/logs/eval_noisy_${name}_T8_evalseed${seed}_thirtyfirst.out 2>&1 &
done
wait
