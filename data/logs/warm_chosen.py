"""How often the planner picks a warm-started candidate (W1/W2's question: does it commit to the old plan?).

.venv/bin/python data/logs/warm_chosen.py CHECKPOINT [W] [STEPS]: task 1..5, 2 protocol episodes each
(eval seed 0), the first STEPS env steps, warm_start=W of 64 candidates; prints, over the planning
calls that had a previous plan, the share whose chosen candidate was warm-started (W/64 if the
selection did not care where a candidate started).
"""
import sys

import numpy as np
import torch

from pad_mini.agent import load_batch_agent
from pad_mini.envs import make_eval_env
from pad_mini.evaluate import episode_seed

ckpt = sys.argv[1]
W = int(sys.argv[2]) if len(sys.argv) > 2 else 32
steps = int(sys.argv[3]) if len(sys.argv) > 3 else 60
torch.set_num_threads(1)
agent = load_batch_agent(ckpt, seed=0, num_candidates=64, warm_start=W)
warm_chosen, calls = 0, 0
for task in range(1, 6):
    envs = [make_eval_env("cube-single-noisy-v0" if "noisy" in ckpt else "cube-single-play-v0") for _ in range(2)]
    obs, goals = [], []
    for k, env in enumerate(envs):
        ob, info = env.reset(seed=episode_seed(0, task, k), options=dict(task_id=task))
        obs.append(ob)
        goals.append(info["goal"])
    agent.reset(np.array(goals))
    obs = np.array(obs)
    for t in range(steps):
        had = [p is not None for p in agent.prev]
        before = agent.plan_calls
        act = agent.act(obs)
        if agent.plan_calls > before and all(had):
            calls += len(envs)
            warm_chosen += int((agent.last_plan.chosen < W).sum())
        obs = np.array([env.step(a)[0] for env, a in zip(envs, act)])
print(f"{ckpt}: W={W} of 64; chosen candidate warm-started in {warm_chosen} of {calls} planning calls "
      f"({100 * warm_chosen / max(calls, 1):.0f} %; {100 * W / 64:.0f} % if the start did not matter)")
