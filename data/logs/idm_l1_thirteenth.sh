#!/usr/bin/env bash
# R2 (thirteenth session, data/experiments.md): the shipped noisy weights (S1, `noisy-soup3`) with g
# fine-tuned 2,000 steps on encoded latents with the L1 loss (the conditional median action, robust
# to the noisy data's gripper jitter and 10 % random actions), then the protocol at T=8, eval seed 0.
# Usage: nohup data/logs/idm_l1_thirteenth.sh > data/logs/idm_l1_thirteenth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
src=data/checkpoints/pad_cpu_cube-single-noisy-soup3.pt
out=data/checkpoints/pad_cpu_cube-single-noisy-soup3-idml1.pt
[ -e $out ] || .venv/bin/python -m pad_mini.train --dataset data/datasets/cube-single-noisy-v0.npz --threads 1 \
  --idm-from $src --idm-latents encoded --idm-loss l1 --idm-steps 2000 --out $out
data/logs/eval_run.sh pad_cpu_cube-single-noisy-soup3-idml1 --refine-steps 8 \
  --out data/results/pad_cpu_cube-single-noisy-soup3-idml1-T8.json
