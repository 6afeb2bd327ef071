#!/usr/bin/env bash
# E33 (thirteenth session, data/experiments.md): a second draw of E30's recipe (the shipped play file):
# E8 (-play-40k) + 4K updates at 2e-4 -> 2e-5 with --first-weight 24 and --seed 1 (another draw of
# windows), then g on refined plans, then the protocol at T=8, eval seed 0. How much of E30's 85 % is
# the recipe, how much its draw?
# Usage: nohup data/logs/play_seed1_thirteenth.sh > data/logs/play_seed1_thirteenth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
data/logs/branch_cpu.sh play -40k 44000 first24lr2-seed1 --lr 2e-4 --lr-min 2e-5 --first-weight 24 --seed 1
[ -e data/checkpoints/pad_cpu_cube-single-play-44k-first24lr2-seed1-idmref.pt ] || \
  data/logs/idm_refined.sh play -44k-first24lr2-seed1
data/logs/eval_run.sh pad_cpu_cube-single-play-44k-first24lr2-seed1-idmref --refine-steps 8 \
  --out data/results/pad_cpu_cube-single-play-44k-first24lr2-seed1-idmref-T8.json
