#!/usr/bin/env bash
# The bar on one kind of CPU, on the family-26 AMD EPYC (thirty-second session; named in
# data/experiments.md before it ran): both shipped files (play E33, noisy G7; plan T=8 stored) on eval
# seeds 0, 1 and 2, one thread each, two reads at a time. Two lanes take the six reads from one queue in
# the order below (a read is claimed with an atomic mkdir under /tmp); a read stopped at a session's end
# continues from its partial file when this script is run again, and a finished read is skipped.
# Neither shipped file changes.
# Usage: nohup data/logs/bar_amd26_thirtysecond.sh > data/logs/bar_amd26_thirtysecond.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
claims=$(mktemp -d /tmp/bar_amd26_claims.XXXX)
queue="noisy:0 play:0 noisy:1 noisy:2 play:1 play:2"
lane() {
  for job in $queue; do
    file=${job%:*}; seed=${job#*:}
    out=data/results/pad_cpu_cube-single-$file-T8-evalseed$seed-amd26.json
    [ -e $out ] && continue
    mkdir $claims/$job 2>/dev/null || continue   # the other lane has it
    echo "$(date -u +%H:%M:%S) lane $1: $file, eval seed $seed"
    data/logs/eval_run.sh pad_cpu_cube-single-$file --refine-steps 8 --seed $seed --out $out \
      >> data/logs/eval_${file}_T8_evalseed${seed}_amd26_thirtysecond.out 2>&1
    echo "$(date -u +%H:%M:%S) lane $1: $file, eval seed $seed done"
  done
}
lane A & lane B & wait
