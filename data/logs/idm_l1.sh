#!/usr/bin/env bash
# Fine-tune a finished run's inverse dynamics with an L1 loss (the conditional median of the recorded
# actions, robust to the noisy data's random actions; f, E, p frozen) into NAME-idml1.pt
# (encoded latents) or NAME-idmrefl1.pt (encoded + refined latents).
# Usage: data/logs/idm_l1.sh play|noisy [SUFFIX of the source run, e.g. -16k] [encoded|refined]
set -e
cd "$(dirname "$0")/../.."
kind=$1; suf=${2:-}; lat=${3:-encoded}
src=data/checkpoints/pad_cpu_cube-single-$kind$suf.pt
tag=$([ "$lat" = refined ] && echo idmrefl1 || echo idml1)
.venv/bin/python -m pad_mini.train --dataset data/datasets/cube-single-$kind-v0.npz --threads 1 \
  --idm-from $src --idm-latents $lat --idm-loss l1 --idm-steps 2000 --out ${src%.pt}-$tag.pt
