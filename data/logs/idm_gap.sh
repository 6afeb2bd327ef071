#!/usr/bin/env bash
# A fresh inverse dynamics g(z_t, z_{t+k}) -> the s actions after z_t, read off the plan latent k
# transitions ahead instead of the next one (f, E, p frozen; encoded latents), into NAME-idmgapK.pt
# (NAME-idmgapK-Sk.pt for S thousand steps other than the default 4000).
# Usage: data/logs/idm_gap.sh play|noisy SUFFIX K [STEPS, default 4000]
#   data/logs/idm_gap.sh noisy -40k-lowlr2 4      # -> ...-noisy-40k-lowlr2-idmgap4.pt
#   data/logs/idm_gap.sh noisy -40k-lowlr2 1      # the control: a fresh g of the paper's kind, same steps
set -e
cd "$(dirname "$0")/../.."
kind=$1; suf=$2; k=$3; steps=${4:-4000}
tag=$([ $steps = 4000 ] || echo -$((steps / 1000))k)
src=data/checkpoints/pad_cpu_cube-single-$kind$suf.pt
.venv/bin/python -m pad_mini.train --dataset data/datasets/cube-single-$kind-v0.npz --threads 1 \
  --idm-from $src --idm-latents encoded --idm-gap $k --idm-steps $steps --out ${src%.pt}-idmgap$k$tag.pt
