#!/usr/bin/env bash
# G8 (thirtieth session): goal_draw_thirtieth.sh with --seed 1, G5's draws of windows. G8 first ran
# from this file's earlier text (the same stage and read, logs written with > instead of >>); run
# again, it resumes or skips what is done, and continues the read stopped after 3 tasks.
# Usage: nohup data/logs/goal_near_thirtieth.sh > data/logs/goal_near_thirtieth.out 2>&1 &
exec "$(dirname "$0")/goal_draw_thirtieth.sh" 1
