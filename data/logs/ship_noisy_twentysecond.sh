#!/usr/bin/env bash
# Ship E35 as the noisy file (twenty-second session, by the rule in data/experiments.md): a
# weights-only copy of its 48K file (9.6 MB; the resumable file is 28.7 MB), stored plan T=8,
# with its log and its eval-seed-0 result copied beside it; then its videos.
# Needs data/checkpoints/pad_cpu_cube-single-noisy-48k-widefirst24lr2-2.pt (wide_48k_twentysecond.sh).
set -e
cd "$(dirname "$0")/../.."
ck=data/checkpoints/pad_cpu_cube-single-noisy
tmp=$(mktemp -u /tmp/pad_noisy_XXXX.pt)
.venv/bin/python -m pad_mini.checkpoint strip $ck-48k-widefirst24lr2-2.pt --out $tmp
.venv/bin/python -m pad_mini.checkpoint set-plan $tmp --out $tmp --refine-steps 8
mv $tmp $ck.pt
cp $ck-48k-widefirst24lr2-2.log.jsonl $ck.log.jsonl
cp data/results/pad_cpu_cube-single-noisy-48k-widefirst24lr2-2-T8.json data/results/pad_cpu_cube-single-noisy.json
data/logs/videos.sh noisy
