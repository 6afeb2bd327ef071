#!/usr/bin/env bash
# G11's two training stages (named in the thirty-fifth session): G10's recipe (data/logs/goal_near2_thirtyfirst.sh)
# with --seed 1 in both, one core. A finished stage writes nothing; a stopped one resumes from its last checkpoint.
# Called by data/logs/goal_near2_seed1_thirtyfifth.sh and data/logs/g11_thirtysixth.sh.
# Needs ...-44k-widefirst24lr2.pt (git show 2913211:data/checkpoints/pad_cpu_cube-single-noisy-44k-widefirst24lr2.pt).
set -e
cd "$(dirname "$0")/../.."
wide="--lr 1e-4 --lr-min 1e-5 --first-weight 24 --preset cpu-wide --goal-min 1 --seed 1"
data/logs/branch_cpu.sh noisy -44k-widefirst24lr2 48000 widefirst24lr1-near1-seed1 $wide \
  >> data/logs/wide_48k_widefirst24lr1-near1-seed1_thirtyfifth.out 2>&1
data/logs/branch_cpu.sh noisy -48k-widefirst24lr1-near1-seed1 52000 widegoal12lr1-near1x2-seed1 $wide --goal-weight 12 \
  >> data/logs/wide_52k_widegoal12lr1-near1x2-seed1_thirtyfifth.out 2>&1
