#!/usr/bin/env bash
# The ninth session's weight averages (experiments.md S1, L32-L34, L37): build each, store T=8, and run the
# lever set on it (S1's protocol runs: data/logs/eval_run.sh pad_cpu_cube-single-noisy-soup3 [--seed 1 --out ...]).
# Usage: data/logs/soups_ninth.sh   (the sources: E20, E21, E20s, E24, E25, from their branch_cpu.sh commands)
set -e
cd "$(dirname "$0")/../.."
P=data/checkpoints/pad_cpu_cube-single-noisy
soup() {  # soup NAME SOURCE_SUFFIX...
  name=$1; shift
  [ -e $P-$name.pt ] || .venv/bin/python -m pad_mini.checkpoint average "${@/#/$P}" --out $P-$name.pt
  .venv/bin/python -m pad_mini.checkpoint set-plan $P-$name.pt --out $P-$name.pt --refine-steps 8
}
soup soup3 -44k-first24lr2.pt -44k-first24lr4.pt -44k-first24lr2-seed1.pt           # S1 (shipped)
soup soup4 -44k-first24lr2.pt -44k-first24lr4.pt -44k-first24lr2-seed1.pt -44k-first24lr2T4.pt
soup soup2 -44k-first24lr2.pt -44k-first24lr4.pt
soup soup5 -44k-first24lr2.pt -44k-first24lr4.pt -44k-first24lr2-seed1.pt -44k-first24lr2-seed2.pt   # with E25
data/logs/lever.sh L32_noisy_soup3_T8 $P-soup3.pt
data/logs/lever.sh L33_noisy_soup4_T8 $P-soup4.pt
data/logs/lever.sh L34_noisy_soup2_T8 $P-soup2.pt
data/logs/lever.sh L37_noisy_soup5_T8 $P-soup5.pt
