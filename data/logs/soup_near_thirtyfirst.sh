#!/usr/bin/env bash
# A1 (thirty-first session; named in data/experiments.md before it ran): the uniform average of the
# weights of G7, G8 and G9 (the near-goal stage, E36's 48K file + 4,000 updates with --goal-min 1, on
# three draws of windows: seeds 0, 1, 2), plan T=8 stored, read on eval seed 2 (one thread).
# Needs the three 52K files (goal_near_twentyninth.sh, goal_near_thirtieth.sh, goal_draw_thirtieth.sh 2
# regenerate them). Usage: nohup data/logs/soup_near_thirtyfirst.sh [EVAL_SEED, default 2] > data/logs/soup_near_thirtyfirst.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
seed=${1:-2}
ck=data/checkpoints/pad_cpu_cube-single-noisy
a1=${ck}-soup3near
srcs="$ck-52k-widegoal12lr1-near1.pt $ck-52k-widegoal12lr1-seed1-near1.pt $ck-52k-widegoal12lr1-seed2-near1.pt"
if [ ! -e $a1.pt ]; then
  # each source must be a finished stage (52,000 updates and g's 2,000 steps after them)
  .venv/bin/python -c "import sys, torch
for p in sys.argv[1:]:
    c = torch.load(p, map_location='cpu', weights_only=False)
    if (c['step'], c['idm_step']) != (52000, 2000):
        sys.exit(f'{p} is at update {c[\"step\"]} (g {c[\"idm_step\"]}): finish its stage first')" $srcs
  .venv/bin/python -m pad_mini.checkpoint average $srcs --out $a1.tmp.pt
  .venv/bin/python -m pad_mini.checkpoint set-plan $a1.tmp.pt --out $a1.pt --refine-steps 8
  rm $a1.tmp.pt
fi
out=data/results/pad_cpu_cube-single-noisy-soup3near-evalseed$seed.json
[ -e $out ] || data/logs/eval_run.sh pad_cpu_cube-single-noisy-soup3near --seed $seed --out $out \
  >> data/logs/eval_noisy_soup3near_evalseed${seed}_thirtyfirst.out 2>&1
