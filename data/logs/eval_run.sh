#!/usr/bin/env bash
# The full protocol (5 tasks x 20 episodes, seed 0, B=64) on any checkpoint of data/checkpoints/.
# Usage: data/logs/eval_run.sh NAME [evaluate flags...]  -> data/results/NAME.json
set -e
cd "$(dirname "$0")/../.."
name=$1; shift
.venv/bin/python -m pad_mini.evaluate --checkpoint data/checkpoints/$name.pt --episodes 20 --seed 0 --threads 1 \
  --num-candidates 64 --out data/results/$name.json "$@"
