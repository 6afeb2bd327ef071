#!/usr/bin/env bash
# E31 (a lead, named in data/experiments.md before it runs): the cpu preset with E's conv strides
# (2, 1) (half the tokens: 0.21 against 0.40 s a step in the README's benchmark), trained on play
# from scratch as E1 -> E3r were (8K updates at 1e-3 -> 1e-4, 8K more at 5e-4 -> 1e-4, g on refined
# plans), then the protocol at T=2 (E3r: 33 %). Rerun it to resume: each step keeps what is on disk.
# Usage: nohup data/logs/strides_twelfth.sh > data/logs/strides_twelfth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
first=data/checkpoints/pad_cpu_cube-single-play-8k-s21.pt
[ -e $first ] && resume=--resume || resume=
.venv/bin/python -m pad_mini.train --dataset data/datasets/cube-single-play-v0.npz --preset cpu \
  --threads 1 --conv-strides 2 1 --out $first $resume
data/logs/branch_cpu.sh play -8k-s21 16000 s21 --conv-strides 2 1
[ -e data/checkpoints/pad_cpu_cube-single-play-16k-s21-idmref.pt ] || data/logs/idm_refined.sh play -16k-s21
[ -e data/results/pad_cpu_cube-single-play-16k-s21-idmref.json ] || \
  data/logs/eval_run.sh pad_cpu_cube-single-play-16k-s21-idmref
