"""Seconds per planning call of the shipped noisy file (B=64, T=8) with 1 and with 2 torch threads,
run beside a one-thread training on this 2-core machine (why notebook 05's closed-loop cell
slows down when something else runs). Not a test. Usage: .venv/bin/python tests/benchmarks/plan_threads.py"""
import time

import torch

from pad_mini import Agent
from pad_mini.envs import make_eval_env

agent = Agent.from_checkpoint("data/checkpoints/pad_cpu_cube-single-noisy.pt", seed=0, num_candidates=64)
env = make_eval_env("cube-single-noisy-v0")
obs, info = env.reset(seed=0, options=dict(task_id=1))
past = torch.as_tensor(obs, dtype=torch.float32)[None, None]   # (E=1, P=1, S)
goal = torch.as_tensor(info["goal"], dtype=torch.float32)[None]  # (E=1, S)
for threads in (1, 2):
    torch.set_num_threads(threads)
    agent.planner.plan(past, goal)                                 # warm-up
    t = time.perf_counter()
    for _ in range(3):
        agent.planner.plan(past, goal)
    print(f"{threads} thread(s): {(time.perf_counter() - t) / 3:.2f} s per plan call", flush=True)
