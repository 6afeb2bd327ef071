#!/usr/bin/env bash
# Ship G7 as the noisy file (thirtieth session, by the twenty-ninth session's rule in data/experiments.md:
# G7's 300 episodes on eval seeds 0-2 on the family-25 AMD have more successes than G2's 300 there):
# a weights-only copy of G7's 52K file (goal_near_twentyninth.sh, committed, sha256 3443b2ffbbd929da),
# stored plan T=8, with its log and its eval-seed-0 result copied beside it; then its videos and figures.
# The previous shipped file stays in git (G2: data/logs/ship_noisy_twentyeighth.sh).
set -e
cd "$(dirname "$0")/../.."
ck=data/checkpoints/pad_cpu_cube-single-noisy
run=$ck-52k-widegoal12lr1-near1
tmp=$(mktemp -u /tmp/pad_noisy_XXXX.pt)
.venv/bin/python -m pad_mini.checkpoint strip $run.pt --out $tmp
.venv/bin/python -m pad_mini.checkpoint set-plan $tmp --out $tmp --refine-steps 8
mv $tmp $ck.pt
cp $run.log.jsonl $ck.log.jsonl
cp data/results/pad_cpu_cube-single-noisy-52k-widegoal12lr1-near1-T8.json data/results/pad_cpu_cube-single-noisy.json
data/logs/videos.sh noisy
.venv/bin/python -m pad_mini.figures --no-rollout
