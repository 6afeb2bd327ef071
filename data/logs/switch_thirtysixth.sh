#!/usr/bin/env bash
# The thirty-sixth session's hand-over: I1 (G7 at B=128 on eval seed 2) cannot be a lead once its
# first three tasks read 51 of 60 (at most 91, and the rule needs more than 91), so when G11's split
# eval-seed-2 read starts, I1's read is stopped to leave both cores to G11's two parts. Its finished
# tasks stay in its .partial.json, and data/logs/g7_b128_thirtysixth.sh continues it from there.
# Usage: nohup data/logs/switch_thirtysixth.sh > data/logs/switch_thirtysixth.out 2>&1 &
cd "$(dirname "$0")/../.."
until pgrep -f "evaluate --checkpoint data/checkpoints/pad_cpu_cube-single-noisy-52k-widegoal12lr1-near1x2-seed1.pt" >/dev/null; do
  sleep 20
done
pkill -f "g7_b128_thirtysixth.sh" ; pkill -f "evaluate --checkpoint data/checkpoints/pad_cpu_cube-single-noisy-52k-widegoal12lr1-near1.pt .*B128" \
  && echo "$(date +%T) G11's read started; stopped I1's read"
