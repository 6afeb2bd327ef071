#!/usr/bin/env bash
# E37 / E38 (twenty-third session; named in data/experiments.md before they ran): the next 4K stage
# of both wide lines: E35's 48K file + 4,000 weighted updates at 2e-4 -> 2e-5 (E37) and E36's 48K
# file + 4,000 at 1e-4 -> 1e-5 (E38), side by side on one core each, then each read on the protocol
# at T=8 (eval seed 0), side by side.
# Needs data/checkpoints/pad_cpu_cube-single-noisy-48k-widefirst24lr2-2.pt (committed) and
# ...-48k-widefirst24lr1.pt (data/logs/wide_48k_twentysecond.sh regenerates it from E34's 44K file).
# Each stage is one data/logs/wide_stage.sh; when this ran (its commands the same), both reads
# started after both stages, where each read now starts when its own stage ends.
# Usage: nohup data/logs/wide_52k_twentythird.sh > data/logs/wide_52k_twentythird.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
data/logs/wide_stage.sh -48k-widefirst24lr2-2 52000 widefirst24lr2-3 2e-4 2e-5 lr2 twentythird &
a=$!
data/logs/wide_stage.sh -48k-widefirst24lr1 52000 widefirst24lr1-2 1e-4 1e-5 lr1 twentythird &
b=$!
wait $a; wait $b   # a failed stage fails the script
