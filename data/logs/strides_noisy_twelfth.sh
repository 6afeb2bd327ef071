#!/usr/bin/env bash
# E32 (a lead over several sessions, named in data/experiments.md before it runs): noisy from
# scratch with E's conv strides (2, 1), through the cycles behind the shipped noisy recipe
# (data/logs/noisy_recipe.sh; files ...-noisy-*-s21*). Rerun it to resume.
# Usage: nohup data/logs/strides_noisy_twelfth.sh > data/logs/strides_noisy_twelfth.out 2>&1 &
exec "$(dirname "$0")/noisy_recipe.sh" s21 --conv-strides 2 1
