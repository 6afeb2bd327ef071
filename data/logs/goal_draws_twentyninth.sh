#!/usr/bin/env bash
# G5 / G6 (twenty-ninth session; named in data/experiments.md before they ran): two more draws of
# G2's recipe, side by side on one core each, then each read on eval seed 2 at T=8 (one thread
# each, side by side), the seed where E35, G2, G3 and G4 have reads on the family-25 AMD.
#   G5: E36's 48K file + 4,000 updates with G2's flags and --seed 1 (another draw of windows)
#   G6: the same with --seed 2
# Needs ...-48k-widefirst24lr1.pt (data/logs/confirm_goal_twentyfifth.sh regenerates it).
# Usage: nohup data/logs/goal_draws_twentyninth.sh > data/logs/goal_draws_twentyninth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
stage() {  # SEED: one 52K stage from E36's 48K file, then its eval-seed-2 read
  local tag=widegoal12lr1-seed$1
  data/logs/branch_cpu.sh noisy -48k-widefirst24lr1 52000 $tag --lr 1e-4 --lr-min 1e-5 --first-weight 24 \
    --preset cpu-wide --goal-weight 12 --seed $1 > data/logs/wide_52k_${tag}_twentyninth.out 2>&1
  data/logs/eval_run.sh pad_cpu_cube-single-noisy-52k-$tag --refine-steps 8 --seed 2 \
    --out data/results/pad_cpu_cube-single-noisy-52k-$tag-T8-evalseed2.json \
    > data/logs/eval_noisy_52k_${tag}_T8_evalseed2_twentyninth.out 2>&1
}
stage 1 &
a=$!
stage 2 &
b=$!
wait $a; wait $b   # a failed stage fails the script
