#!/usr/bin/env bash
# Continue a finished cpu run to more updates with a new cosine cycle (5e-4 -> 1e-4 over the added
# steps, then g fine-tuned again), into a new file, so the source checkpoint stays as it was.
# One core; play and noisy can run side by side.
# Usage: data/logs/continue_cpu.sh play|noisy FROM_SUFFIX TO_STEPS
#   data/logs/continue_cpu.sh play "" 16000      # pad_cpu_cube-single-play.pt (8K) -> ...-play-16k.pt
#   data/logs/continue_cpu.sh play -16k 24000    # ...-play-16k.pt -> ...-play-24k.pt
# Extra train flags after TO_STEPS override these (the last --lr wins); TAG=-name in the
# environment names the new file ...-<TO>k-name (data/logs/branch_cpu.sh does both).
set -e
cd "$(dirname "$0")/../.."
kind=$1; from=$2; to=$3; shift 3
src=data/checkpoints/pad_cpu_cube-single-$kind$from
dst=data/checkpoints/pad_cpu_cube-single-$kind-$((to / 1000))k${TAG:-}
[ -e $dst.pt ] || { cp $src.pt $dst.pt; cp $src.log.jsonl $dst.log.jsonl; }
.venv/bin/python -m pad_mini.train --dataset data/datasets/cube-single-$kind-v0.npz --preset cpu \
  --threads 1 --steps $to --lr 5e-4 --resume --out $dst.pt "$@"
