#!/usr/bin/env bash
# E32 (a lead over several sessions, named in data/experiments.md before it runs): noisy from
# scratch with E's conv strides (2, 1), through the cycles behind the shipped noisy recipe: 3
# standard cycles (8K at 1e-3 -> 1e-4, then 5e-4 -> 1e-4 to 16K and 24K), the low-lr cycles of E11
# and E12 (2e-4 -> 2e-5 to 32K, 1e-4 -> 1e-5 to 40K), then E20's 4K weighted updates (2e-4 ->
# 2e-5, --first-weight 24). Rerun it to resume: each step keeps what is on disk (checkpoints every
# 5 min), and a stage is skipped once a later stage's file exists, so the latest file alone resumes it.
# Usage: nohup data/logs/strides_noisy_twelfth.sh > data/logs/strides_noisy_twelfth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
s="--conv-strides 2 1"
ck=data/checkpoints/pad_cpu_cube-single-noisy
stages=(8k-s21 16k-s21 24k-s21 32k-s21lowlr 40k-s21lowlr2 44k-s21first24lr2)
after() {  # true if a stage later than $1 (an index into stages) has a file: stage $1 is done
  for f in "${stages[@]:$(($1 + 1))}"; do [ -e $ck-$f.pt ] && return 0; done; return 1
}
first=$ck-8k-s21.pt
[ -e $first ] && resume=--resume || resume=
after 0 || .venv/bin/python -m pad_mini.train --dataset data/datasets/cube-single-noisy-v0.npz --preset cpu \
  --threads 1 $s --out $first $resume
after 1 || data/logs/branch_cpu.sh noisy -8k-s21 16000 s21 $s
after 2 || data/logs/branch_cpu.sh noisy -16k-s21 24000 s21 $s
after 3 || data/logs/branch_cpu.sh noisy -24k-s21 32000 s21lowlr --lr 2e-4 --lr-min 2e-5 $s
after 4 || data/logs/branch_cpu.sh noisy -32k-s21lowlr 40000 s21lowlr2 --lr 1e-4 --lr-min 1e-5 $s
data/logs/branch_cpu.sh noisy -40k-s21lowlr2 44000 s21first24lr2 --lr 2e-4 --lr-min 2e-5 --first-weight 24 $s
