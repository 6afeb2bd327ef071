#!/usr/bin/env bash
# The commands that trained the shipped cpu checkpoints (one core each, side by side).
# Usage: data/logs/train_cpu.sh play|noisy   (add --resume to continue a stopped run)
set -e
cd "$(dirname "$0")/../.."
kind=$1; shift
.venv/bin/python -m pad_mini.train --dataset data/datasets/cube-single-$kind-v0.npz --preset cpu \
  --threads 1 --out data/checkpoints/pad_cpu_cube-single-$kind.pt "$@"
