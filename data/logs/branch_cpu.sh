#!/usr/bin/env bash
# A lever: continue_cpu.sh with extra train flags and its own name, so the standard cycle from the
# same state can be compared with it. One core.
# Usage: data/logs/branch_cpu.sh play|noisy FROM_SUFFIX TO_STEPS TAG [train flags...]
#   data/logs/branch_cpu.sh noisy -32k 40000 lowlr --lr 2e-4 --lr-min 2e-5   # -> ...-noisy-40k-lowlr.pt
set -e
kind=$1; from=$2; to=$3; tag=$4; shift 4
TAG=-$tag exec "$(dirname "$0")/continue_cpu.sh" "$kind" "$from" "$to" "$@"
