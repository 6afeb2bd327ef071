"""Benchmark the dataset generator (not a test).

    .venv/bin/python tests/benchmarks/datagen.py [--episodes 4] [--rows 1001]

Prints, in one run: rows/s of ``pad_mini.data.generate`` and of a bare loop
with the same oracle (target ratio >= 0.9), and the total rate with 2 workers
against 1 (target >= 1.6x on a 2-core machine). Run it on an idle machine.
"""
import argparse
import time

import numpy as np

from pad_mini.data import generate
from pad_mini.envs import make_collection_env
from pad_mini.seeding import derive_seed


def bare_loop(episodes: int, rows: int) -> float:
    """The oracle and env alone: no recording, no seeding, no bookkeeping."""
    from ogbench.manipspace.oracles.plan.cube_plan import CubePlanOracle

    env = make_collection_env(rows)
    t0 = time.perf_counter()
    for ep in range(episodes):
        np.random.seed(derive_seed(0, ep))
        oracle = CubePlanOracle(env=env, noise=0.1, noise_smoothing=0.5)
        ob, info = env.reset(seed=ep)
        oracle.reset(ob, info)
        for _ in range(rows):
            ob, _, _, _, info = env.step(np.clip(oracle.select_action(ob, info), -1, 1))
            if oracle.done:
                ob, info = env.unwrapped.set_new_target(return_info=True, p_stack=0.0)
                oracle.reset(ob, info)
    return episodes * rows / (time.perf_counter() - t0)


def timed(**kw) -> float:
    t0 = time.perf_counter()
    arrays, _ = generate("play", seed=0, progress=False, **kw)
    return len(arrays["observations"]) / (time.perf_counter() - t0)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=4)
    ap.add_argument("--rows", type=int, default=1001)
    a = ap.parse_args()
    bare = bare_loop(a.episodes, a.rows)
    chunk = max(1, a.episodes // 4)  # the same chunks in both runs, split evenly over 2 workers
    one = timed(episodes=a.episodes, rows=a.rows, workers=1, chunk=chunk)
    two = timed(episodes=2 * a.episodes, rows=a.rows, workers=2, chunk=chunk)
    print(f"bare oracle loop        : {bare:8.0f} rows/s")
    print(f"generator, 1 worker     : {one:8.0f} rows/s  (ratio to bare {one / bare:.2f}, target >= 0.9)")
    print(f"generator, 2 workers    : {two:8.0f} rows/s  (speed-up {two / one:.2f}x, target >= 1.6x)")


if __name__ == "__main__":
    main()
