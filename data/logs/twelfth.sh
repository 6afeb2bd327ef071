#!/usr/bin/env bash
# Twelfth session (rules in data/experiments.md, "Twelfth session", written before the results):
# E30 and R1 on the protocol at T=8, eval seed 0, side by side (one core each).
# Usage: nohup data/logs/twelfth.sh > data/logs/twelfth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
e30=pad_cpu_cube-single-play-44k-first24lr2-idmref
r1=pad_cpu_cube-single-noisy-soup3-idmref
( while pgrep -f "idm-from data/checkpoints/pad_cpu_cube-single-play-44k-first24lr2.pt" > /dev/null; do sleep 20; done
  test -e data/checkpoints/$e30.pt || data/logs/idm_refined.sh play -44k-first24lr2
  data/logs/eval_run.sh $e30 --refine-steps 8 --out data/results/$e30-T8.json ) > data/logs/eval_e30_T8.out 2>&1 &
( test -e data/checkpoints/$r1.pt || data/logs/idm_refined.sh noisy -soup3
  data/logs/eval_run.sh $r1 --refine-steps 8 --out data/results/$r1-T8.json ) > data/logs/eval_r1_T8.out 2>&1 &
wait
