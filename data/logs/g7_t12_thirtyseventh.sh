#!/usr/bin/env bash
# I2 (thirty-seventh session; named in data/experiments.md before it ran): the shipped noisy file's
# weights (G7, its full file) planned with T=12 refinement steps instead of the stored 8, on eval seeds
# 0 and 1 side by side, one thread each (B=64, the protocol's 5 tasks x 20 episodes). A stopped read
# continues from its last finished task; a finished one is not read again.
# Usage: nohup data/logs/g7_t12_thirtyseventh.sh > data/logs/g7_t12_thirtyseventh.out 2>&1 &
cd "$(dirname "$0")/../.."
name=pad_cpu_cube-single-noisy-52k-widegoal12lr1-near1
read_seed() {  # $1 = eval seed, $2 = result file
  [ -e "$2" ] || data/logs/eval_run.sh $name --refine-steps 12 --seed $1 --out "$2" \
    >> data/logs/eval_noisy_g7_T12_evalseed$1_thirtyseventh.out 2>&1   # appends, so a continued read keeps its log
  echo "$(date +%T) eval seed $1 done (rc $?)"
}
read_seed 0 data/results/$name-T12.json &
read_seed 1 data/results/$name-T12-evalseed1.json &
wait
