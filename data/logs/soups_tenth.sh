#!/usr/bin/env bash
# The tenth session's average (experiments.md S2): the six siblings from E12 with the first-latent weight
# (E20, E21, E20s, E25, E26, E27, from their branch_cpu.sh commands), T=8 stored, then the full protocol on
# eval seed 0 and eval seed 1 side by side (one core each, about 30 min).
# Usage: data/logs/soups_tenth.sh   -> data/results/pad_cpu_cube-single-noisy-soup6{,-evalseed1}.json
set -e
cd "$(dirname "$0")/../.."
P=data/checkpoints/pad_cpu_cube-single-noisy
[ -e $P-soup6.pt ] || .venv/bin/python -m pad_mini.checkpoint average $P-44k-first24lr2.pt $P-44k-first24lr4.pt \
  $P-44k-first24lr2-seed1.pt $P-44k-first24lr2-seed2.pt $P-44k-first24lr4-seed1.pt $P-44k-first24lr2-seed3.pt \
  --out $P-soup6.pt
.venv/bin/python -m pad_mini.checkpoint set-plan $P-soup6.pt --out $P-soup6.pt --refine-steps 8
data/logs/eval_run.sh pad_cpu_cube-single-noisy-soup6 > data/logs/eval_noisy_soup6_T8.out 2>&1 &
data/logs/eval_run.sh pad_cpu_cube-single-noisy-soup6 --seed 1 \
  --out data/results/pad_cpu_cube-single-noisy-soup6-evalseed1.json > data/logs/eval_noisy_soup6_T8_evalseed1.out 2>&1 &
wait
.venv/bin/python data/logs/reach_summary.py data/results/pad_cpu_cube-single-noisy-soup6.json \
  data/results/pad_cpu_cube-single-noisy-soup6-evalseed1.json
