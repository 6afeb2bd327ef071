#!/usr/bin/env bash
# The tenth session's leads after S2 (experiments.md): is S1's gain its three members or the average of any three?
# S3 = the average of the three newer siblings (E25, E26, E27), and each of them alone, all at T=8 on the protocol
# (eval seed 0), two at a time (one core each, about 30 min a pair).
# Usage: data/logs/leads_tenth.sh   -> data/results/pad_cpu_cube-single-noisy-{soup3b,44k-*-seed*-T8}.json
set -e
cd "$(dirname "$0")/../.."
P=data/checkpoints/pad_cpu_cube-single-noisy
N=pad_cpu_cube-single-noisy
[ -e $P-soup3b.pt ] || .venv/bin/python -m pad_mini.checkpoint average $P-44k-first24lr2-seed2.pt \
  $P-44k-first24lr4-seed1.pt $P-44k-first24lr2-seed3.pt --out $P-soup3b.pt
.venv/bin/python -m pad_mini.checkpoint set-plan $P-soup3b.pt --out $P-soup3b.pt --refine-steps 8
one() {  # one NAME: the checkpoint NAME at T=8 on the protocol, eval seed 0
  data/logs/eval_run.sh $1 --refine-steps 8 --out data/results/$1-T8.json > data/logs/eval_${1#$N-}_T8.out 2>&1
}
one $N-soup3b & one $N-44k-first24lr2-seed2 & wait
one $N-44k-first24lr4-seed1 & one $N-44k-first24lr2-seed3 & wait
.venv/bin/python data/logs/reach_summary.py data/results/$N-soup3b-T8.json data/results/$N-44k-first24lr2-seed2-T8.json \
  data/results/$N-44k-first24lr4-seed1-T8.json data/results/$N-44k-first24lr2-seed3-T8.json
