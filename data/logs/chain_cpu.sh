#!/usr/bin/env bash
# Run cycles back to back on one core and evaluate each finished cycle on the other core
# (the full protocol, data/logs/eval_run.sh) while the next cycle trains.
# Usage: data/logs/chain_cpu.sh play|noisy FROM_K TO_K [STEP_K]
#   data/logs/chain_cpu.sh noisy 32 48     # evaluate -32k; train -40k, evaluate; train -48k, evaluate
# FROM_K must be a finished cycle (its checkpoint at FROM_K thousand updates).
set -e
cd "$(dirname "$0")/../.."
kind=$1; from=$2; to=$3; step=${4:-8}
k=$from
while :; do
  data/logs/eval_run.sh pad_cpu_cube-single-$kind-${k}k > data/logs/eval_$kind-${k}k.out 2>&1 &
  [ $k -ge $to ] && break
  data/logs/continue_cpu.sh $kind -${k}k $(( (k + step) * 1000 )) > data/logs/continue_${kind}_$((k + step))k.out 2>&1
  k=$((k + step))
done
wait
