#!/usr/bin/env bash
# Lever L23: a finished run's own g fine-tuned STEPS more steps on encoded latents (f, E, p frozen),
# into NAME-idmmoreSk.pt, then on the lever set. One core.
# Usage: data/logs/idm_longer.sh play|noisy SUFFIX STEPS LEVER_NAME
#   data/logs/idm_longer.sh noisy -40k-lowlr2 40000 L23_noisy40k_lowlr2_idmmore40k
set -e
cd "$(dirname "$0")/../.."
kind=$1; suf=$2; steps=$3; name=$4
src=data/checkpoints/pad_cpu_cube-single-$kind$suf.pt
out=${src%.pt}-idmmore$((steps / 1000))k.pt
.venv/bin/python -m pad_mini.train --dataset data/datasets/cube-single-$kind-v0.npz --threads 1 \
  --idm-from $src --idm-latents encoded --idm-steps $steps --out $out
data/logs/lever.sh $name $out
