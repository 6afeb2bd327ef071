#!/usr/bin/env bash
# G10's eval-seed-0 and eval-seed-1 reads at T=8 (thirty-fifth session; named in data/experiments.md
# before they ran), one thread each, side by side. Run once G10's second stage has written
# ...-52k-widegoal12lr1-near1x2.pt (data/logs/goal_near2_thirtyfirst.sh then reads eval seed 2 beside
# them). A read stopped at a session's end continues from its last finished task when run again.
# Usage: nohup data/logs/g10_reads_thirtyfifth.sh > data/logs/g10_reads_thirtyfifth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
name=pad_cpu_cube-single-noisy-52k-widegoal12lr1-near1x2
read_seed() {  # SEED
  local out=data/results/$name-T8-evalseed$1.json
  [ -e $out ] || data/logs/eval_run.sh $name --refine-steps 8 --seed $1 --out $out \
    >> data/logs/eval_noisy_52k_widegoal12lr1-near1x2_T8_evalseed$1_thirtyfifth.out 2>&1
}
read_seed 0 &
a=$!
read_seed 1 &
b=$!
wait $a; wait $b   # a failed read fails the script
