#!/usr/bin/env bash
# Levers L21, L22: g trained afresh for 40,000 steps (as long as the shipped g has seen) with k=4, then
# the control k=1, each on the lever set. One core, ~21 min.
set -e
cd "$(dirname "$0")/../.."
data/logs/idm_gap.sh noisy -40k-lowlr2 4 40000
data/logs/lever.sh L21_noisy40k_lowlr2_idmgap4_40k data/checkpoints/pad_cpu_cube-single-noisy-40k-lowlr2-idmgap4-40k.pt
data/logs/idm_gap.sh noisy -40k-lowlr2 1 40000
data/logs/lever.sh L22_noisy40k_lowlr2_idmgap1_40k data/checkpoints/pad_cpu_cube-single-noisy-40k-lowlr2-idmgap1-40k.pt
