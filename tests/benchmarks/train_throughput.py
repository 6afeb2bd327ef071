"""Benchmark the PaD training step (Alg. 1, second order) per preset (not a test).

    .venv/bin/python tests/benchmarks/train_throughput.py [--presets cpu-play cpu-noisy] [--reps 5] [--profile]
    .venv/bin/python tests/benchmarks/train_throughput.py --presets lecture-play --bf16 --trainer data/datasets/400ep/cube-single-play-v0.npz

For each preset, in one run (so the ratios hold on a shared machine):
- the old path (every Transformer block over every token) against the new (the last block computes
  only the position the energy is read at), one thread;
- samples/s of ``pad_mini.loss.pad_loss`` + backward + AdamW step with 1 torch thread and with 2;
- the same batch split over two processes with one thread each, gradients averaged by
  ``pad_mini.distributed.average_gradients`` over gloo, the path ``torchrun`` takes on GPUs;
- the achieved FLOP/s (``torch.utils.flop_counter``) as a fraction of a 2048^3 matmul's FLOP/s
  measured in the same run, one thread;
- with ``--bf16``: the same step under bfloat16 autocast (``TrainConfig.precision``), two threads,
  against float32 on two threads (where the CPU has native bfloat16 matmuls);
- with ``--trainer DATASET``: the whole update as a run takes it (``Trainer.train_step``: drawing the
  windows from DATASET, Alg. 1, g's step beside it, the EMA where the preset keeps one), float32
  against bfloat16 autocast, two threads, updates per second;
- with ``--profile``: torch.profiler's table of one step, sorted by self CPU time (where the double
  backward's time goes).
"""
import argparse
import os
import time

import torch
import torch.multiprocessing as tmp
from torch.utils.flop_counter import FlopCounterMode

from pad_mini import distributed as dist_mod
from pad_mini.config import preset
from pad_mini.model import PaD
from pad_mini.normalize import Normalizer
from pad_mini.relabel import Windows, goal_index
from pad_mini.loss import pad_loss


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


def full_energy(E, z_future, z_past, goal, lam):
    """The old path of ``Energy.forward``: every block over every token, then the last position."""
    x = E.tokens(z_future, z_past, goal, lam)
    for block in E.blocks:
        x = block(x, E.mask)
    return E.head(E.ln_f(x[:, -1])).squeeze(-1)


def use_full_energy(model) -> None:
    """Make ``model.energy`` take the old path (this instance only)."""
    model.energy.forward = lambda *args: full_energy(model.energy, *args)


def fake_windows(cfg, B: int, seed: int = 0) -> Windows:
    m, g = cfg.model, torch.Generator().manual_seed(seed)
    past, future = torch.randn(B, m.max_past, m.obs_dim, generator=g), torch.randn(B, m.horizon, m.obs_dim, generator=g)
    goal, lam = torch.randn(B, m.obs_dim, generator=g), torch.rand(B, generator=g)
    return Windows(past=past, future=future, goal=goal, lam=lam, G=goal_index(lam, m.max_past, m.horizon),
                   actions=torch.zeros(B, m.horizon, m.stride, m.action_dim), past_len=torch.ones(B),
                   index=torch.zeros(B))


class Step:
    """One update of Alg. 1 as ``Trainer.train_step`` does it (pad_loss, backward, clip, AdamW)."""

    def __init__(self, cfg, B: int, seed: int = 0, old_path: bool = False, bf16: bool = False):
        torch.manual_seed(0)
        self.bf16 = bf16
        self.cfg, self.model = cfg, PaD(cfg)
        if old_path:
            use_full_energy(self.model)
        self.opt = torch.optim.AdamW(self.model.parameters(), lr=1e-4)
        self.norm = Normalizer(torch.zeros(cfg.model.obs_dim), torch.ones(cfg.model.obs_dim))
        self.w, self.gen = fake_windows(cfg, B, seed), torch.Generator().manual_seed(seed)

    def __call__(self, reduce=None):
        tc = self.cfg.train
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.bf16):
            loss = pad_loss(self.model, self.norm, self.w, self.gen, tc.refine_steps,
                            tc.phases[-1]).loss             # the recipe's last phase: its loss weights
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        if reduce is not None:
            reduce(self.model)
        torch.nn.utils.clip_grad_norm_(self.model.parameters(), tc.grad_clip or float("inf"))
        self.opt.step()


def timeit(fn, reps: int) -> float:
    fn()
    t0 = time.perf_counter()
    for _ in range(reps):
        fn()
    return (time.perf_counter() - t0) / reps


