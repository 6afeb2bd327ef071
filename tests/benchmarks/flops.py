"""FLOPs of one training update and one planning call of a preset, counted on the CPU (not a test).

    .venv/bin/python tests/benchmarks/flops.py [--preset paper] [--batches 8 16] [--candidates 768]
        [--peak-fraction 0.3]

Counts with ``torch.utils.flop_counter`` (matmuls and convolutions, forward, input gradient and
the second-order backward) what ``Trainer.train_step`` does, f, E, p and g included, on a few small
batches of a synthetic dataset, checks that the count grows exactly linearly with the batch (no
op mixes samples), and scales it to the preset's batch; then one planning call (Alg. 2) for one
environment at ``--candidates`` B. Prints the time ``steps`` updates would take at
``--peak-fraction`` of an A100's and an RTX 3090's peak: a projection, not a measurement.
"""
import argparse
import tempfile
from dataclasses import replace
from pathlib import Path

import torch

from pad_mini.config import preset
from pad_mini.planner import Planner
from pad_mini.train import Trainer
from train_throughput import count_flops  # the sibling benchmark (same folder)

# Dense peaks from the vendors' data sheets, TFLOP/s: A100 SXM (bf16 tensor cores; fp32 without
# TF32; TF32), RTX 3090 (bf16 tensor cores with fp32 accumulation; fp32).
PEAKS = {"A100 bf16": 312.0, "A100 tf32": 156.0, "A100 fp32": 19.5, "RTX 3090 bf16": 71.0, "RTX 3090 fp32": 35.6}


def synthetic_dataset(folder: Path, episodes: int = 8, rows: int = 200) -> Path:
    """Random-walk states in OGBench's layout: the FLOPs do not depend on the values."""
    import numpy as np

    from pad_mini.data import save_npz

    rng, n = np.random.default_rng(0), episodes * rows
    term = np.zeros(n, bool)
    term[rows - 1::rows] = True
    path = folder / "cube-single-play-v0.npz"
    save_npz(path, dict(observations=np.cumsum(rng.normal(0, 0.05, (n, 28)), 0).astype(np.float32),
                        actions=rng.uniform(-1, 1, (n, 5)).astype(np.float32), terminals=term,
                        qpos=np.zeros((n, 21), np.float32), qvel=np.zeros((n, 20), np.float32)))
    return path


def update_flops(name: str, batch: int, data: Path, out: Path) -> int:
    cfg = preset(name)
    cfg = replace(cfg, train=replace(cfg.train, batch_size=batch))
    tr = Trainer(cfg, data, out, device="cpu")
    return count_flops(tr.train_step)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--batches", type=int, nargs=2, default=[8, 16], help="two small batches to count at")
    ap.add_argument("--candidates", type=int, default=None, help="B of the planning call (default: the preset's)")
    ap.add_argument("--peak-fraction", type=float, default=0.3)
    a = ap.parse_args()
    torch.set_num_threads(1)
    cfg = preset(a.preset)
    with tempfile.TemporaryDirectory() as tmp:
        data = synthetic_dataset(Path(tmp))
        (b1, f1), (b2, f2) = [(b, update_flops(a.preset, b, data, Path(tmp) / "x.pt")) for b in a.batches]
        per_sample = f2 / b2
        print(f"{a.preset}: {f1:,} FLOP per update at batch {b1}, {f2:,} at batch {b2} "
              f"({'exactly' if f1 * b2 == f2 * b1 else 'NOT'} linear in the batch)")
        total = per_sample * cfg.train.batch_size
        print(f"{a.preset}: {total / 1e12:.2f} TFLOP per update at batch {cfg.train.batch_size} "
              f"(T = {cfg.train.refine_steps}); {cfg.train.steps:,} updates: {total * cfg.train.steps / 1e15:.0f} PFLOP")
        tr = Trainer(cfg, data, Path(tmp) / "p.pt", device="cpu")
        pc = cfg.plan if a.candidates is None else replace(cfg.plan, num_candidates=a.candidates)
        planner = Planner(tr.model.eval(), tr.idm.eval(), tr.norm, pc)
        m = cfg.model
        past, goal = torch.randn(1, m.max_past, m.obs_dim), torch.randn(1, m.obs_dim)
        plan = count_flops(lambda: planner.plan(past, goal, record=False))
        print(f"{a.preset}: {plan / 1e9:.1f} GFLOP per planning call (one environment, B = {pc.num_candidates}, "
              f"T = {pc.refine_steps})")
    print(f"PROJECTION at {a.peak_fraction:.0%} of peak (not measured on a GPU):")
    for gpu, peak in PEAKS.items():
        rate = a.peak_fraction * peak * 1e12
        print(f"  {gpu:14s} {peak:6.1f} TFLOP/s peak: {1000 * total / rate:7.1f} ms per update, "
              f"{total * cfg.train.steps / rate / 3600:6.1f} h for {cfg.train.steps:,} updates; "
              f"{1000 * plan / rate:6.2f} ms per planning call")


if __name__ == "__main__":
    main()
