#!/usr/bin/env bash
# E30 (a lead, named in data/experiments.md before it runs): the first-latent weight on play.
# Waits for the play training split (being regenerated), then E8 (-play-40k) + 4K updates at
# 2e-4 -> 2e-5 with --first-weight 24 (E20's recipe on noisy), then g on refined plans (E8r's step).
# Usage: nohup data/logs/play_first24_eleventh.sh > data/logs/play_first24_eleventh.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
while pgrep -f "pad_mini.data generate --dataset cube-single-play" > /dev/null; do sleep 30; done
test -e data/datasets/cube-single-play-v0.npz || { echo "no play dataset: regenerate it (data/README.md)"; exit 2; }
data/logs/branch_cpu.sh play -40k 44000 first24lr2 --lr 2e-4 --lr-min 2e-5 --first-weight 24
data/logs/idm_refined.sh play -44k-first24lr2
