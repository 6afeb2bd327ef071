#!/usr/bin/env bash
# Fine-tune a finished run's inverse dynamics on refined plans (f, E, p frozen) into NAME-idmref.pt.
# Usage: data/logs/idm_refined.sh play|noisy [SUFFIX of the source run, e.g. -16k]
set -e
cd "$(dirname "$0")/../.."
kind=$1; suf=${2:-}
src=data/checkpoints/pad_cpu_cube-single-$kind$suf.pt
.venv/bin/python -m pad_mini.train --dataset data/datasets/cube-single-$kind-v0.npz --threads 1 \
  --idm-from $src --idm-latents refined --idm-steps 2000 --out ${src%.pt}-idmref.pt
