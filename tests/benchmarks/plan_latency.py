"""Benchmark one planning call (Alg. 2) of the shipped checkpoints at their stored settings (not a test).

    .venv/bin/python tests/benchmarks/plan_latency.py [--checkpoints A.pt B.pt] [--compile] [--than-t 8] [--profile]

For each checkpoint, in one run (so the ratios hold on a shared machine):
- ms per environment of one batched call for 10 environments (the evaluator's batch), and its
  achieved FLOP/s (``torch.utils.flop_counter``) as a share of a 2048^3 matmul's: the old path
  (every Transformer block over every token) against the new (the last block computes only the
  position the energy is read at), float32, and the new path in bfloat16 autocast
  (``Planner.bf16``); with ``--compile`` also ``torch.compile`` of the energy (compile time printed
  separately: it is paid once per process); where the stored T is not ``--than-t``, the new path
  at that T beside the stored one (both recipes planned with T = 8 before they took T = 2);
- whether the paths choose the same plan on fixed inputs (same generator state);
- with ``--profile``: torch.profiler's table of one batched call on the new path, by self CPU time;
- one ``Agent.act`` planning call for one environment with 1 torch thread and with torch's default
  threads, side by side, with the other core free and with it busy (a process doing matmuls there,
  as when a learner's notebook runs beside another job).
"""
import argparse
import multiprocessing as mp
import time

import numpy as np
import torch

from pad_mini.agent import load_batch_agent
from pad_mini.planner import cpu_has_bf16
from train_throughput import count_flops, matmul_peak, use_full_energy  # the sibling benchmark (same folder)

SHIPPED = ["data/checkpoints/pad_cpu_cube-single-play.pt", "data/checkpoints/pad_cpu_cube-single-noisy.pt"]
E = 10  # environments per batched call (evaluate.PROTOCOL_BATCH)


def inputs(m, seed: int = 0, envs: int = E):
    g = torch.Generator().manual_seed(seed)
    return torch.randn(envs, m.max_past, m.obs_dim, generator=g), torch.randn(envs, m.obs_dim, generator=g)


def seconds_per_call(planner, past, goal, reps: int) -> float:
    planner.plan(past, goal, record=False)                      # warm-up
    t0 = time.perf_counter()
    for _ in range(reps):
        planner.plan(past, goal, record=False)
    return (time.perf_counter() - t0) / reps


def same_plans(a, b, past, goal) -> tuple[float, float]:
    """Fraction of envs whose chosen candidate agrees, and the largest first-action difference."""
    a.gen.manual_seed(1)
    b.gen.manual_seed(1)
    pa, pb = a.plan(past, goal, record=False), b.plan(past, goal, record=False)
    return float((pa.chosen == pb.chosen).float().mean()), float((pa.actions - pb.actions).abs().max())


def _busy(stop) -> None:
    torch.set_num_threads(1)
    x = torch.randn(512, 512)
    while not stop.is_set():
        x @ x


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoints", nargs="+", default=SHIPPED)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--compile", action="store_true", help="also time torch.compile of the energy")
    ap.add_argument("--than-t", type=int, default=8, help="also time the new path with this many refinement steps")
    ap.add_argument("--profile", action="store_true", help="print torch.profiler's table of one batched call")
    a = ap.parse_args()
    default_threads = torch.get_num_threads()
    peak = matmul_peak()
    for path in a.checkpoints:
        torch.set_num_threads(1)
        old = load_batch_agent(path, threads=1).planner
        use_full_energy(old.model)
        new = load_batch_agent(path, threads=1).planner
        bf16 = load_batch_agent(path, threads=1).planner
        bf16.bf16 = True   # set after construction: on a CPU without native bfloat16 the planner refuses it
        c = old.cfg
        print(f"{path}: B={c.num_candidates} K={c.top_k} T={c.refine_steps} N={c.replan_every}, one torch thread")
        past, goal = inputs(old.model.cfg)
        t_old = seconds_per_call(old, past, goal, a.reps)
        t_new = seconds_per_call(new, past, goal, a.reps)
        t_bf16 = seconds_per_call(bf16, past, goal, a.reps)
        native = "native" if cpu_has_bf16() else "emulated: this CPU has no native bfloat16 matmuls"
        print(f"  batched call, per env: old path {1000 * t_old / E:.0f} ms, new path {1000 * t_new / E:.0f} ms "
              f"({t_old / t_new:.2f}x), new path in bfloat16 ({native}) {1000 * t_bf16 / E:.0f} ms "
              f"({t_new / t_bf16:.2f}x the new path)")
        if c.refine_steps != a.than_t:
            other_t = load_batch_agent(path, threads=1, refine_steps=a.than_t).planner
            t_other = seconds_per_call(other_t, past, goal, a.reps)
            print(f"  new path, float32, per env: T={c.refine_steps} (stored) {1000 * t_new / E:.0f} ms, "
                  f"T={a.than_t} {1000 * t_other / E:.0f} ms ({t_other / t_new:.2f}x the stored T's time)")
        for label, p, t in (("old path", old, t_old), ("new path", new, t_new)):
            flops = count_flops(lambda: p.plan(past, goal, record=False))
            print(f"  {label}, float32: {flops / 1e9:.1f} GFLOP per call, {flops / t / 1e9:.1f} GFLOP/s = "
                  f"{flops / t / peak:.0%} of matmul; at the matmul's rate {1000 * flops / peak / E:.0f} ms per env "
                  "(a call's cost is its FLOPs: B x T x the energy's forward and input-gradient)")
        for label, p in (("new path", new), ("bfloat16", bf16)):
            agree, dmax = same_plans(old, p, past, goal)
            print(f"  {label} against the old path on fixed inputs: same chosen candidate in {agree:.0%} of {E} "
                  f"envs, largest first-action difference {dmax:.1e}")
        if a.profile:
            from torch.profiler import ProfilerActivity, profile

            with profile(activities=[ProfilerActivity.CPU]) as prof:
                new.plan(past, goal, record=False)
            print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=15))
        if a.compile:
            comp = load_batch_agent(path, threads=1).planner
            comp.model.energy.compile(dynamic=False)
            t0 = time.perf_counter()
            comp.plan(past, goal, record=False)
            t_compile = time.perf_counter() - t0
            t_c = seconds_per_call(comp, past, goal, a.reps)
            agree_c, dmax_c = same_plans(old, comp, past, goal)
            print(f"  torch.compile of the new path (float32): {1000 * t_c / E:.0f} ms per env ({t_new / t_c:.2f}x "
                  f"the new path), compile "
                  f"{t_compile:.0f} s once per process; same plan in {agree_c:.0%}, max action diff {dmax_c:.1e}")
        one_past, one_goal = inputs(old.model.cfg, envs=1)
        for other in ("free", "busy"):
            stop = mp.Event()
            hog = mp.Process(target=_busy, args=(stop,)) if other == "busy" else None
            if hog is not None:
                hog.start()
            times = {}
            for threads in (1, default_threads):
                torch.set_num_threads(threads)
                times[threads] = seconds_per_call(new, one_past, one_goal, a.reps)
            if hog is not None:
                stop.set()
                hog.join()
            print(f"  one env (Agent.act's call), float32, other core {other}: {1000 * times[1]:.0f} ms with 1 "
                  f"thread, {1000 * times[default_threads]:.0f} ms with torch's default {default_threads} "
                  f"({times[default_threads] / times[1]:.2f}x the one-thread time)")
        torch.set_num_threads(1)


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
