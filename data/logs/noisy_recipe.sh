#!/usr/bin/env bash
# The cycles behind the shipped noisy recipe, from scratch, for a variant given by train flags: 3
# standard cycles (8K at 1e-3 -> 1e-4, then 5e-4 -> 1e-4 to 16K and 24K), the low-lr cycles of E11
# and E12 (2e-4 -> 2e-5 to 32K, 1e-4 -> 1e-5 to 40K), then E20's 4K weighted updates (2e-4 ->
# 2e-5, --first-weight 24), into ...-noisy-{8k,16k,24k}-TAG, -32k-TAGlowlr, -40k-TAGlowlr2 and
# -44k-TAGfirst24lr2. Rerun it to resume: each step keeps what is on disk (checkpoints every 5 min),
# and a stage is skipped once a later stage's file exists, so the latest file alone resumes it.
# Usage: data/logs/noisy_recipe.sh TAG [train flags...]   (E32: strides_noisy_twelfth.sh, E34: wide_noisy.sh)
set -e
cd "$(dirname "$0")/../.."
t=$1; shift
ck=data/checkpoints/pad_cpu_cube-single-noisy
stages=(8k-$t 16k-$t 24k-$t 32k-${t}lowlr 40k-${t}lowlr2 44k-${t}first24lr2)
after() {  # true if a stage later than $1 (an index into stages) has a file: stage $1 is done
  for f in "${stages[@]:$(($1 + 1))}"; do [ -e $ck-$f.pt ] && return 0; done; return 1
}
first=$ck-8k-$t.pt
[ -e $first ] && resume=--resume || resume=
after 0 || .venv/bin/python -m pad_mini.train --dataset data/datasets/cube-single-noisy-v0.npz --preset cpu \
  --threads 1 --out $first $resume "$@"
after 1 || data/logs/branch_cpu.sh noisy -8k-$t 16000 $t "$@"
after 2 || data/logs/branch_cpu.sh noisy -16k-$t 24000 $t "$@"
after 3 || data/logs/branch_cpu.sh noisy -24k-$t 32000 ${t}lowlr --lr 2e-4 --lr-min 2e-5 "$@"
after 4 || data/logs/branch_cpu.sh noisy -32k-${t}lowlr 40000 ${t}lowlr2 --lr 1e-4 --lr-min 1e-5 "$@"
data/logs/branch_cpu.sh noisy -40k-${t}lowlr2 44000 ${t}first24lr2 --lr 2e-4 --lr-min 2e-5 --first-weight 24 "$@"
