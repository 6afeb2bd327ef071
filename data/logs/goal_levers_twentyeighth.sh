#!/usr/bin/env bash
# G3 / G4 (twenty-eighth session; named in data/experiments.md before they ran): the two untested
# levers of G2's line, side by side on one core each, then each read on eval seed 2 at T=8 (one
# thread each, side by side), the seed where E35 and G2 have paired reads on the family-25 AMD.
#   G3: G2's 52K file + 4,000 updates with G2's flags (1e-4 -> 1e-5, --goal-weight 12)
#   G4: E36's 48K file + 4,000 updates with --goal-weight 24 (otherwise G2's flags)
# Needs ...-52k-widegoal12lr1.pt (committed) and ...-48k-widefirst24lr1.pt (confirm_goal_twentyfifth.sh).
# It waits for G2's seed-2 result, so that it never runs beside that read.
# Usage: nohup data/logs/goal_levers_twentyeighth.sh > data/logs/goal_levers_twentyeighth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
until [ -e data/results/pad_cpu_cube-single-noisy-52k-widegoal12lr1-T8-evalseed2.json ]; do sleep 30; done
stage() {  # FROM_SUFFIX TO_STEPS TAG [train flags...]: one stage, then its eval-seed-2 read
  local from=$1 to=$2 tag=$3; shift 3
  local k=$((to / 1000))k
  data/logs/branch_cpu.sh noisy $from $to $tag --lr 1e-4 --lr-min 1e-5 --first-weight 24 --preset cpu-wide "$@" \
    > data/logs/wide_${k}_${tag}_twentyeighth.out 2>&1
  data/logs/eval_run.sh pad_cpu_cube-single-noisy-$k-$tag --refine-steps 8 --seed 2 \
    --out data/results/pad_cpu_cube-single-noisy-$k-$tag-T8-evalseed2.json \
    > data/logs/eval_noisy_${k}_${tag}_T8_evalseed2_twentyeighth.out 2>&1
}
stage -52k-widegoal12lr1 56000 widegoal12lr1-2 --goal-weight 12 &
a=$!
stage -48k-widefirst24lr1 52000 widegoal24lr1 --goal-weight 24 &
b=$!
wait $a; wait $b   # a failed stage fails the script
