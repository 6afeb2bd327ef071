#!/usr/bin/env bash
# The videos of the shipped checkpoints: the first protocol episode (seed 0) of each task, goal | live.
# Usage: data/logs/videos.sh play|noisy   -> data/videos/KIND/task{1..5}.mp4 (+ results/videos_KIND.json)
set -e
cd "$(dirname "$0")/../.."
kind=$1
.venv/bin/python -m pad_mini.evaluate --checkpoint data/checkpoints/pad_cpu_cube-single-$kind.pt --episodes 1 \
  --seed 0 --threads 1 --num-candidates 64 --video-dir data/videos/$kind --out data/results/videos_$kind.json
