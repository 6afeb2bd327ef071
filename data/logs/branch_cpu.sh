#!/usr/bin/env bash
# Like continue_cpu.sh, but a lever: the new cycle gets extra train flags and its own name, so the
# standard cycle from the same state can be compared with it. One core.
# Usage: data/logs/branch_cpu.sh play|noisy FROM_SUFFIX TO_STEPS TAG [train flags...]
#   data/logs/branch_cpu.sh noisy -32k 40000 lowlr --lr 2e-4 --lr-min 2e-5   # -> ...-noisy-40k-lowlr.pt
set -e
cd "$(dirname "$0")/../.."
kind=$1; from=$2; to=$3; tag=$4; shift 4
src=data/checkpoints/pad_cpu_cube-single-$kind$from
dst=data/checkpoints/pad_cpu_cube-single-$kind-$((to / 1000))k-$tag
[ -e $dst.pt ] || { cp $src.pt $dst.pt; cp $src.log.jsonl $dst.log.jsonl; }
.venv/bin/python -m pad_mini.train --dataset data/datasets/cube-single-$kind-v0.npz --preset cpu \
  --threads 1 --steps $to --resume --out $dst.pt "$@"
