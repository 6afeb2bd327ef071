#!/usr/bin/env bash
# G1 / G2 (twenty-fourth session; named in data/experiments.md before they ran): the goal-latent
# weight (train --goal-weight 12: each window's goal latent, position G of Sec. 4.3, weighs 12x
# each other latent, beside the first one's 24x) in the next 4K stage of both wide lines, the
# twenty-third session's E37 / E38 with this one flag added: E35's 48K file + 4,000 updates at
# 2e-4 -> 2e-5 (G1; control E37) and E36's 48K file + 4,000 at 1e-4 -> 1e-5 (G2; control E38),
# side by side on one core each, each then read on the protocol at T=8 (eval seed 0).
# Needs data/checkpoints/pad_cpu_cube-single-noisy-48k-widefirst24lr2-2.pt (committed) and
# ...-48k-widefirst24lr1.pt (data/logs/wide_48k_twentysecond.sh regenerates it from E34's 44K file).
# Usage: nohup data/logs/wide_goal_twentyfourth.sh > data/logs/wide_goal_twentyfourth.out 2>&1 &
set -e
cd "$(dirname "$0")/../.."
data/logs/wide_stage.sh -48k-widefirst24lr2-2 52000 widegoal12lr2 2e-4 2e-5 goal12lr2 twentyfourth --goal-weight 12 &
a=$!
data/logs/wide_stage.sh -48k-widefirst24lr1 52000 widegoal12lr1 1e-4 1e-5 goal12lr1 twentyfourth --goal-weight 12 &
b=$!
wait $a; wait $b   # a failed stage fails the script
