"""The one short check to spend a GPU on (not a test; nothing in the README was measured by it yet).

    .venv/bin/python tests/benchmarks/gpu_check.py [--preset paper] [--steps 300] [--device cuda]

On a synthetic dataset (the step's cost does not depend on the states), for each precision
(float32, tf32, bfloat16): ``--steps`` updates of ``Trainer.train_step`` from the same seed, the
mean time of the last half of them (the device synchronised before reading the clock) and the
loss at the end; then one planning call for 10 environments at the preset's B, timed. On a CPU,
``--preset tiny --steps 4 --device cpu`` runs float32 alone (a smoke run).
"""
import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import torch

from pad_mini.config import preset
from pad_mini.planner import Planner
from pad_mini.train import Trainer
from flops import synthetic_dataset  # the sibling benchmark (same folder)


def sync(device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--device", default="cuda")
    a = ap.parse_args()
    device = torch.device(a.device)
    precisions = ["float32", "tf32", "bfloat16"] if device.type == "cuda" else ["float32"]
    with tempfile.TemporaryDirectory() as tmp:
        data = synthetic_dataset(Path(tmp))
        for precision in precisions:
            cfg = preset(a.preset)
            cfg = replace(cfg, train=replace(cfg.train, precision=precision))
            tr = Trainer(cfg, data, Path(tmp) / f"{precision}.pt", device=device)
            times = []
            for i in range(a.steps):
                sync(device)
                t0 = time.perf_counter()
                stats = tr.train_step(with_stats=i == a.steps - 1)
                sync(device)
                times.append(time.perf_counter() - t0)
            late = times[len(times) // 2:]
            mem = torch.cuda.max_memory_allocated(device) / 2**30 if device.type == "cuda" else float("nan")
            print(f"{a.preset} {precision:8s} on {device}: {1000 * sum(late) / len(late):7.1f} ms per update "
                  f"(batch {cfg.train.batch_size}), loss {stats['loss']:.4f} after {a.steps} updates, "
                  f"peak memory {mem:.1f} GiB", flush=True)
        m, pc = cfg.model, cfg.plan
        planner = Planner(tr.model.eval(), tr.idm.eval(), tr.norm, pc)
        past, goal = torch.randn(10, m.max_past, m.obs_dim), torch.randn(10, m.obs_dim)
        planner.plan(past, goal, record=False)                       # warm-up
        sync(device)
        t0 = time.perf_counter()
        for _ in range(3):
            planner.plan(past, goal, record=False)
        sync(device)
        print(f"{a.preset} planning call, 10 environments x B = {pc.num_candidates}, T = {pc.refine_steps}, "
              f"float32: {1000 * (time.perf_counter() - t0) / 3:.1f} ms")


if __name__ == "__main__":
    main()
