#!/usr/bin/env bash
# The commands that regenerated the two full datasets (timed; output in data/logs/gen_*.log).
set -e
cd "$(dirname "$0")/../.."
for name in cube-single-play-v0 cube-single-noisy-v0; do
  /usr/bin/time -v .venv/bin/python -m pad_mini.data generate --dataset $name --episodes 1000 --seed 0 \
    --out data/datasets/$name.npz --workers 2 > data/logs/gen_$name.log 2>&1
done
