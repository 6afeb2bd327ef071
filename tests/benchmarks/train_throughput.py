"""Benchmark a training step per preset (not a test).

    .venv/bin/python tests/benchmarks/train_throughput.py [--presets cpu paper] [--threads 2]

For each preset: samples/s of a full PaD training step (Alg. 1, T=2, second
order), the cost of that second-order step against a first-order one
(``create_graph=False``, the same forward; the paper quotes ~1.66x for T=1),
and the achieved FLOP/s (counted with ``torch.utils.flop_counter``) as a
fraction of a large matmul's FLOP/s measured in the same run.
"""
import argparse
import time

import torch
import torch.nn.functional as F
from torch.utils.flop_counter import FlopCounterMode

from pad_mini.config import preset
from pad_mini.model import PaD
from pad_mini.refine import refine
from pad_mini.relabel import corrupt

PAPER_BATCH_ON_CPU = 8  # the paper's 512 would take minutes a step here; cost is linear in batch


class _NoModuleTracking:
    """FlopCounterMode's module tracker installs backward hooks that fail inside
    torch.autograd.grad (torch 2.13); total FLOPs need no per-module breakdown."""

    parents = {"Global"}

    def __enter__(self):
        return self

    def __exit__(self, *args):
        return False


def count_flops(fn) -> int:
    fc = FlopCounterMode(display=False)
    fc.mod_tracker = _NoModuleTracking()
    with fc:
        fn()
    return fc.get_total_flops()


def fake_batch(cfg, B, g):
    m = cfg.model
    return (torch.randn(B, m.max_past, m.obs_dim, generator=g), torch.randn(B, m.horizon, m.obs_dim, generator=g),
            torch.randn(B, m.obs_dim, generator=g), torch.rand(B, generator=g))


def step(model, opt, batch, T, g):
    """One PaD update (Alg. 1): T second-order refinement steps."""
    past, fut, goal, lam = batch
    z_past = model.encoder(past)
    with torch.no_grad():
        z_clean = model.encoder(fut)
    z0, _ = corrupt(z_clean, g)
    ref = refine(model, z0, z_past, goal, lam, T, create_graph=True)
    loss = sum(F.smooth_l1_loss(z, z_clean) for z in ref.latents[1:])
    opt.zero_grad()
    loss.backward()
    opt.step()


def timeit(fn, reps):
    fn()
    t0 = time.perf_counter()
    for _ in range(reps):
        fn()
    return (time.perf_counter() - t0) / reps


def matmul_flops(n=2048, reps=5):
    a, b = torch.randn(n, n), torch.randn(n, n)
    dt = timeit(lambda: a @ b, reps)
    return 2 * n**3 / dt


def first_order_step(model, opt, batch, g):
    """A plain feed-forward step: energy forward + backward to theta, no inner gradient."""
    past, fut, goal, lam = batch
    z_past = model.encoder(past)
    with torch.no_grad():
        z_clean = model.encoder(fut)
    z0, _ = corrupt(z_clean, g)
    loss = model.energy(z0, z_past, goal, lam).mean()
    opt.zero_grad()
    loss.backward()
    opt.step()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--presets", nargs="+", default=["cpu", "paper"])
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--variants", action="store_true", help="also time cheaper variants of the cpu preset")
    a = ap.parse_args()
    if a.threads:
        torch.set_num_threads(a.threads)
    peak = matmul_flops()
    print(f"threads {torch.get_num_threads()}; 2048^3 matmul: {peak / 1e9:.1f} GFLOP/s")
    for name in a.presets:
        cfg = preset(name)
        B = cfg.train.batch_size if name != "paper" else PAPER_BATCH_ON_CPU
        model = PaD(cfg)
        opt = torch.optim.AdamW(model.parameters(), lr=1e-4)
        g = torch.Generator().manual_seed(0)
        batch = fake_batch(cfg, B, g)
        T = cfg.train.refine_steps
        t2 = timeit(lambda: step(model, opt, batch, T, g), a.reps)
        # the paper's ratio is for ONE refinement step against a feed-forward step
        t_so1 = timeit(lambda: step(model, opt, batch, 1, g), a.reps)
        t_fo = timeit(lambda: first_order_step(model, opt, batch, g), a.reps)
        flops = count_flops(lambda: step(model, opt, batch, T, g))
        print(f"{name:6s} batch {B:4d}: {B / t2:8.1f} samples/s ({t2 * 1e3:7.1f} ms/step, T={T}); "
              f"second-order T=1 step / feed-forward step = {t_so1 / t_fo:.2f}x; "
              f"{flops / t2 / 1e9:.2f} GFLOP/s = {flops / t2 / peak:.0%} of matmul; "
              f"{flops / B / 1e6:.1f} MFLOP per window")
    if a.variants:
        from dataclasses import asdict, replace

        base = preset("cpu")
        wide = {k: v for k, v in asdict(preset("cpu-wide").model).items() if getattr(base.model, k) != v}
        variants = {"cpu": {}, "mlp_ratio 2": dict(mlp_ratio=2), "conv strides (2,1)": dict(conv_strides=(2, 1)),
                    "width 96": dict(width=96, conv_channels=(64, 96), goal_hidden=96, lambda_hidden=96),
                    "cpu-wide, strides (1,1)": dict(wide, conv_strides=(1, 1)), "cpu-wide": wide}
        for name, kw in variants.items():
            cfg = replace(base, model=replace(base.model, **kw))
            model = PaD(cfg)
            opt = torch.optim.AdamW(model.parameters(), lr=1e-4)
            g = torch.Generator().manual_seed(0)
            batch = fake_batch(cfg, cfg.train.batch_size, g)
            t = timeit(lambda: step(model, opt, batch, cfg.train.refine_steps, g), a.reps)
            print(f"variant {name:20s}: {t:.3f} s per batch-{cfg.train.batch_size} step, {model.num_parameters():,} parameters")


if __name__ == "__main__":
    main()
