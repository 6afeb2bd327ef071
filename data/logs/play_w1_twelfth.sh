#!/usr/bin/env bash
# E30c (E30's control, named in data/experiments.md before it runs): the same 4K updates from E8 at
# 2e-4 -> 2e-5 with weight 1 (the paper's plain mean), then g on refined plans, then the protocol
# at T=8, eval seed 0: is E30's gain the weight or the 4K more low-lr updates?
# Usage: nohup data/logs/play_w1_twelfth.sh > data/logs/play_w1_twelfth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
data/logs/branch_cpu.sh play -40k 44000 w1lr2 --lr 2e-4 --lr-min 2e-5
[ -e data/checkpoints/pad_cpu_cube-single-play-44k-w1lr2-idmref.pt ] || data/logs/idm_refined.sh play -44k-w1lr2
data/logs/eval_run.sh pad_cpu_cube-single-play-44k-w1lr2-idmref --refine-steps 8 \
  --out data/results/pad_cpu_cube-single-play-44k-w1lr2-idmref-T8.json
