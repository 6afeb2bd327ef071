#!/usr/bin/env bash
# B2's two reads after its protocol result (data/experiments.md, sixteenth session): eval seed 1 at
# T=8, then the mid-air drop count on tasks 1 and 5. One core, beside E34.
set -e
cd "$(dirname "$0")/../.."
data/logs/eval_run.sh pad_cpu_cube-single-noisy-44k-first24lr2b256 --refine-steps 8 --seed 1 \
  --out data/results/pad_cpu_cube-single-noisy-44k-first24lr2b256-T8-evalseed1.json > data/logs/eval_b2_evalseed1_sixteenth.out 2>&1
.venv/bin/python data/logs/drop_count.py --checkpoint data/checkpoints/pad_cpu_cube-single-noisy-44k-first24lr2b256.pt \
  --tasks 1 5 --refine-steps 8 > data/logs/drop_count_noisy_b2_candidates.out 2>&1
