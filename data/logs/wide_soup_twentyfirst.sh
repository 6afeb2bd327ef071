#!/usr/bin/env bash
# W3 (twenty-first session; named in data/experiments.md before it runs): E34c (E34's 44K stage
# again from its 40K file, --seed 2), then the uniform average of E34, E34b (--seed 1, trained by
# its own command in that paragraph) and E34c, planned with T=8, read on the protocol (eval seed 0).
# Needs E34's 40K file (data/logs/wide_noisy.sh regenerates it) and E34b's 44K file.
# Usage: nohup data/logs/wide_soup_twentyfirst.sh > data/logs/wide_soup_twentyfirst.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
ck=data/checkpoints/pad_cpu_cube-single-noisy
data/logs/branch_cpu.sh noisy -40k-widelowlr2 44000 widefirst24lr2-seed2 --lr 2e-4 --lr-min 2e-5 \
  --first-weight 24 --preset cpu-wide --seed 2
[ -e $ck-soup3wide.pt ] || .venv/bin/python -m pad_mini.checkpoint average $ck-44k-widefirst24lr2.pt \
  $ck-44k-widefirst24lr2-seed1.pt $ck-44k-widefirst24lr2-seed2.pt --out $ck-soup3wide.pt
.venv/bin/python -m pad_mini.checkpoint set-plan $ck-soup3wide.pt --out $ck-soup3wide.pt --refine-steps 8
data/logs/eval_run.sh pad_cpu_cube-single-noisy-soup3wide --threads ${EVAL_THREADS:-1}
