#!/usr/bin/env bash
# E35 / E36 (twenty-second session; named in data/experiments.md before they ran): E34's 44K file
# (cpu-wide) + 4,000 more weighted updates at 2e-4 -> 2e-5 (E35) or 1e-4 -> 1e-5 (E36), side by
# side on one core each, then each read on the protocol at T=8 (eval seed 0), side by side.
# Needs data/checkpoints/pad_cpu_cube-single-noisy-44k-widefirst24lr2.pt, in git at commit 2913211
# (git show 2913211:data/checkpoints/pad_cpu_cube-single-noisy-44k-widefirst24lr2.pt > that path).
# Each stage is one data/logs/wide_stage.sh; when this ran (its commands the same), both reads
# started after both stages, where each read now starts when its own stage ends.
# Usage: nohup data/logs/wide_48k_twentysecond.sh > data/logs/wide_48k_twentysecond.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
data/logs/wide_stage.sh -44k-widefirst24lr2 48000 widefirst24lr2-2 2e-4 2e-5 lr2 twentysecond &
a=$!
data/logs/wide_stage.sh -44k-widefirst24lr2 48000 widefirst24lr1 1e-4 1e-5 lr1 twentysecond &
b=$!
wait $a; wait $b   # a failed stage fails the script
