#!/usr/bin/env bash
# E34 (the capacity lever, a lead over several sessions, named in data/experiments.md before it
# runs): noisy from scratch with the cpu-wide preset (d 64, width 256, E's conv strides (2, 1);
# pad_mini/config.py) through the cycles behind the shipped noisy recipe, as E32's script: 3
# standard cycles (8K at 1e-3 -> 1e-4, then 5e-4 -> 1e-4 to 16K and 24K), the low-lr cycles of E11
# and E12 (2e-4 -> 2e-5 to 32K, 1e-4 -> 1e-5 to 40K), then E20's 4K weighted updates (2e-4 ->
# 2e-5, --first-weight 24). Rerun it to resume: each step keeps what is on disk (checkpoints every
# 5 min), and a stage is skipped once a later stage's file exists, so the latest file alone resumes it.
# Usage: nohup data/logs/wide_noisy.sh > data/logs/wide_noisy_<session>.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
p="--preset cpu-wide"
ck=data/checkpoints/pad_cpu_cube-single-noisy
stages=(8k-wide 16k-wide 24k-wide 32k-widelowlr 40k-widelowlr2 44k-widefirst24lr2)
after() {  # true if a stage later than $1 (an index into stages) has a file: stage $1 is done
  for f in "${stages[@]:$(($1 + 1))}"; do [ -e $ck-$f.pt ] && return 0; done; return 1
}
first=$ck-8k-wide.pt
[ -e $first ] && resume=--resume || resume=
after 0 || .venv/bin/python -m pad_mini.train --dataset data/datasets/cube-single-noisy-v0.npz $p \
  --threads 1 --out $first $resume
after 1 || data/logs/branch_cpu.sh noisy -8k-wide 16000 wide $p
after 2 || data/logs/branch_cpu.sh noisy -16k-wide 24000 wide $p
after 3 || data/logs/branch_cpu.sh noisy -24k-wide 32000 widelowlr --lr 2e-4 --lr-min 2e-5 $p
after 4 || data/logs/branch_cpu.sh noisy -32k-widelowlr 40000 widelowlr2 --lr 1e-4 --lr-min 1e-5 $p
data/logs/branch_cpu.sh noisy -40k-widelowlr2 44000 widefirst24lr2 --lr 2e-4 --lr-min 2e-5 --first-weight 24 $p
