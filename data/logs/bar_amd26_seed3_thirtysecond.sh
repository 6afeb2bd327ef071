#!/usr/bin/env bash
# Secondary to data/logs/bar_amd26_thirtysecond.sh (thirty-second session; named in data/experiments.md
# before any result): both shipped files on eval seed 3 on the family-26 AMD, one thread each, each read
# started when all six reads of the primary queue are claimed and fewer than two evaluations run. Not part
# of the bar's rule (eval seeds 0-2); reported beside it. A stopped read continues from its partial file.
# Usage: nohup data/logs/bar_amd26_seed3_thirtysecond.sh > data/logs/bar_amd26_seed3_thirtysecond.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
busy() { pgrep -f "pad_mini.evaluate" | wc -l; }
taken() {   # primary reads finished or claimed by a lane
  n=0
  for job in noisy:0 play:0 noisy:1 noisy:2 play:1 play:2; do
    f=data/results/pad_cpu_cube-single-${job%:*}-T8-evalseed${job#*:}-amd26.json
    if [ -e $f ] || ls -d /tmp/bar_amd26_claims.*/$job >/dev/null 2>&1; then n=$((n+1)); fi
  done
  echo $n
}
for file in noisy play; do
  out=data/results/pad_cpu_cube-single-$file-T8-evalseed3-amd26.json
  [ -e $out ] && continue
  until [ "$(taken)" -ge 6 ] && [ "$(busy)" -lt 2 ] \
        && sleep 60 && [ "$(busy)" -lt 2 ]; do sleep 30; done
  echo "$(date -u +%H:%M:%S) $file, eval seed 3"
  data/logs/eval_run.sh pad_cpu_cube-single-$file --refine-steps 8 --seed 3 --out $out \
    >> data/logs/eval_${file}_T8_evalseed3_amd26_thirtysecond.out 2>&1 &
  sleep 90   # let it appear in busy() before the next check
done
wait
