#!/usr/bin/env bash
# E34 (the capacity lever, a lead over several sessions, named in data/experiments.md before it
# runs): noisy from scratch with the cpu-wide preset (d 64, width 256, E's conv strides (2, 1);
# pad_mini/config.py) through the cycles behind the shipped noisy recipe, as E32
# (data/logs/noisy_recipe.sh; files ...-noisy-*-wide*). Rerun it to resume.
# Usage: nohup data/logs/wide_noisy.sh > data/logs/wide_noisy_<session>.out 2>&1 &
exec "$(dirname "$0")/noisy_recipe.sh" wide --preset cpu-wide
