#!/usr/bin/env bash
# The thirty-fifth session's hand-over (the plan named in data/experiments.md; command in data/README.md): when G10's second stage has
# written its file and its eval-seed-2 read has started, start G10's eval-seed-0 and -1 reads, and stop
# G11's training just after its next checkpoint (it resumes from there when its script is run again).
# Usage: nohup data/logs/switch_thirtyfifth.sh > data/logs/switch_thirtyfifth.out 2>&1 &
cd "$(dirname "$0")/../.."
until pgrep -f "evaluate --checkpoint data/checkpoints/pad_cpu_cube-single-noisy-52k-widegoal12lr1-near1x2.pt" >/dev/null; do
  sleep 20
done
echo "$(date +%T) G10's eval-seed-2 read started; starting its seed-0 and seed-1 reads"
nohup data/logs/g10_reads_thirtyfifth.sh > data/logs/g10_reads_thirtyfifth.out 2>&1 &
g11=$(ls data/checkpoints/pad_cpu_cube-single-noisy-*-near1*-seed1.pt -t 2>/dev/null | head -1)
pid=$(pgrep -f "train .*--out $g11")
if [ -n "$pid" ]; then
  t0=$(stat -c %Y $g11)
  while [ "$(stat -c %Y $g11)" = "$t0" ] && kill -0 $pid 2>/dev/null; do sleep 2; done
  sleep 3   # save_atomic renames the finished file into place
  kill $pid 2>/dev/null && echo "$(date +%T) stopped G11's training ($g11) just after its checkpoint"
fi
