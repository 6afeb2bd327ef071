#!/usr/bin/env bash
# The commands that produced data/results/pad_cpu_*.json, curve_*.json and data/videos/.
# Usage: data/logs/eval_cpu.sh play|noisy
set -e
cd "$(dirname "$0")/../.."
kind=$1
ck=data/checkpoints/pad_cpu_cube-single-$kind.pt
# full protocol: 5 tasks x 20 episodes, one final checkpoint, seed 0
.venv/bin/python -m pad_mini.evaluate --checkpoint $ck --episodes 20 --seed 0 --threads 1 --num-candidates 64 \
  --video-dir data/videos/$kind --out data/results/pad_cpu_cube-single-$kind.json
# learning curve over the run's snapshots (fixed small set: 2 episodes a task, 4 scenes per k)
.venv/bin/python -m pad_mini.curve --run $ck --val data/datasets/cube-single-$kind-v0-val.npz \
  --episodes 2 --scenes 4 --threads 1 --num-candidates 64 --out data/results/curve_$kind.json --plot data/figures/curve_$kind.png