def matmul_peak(n: int = 2048) -> float:
    """FLOP/s of an n^3 float32 matmul on one thread, the yardstick every ratio here is taken against."""
    torch.set_num_threads(1)
    x, y = torch.randn(n, n), torch.randn(n, n)
    peak = 2 * n ** 3 / timeit(lambda: x @ y, 5)
    print(f"one thread: {n}^3 matmul {peak / 1e9:.1f} GFLOP/s")
    return peak


def _ddp_worker(rank: int, name: str, B: int, reps: int, port: int, out) -> None:
    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
    torch.set_num_threads(1)
    world = dist_mod.World(rank, 2, rank)
    dist_mod.init(world, torch.device("cpu"))
    step = Step(preset(name), B // 2, seed=rank)
    t = timeit(lambda: step(lambda model: dist_mod.average_gradients(model.parameters(), world)), reps)
    if rank == 0:
        out.put(t)
    dist_mod.close(world)


def two_process_seconds(name: str, B: int, reps: int) -> float:
    ctx = tmp.get_context("spawn")
    q = ctx.SimpleQueue()
    tmp.start_processes(_ddp_worker, args=(name, B, reps, 29500 + os.getpid() % 1000, q), nprocs=2,
                        start_method="spawn", join=True)
    return q.get()


def trainer_updates_per_s(cfg, dataset, precision: str, reps: int) -> float:
    """Updates per second of ``Trainer.train_step`` (not logging steps), after 5 warm-up updates."""
    import tempfile
    from dataclasses import replace

    from pad_mini.train import Trainer

    with tempfile.TemporaryDirectory() as d:
        tr = Trainer(replace(cfg, train=replace(cfg.train, precision=precision)), dataset, f"{d}/t.pt", device="cpu")
        return 1 / timeit(lambda: [tr.train_step() for _ in range(5)], reps) * 5


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--presets", nargs="+", default=["cpu-play", "cpu-noisy"])
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--bf16", action="store_true", help="also time the step under bfloat16 autocast, two threads")
    ap.add_argument("--trainer", default=None, metavar="DATASET",
                    help="also time the whole update (Trainer.train_step) on DATASET, float32 and bfloat16")
    ap.add_argument("--profile", action="store_true", help="print torch.profiler's table of one step")
    a = ap.parse_args()
    peak = matmul_peak()
    for name in a.presets:
        cfg = preset(name)
        B = cfg.train.batch_size
        step, old = Step(cfg, B), Step(cfg, B, old_path=True)
        t_old, t1 = timeit(old, a.reps), timeit(step, a.reps)
        flops_old, flops = count_flops(old), count_flops(step)
        print(f"{name:8s} one thread: old path {B / t_old:6.1f} samples/s ({flops_old / 1e9:.1f} GFLOP per step), "
              f"new path {B / t1:6.1f} ({flops / 1e9:.1f} GFLOP): {t_old / t1:.2f}x")
        torch.set_num_threads(2)
        t2 = timeit(step, a.reps)
        torch.set_num_threads(1)
        tp = two_process_seconds(name, B, a.reps)
        print(f"{name:8s} batch {B} T={cfg.train.refine_steps}: {B / t1:6.1f} samples/s one thread "
              f"({flops / t1 / 1e9:.1f} GFLOP/s = {flops / t1 / peak:.0%} of matmul); "
              f"{B / t2:6.1f} two threads ({t1 / t2:.2f}x); {B / tp:6.1f} two gloo processes ({t1 / tp:.2f}x)")
        if a.bf16:
            from pad_mini.planner import cpu_has_bf16

            torch.set_num_threads(2)
            t16 = timeit(Step(cfg, B, bf16=True), a.reps)
            t32 = timeit(step, a.reps)                     # float32 again, beside it
            torch.set_num_threads(1)
            print(f"{name:8s} two threads: float32 {B / t32:6.1f} samples/s, bfloat16 autocast {B / t16:6.1f} "
                  f"({t32 / t16:.2f}x; native bfloat16 matmuls: {cpu_has_bf16()})")
        if a.trainer:
            torch.set_num_threads(2)
            u32, u16 = (trainer_updates_per_s(cfg, a.trainer, p, a.reps) for p in ("float32", "bfloat16"))
            torch.set_num_threads(1)
            print(f"{name:8s} whole update (windows, Alg. 1, g, EMA {cfg.train.ema_decay}), two threads: "
                  f"float32 {u32:.2f} updates/s, bfloat16 autocast {u16:.2f} ({u16 / u32:.2f}x)")
        if a.profile:
            from torch.profiler import ProfilerActivity, profile

            with profile(activities=[ProfilerActivity.CPU]) as prof:
                step()
            print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=15))


if __name__ == "__main__":
    main()
