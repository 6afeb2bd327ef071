"""Benchmark planning (Alg. 2) and the evaluator (not a test).

    .venv/bin/python tests/benchmarks/plan_latency.py [--checkpoint data/checkpoints/pad_cpu_cube-single-play.pt]

Prints one planning call's latency for B = 768, 256, 64 candidates and each
preset (untrained weights: latency does not depend on them), then the
evaluator's environment steps per second with 1 environment and with 10 side
by side (one batched planning call for all of them), on a checkpoint.
"""
import argparse
import time

import torch

from pad_mini.agent import BatchAgent, load_batch_agent
from pad_mini.config import preset
from pad_mini.evaluate import run_episodes
from pad_mini.model import InverseDynamics, PaD
from pad_mini.normalize import Normalizer
from pad_mini.planner import Planner


def plan_ms(name: str, B: int, reps: int = 5) -> float:
    cfg = preset(name)
    m = cfg.model
    model, idm = PaD(cfg).eval(), InverseDynamics(m).eval()
    planner = Planner(model, idm, Normalizer(torch.zeros(m.obs_dim), torch.ones(m.obs_dim)),
                      cfg.plan.__class__(**{**cfg.plan.__dict__, "num_candidates": B}))
    past, goal = torch.randn(1, m.max_past, m.obs_dim), torch.randn(1, m.obs_dim)
    planner.plan(past, goal, record=False)
    t0 = time.perf_counter()
    for _ in range(reps):
        planner.plan(past, goal, record=False)
    return 1000 * (time.perf_counter() - t0) / reps


def env_steps_per_s(path, n_envs: int, episodes: int, steps: int) -> float:
    agent: BatchAgent = load_batch_agent(path, seed=0)
    t0 = time.perf_counter()
    total = 0
    for start in range(0, episodes, n_envs):
        recs, _ = run_episodes(agent, "cube-single-play-v0", 1, list(range(start, min(start + n_envs, episodes))),
                               max_steps=steps)
        total += sum(r["length"] for r in recs)
    return total / (time.perf_counter() - t0)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--presets", nargs="+", default=["cpu", "paper"])
    ap.add_argument("--checkpoint", default="data/checkpoints/pad_cpu_cube-single-play.pt")
    ap.add_argument("--threads", type=int, default=None)
    a = ap.parse_args()
    if a.threads:
        torch.set_num_threads(a.threads)
    print(f"torch threads: {torch.get_num_threads()}")
    for name in a.presets:
        for B in (768, 256, 64):
            print(f"{name:6s} B={B:4d}: {plan_ms(name, B, reps=2 if name == 'paper' else 5):8.1f} ms per planning call")
    one = env_steps_per_s(a.checkpoint, 1, 2, 40)
    ten = env_steps_per_s(a.checkpoint, 10, 10, 40)
    print(f"evaluator: {one:.1f} env steps/s with 1 env, {ten:.1f} with 10 side by side ({ten / one:.2f}x)")


if __name__ == "__main__":
    main()
