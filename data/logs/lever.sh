#!/usr/bin/env bash
# One inference lever on the lever-search set: 5 tasks x 4 episodes with seed 1 (disjoint from the
# protocol's seed-0 episodes, so the search does not tune on the reported numbers). One core.
# Usage: data/logs/lever.sh NAME CHECKPOINT [evaluate flags...]   -> data/results/levers/NAME.json
set -e
cd "$(dirname "$0")/../.."
name=$1; ck=$2; shift 2
mkdir -p data/results/levers
.venv/bin/python -m pad_mini.evaluate --checkpoint $ck --episodes 4 --seed 1 --threads 1 --envs 4 \
  --num-candidates 64 --out data/results/levers/$name.json "$@"
