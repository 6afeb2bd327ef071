#!/usr/bin/env bash
# G7's confirmation (twenty-ninth session's rule, data/experiments.md): G7 and G2, the shipped noisy
# file's source, each read on eval seeds 0 and 1 at T=8 on one kind of CPU (the family-25 AMD, where
# their seed-2 reads were made), one thread each, side by side, seed 0 first. G7 ships only if its
# three seeds there have more successes than G2's. A read stopped at a session's end continues from
# its partial file when this script is run again (finished reads are skipped).
# Needs ...-52k-widegoal12lr1-near1.pt (goal_near_twentyninth.sh) and ...-52k-widegoal12lr1.pt (committed).
# Usage: nohup data/logs/confirm_near_twentyninth.sh > data/logs/confirm_near_twentyninth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
read_one() {  # NAME SEED OUT_SUFFIX: one eval-seed read at T=8, skipped when its result exists
  local out=data/results/pad_cpu_cube-single-noisy-$1-T8$3.json
  [ -e $out ] || data/logs/eval_run.sh pad_cpu_cube-single-noisy-$1 --refine-steps 8 --seed $2 --out $out \
    >> data/logs/eval_noisy_$1_T8$3.out 2>&1
}
for seed in 0 1; do
  [ $seed = 0 ] && sfx= || sfx=-evalseed$seed
  read_one 52k-widegoal12lr1-near1 $seed "$sfx" &
  a=$!
  read_one 52k-widegoal12lr1 $seed "$sfx-amd" &     # G2 again, on this kind of CPU (its committed reads are the Xeon's)
  b=$!
  wait $a; wait $b
done
