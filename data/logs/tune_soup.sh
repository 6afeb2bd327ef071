#!/usr/bin/env bash
# A new noisy run from the weights of an average (`python -m pad_mini.checkpoint average`): fresh
# optimizers, one cosine cycle from the average's step to TO_STEPS, then g fine-tuned again. One core.
# Usage: data/logs/tune_soup.sh SOURCE_NAME TO_STEPS TAG [train flags...]
#   data/logs/tune_soup.sh pad_cpu_cube-single-noisy-soup3 48000 soup3-lr1 --lr 1e-4 --lr-min 1e-5 --first-weight 24
#   -> data/checkpoints/pad_cpu_cube-single-noisy-48k-soup3-lr1.pt
set -e
cd "$(dirname "$0")/../.."
src=$1; to=$2; tag=$3; shift 3
.venv/bin/python -m pad_mini.train --dataset data/datasets/cube-single-noisy-v0.npz --preset cpu \
  --threads 1 --steps $to --init-from data/checkpoints/$src.pt \
  --out data/checkpoints/pad_cpu_cube-single-noisy-$((to / 1000))k-$tag.pt "$@"
