"""How many CPU cores are free (the default for evaluation workers and training threads), the device
each evaluation worker plans on, and stopping the worker processes that use them."""
from __future__ import annotations

import os
import signal
import sys

import psutil


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity; all of them where that is unknown)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def free_cores(at_most: int = 2, interval: float = 0.5) -> int:
    """Cores this process may use minus those busy now, rounded, in [1, at_most]: 2 on an idle
    2-core machine, 1 when another job holds a core. Busy is each usable core's use over the next
    ``interval`` seconds (psutil), not the load average, which counts a job that has just ended
    for a minute after (a read started right after training would get one worker)."""
    usable = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    per_cpu = psutil.cpu_percent(interval=interval, percpu=True)     # % per logical CPU
    use = [per_cpu[i] for i in usable if i < len(per_cpu)] if usable else per_cpu
    busy = sum(use) / 100
    return max(1, min(at_most, len(use) - int(busy + 0.5)))


def stop_workers_on_sigterm() -> None:
    """Make SIGTERM (``kill PID``) exit this command-line process through ``SystemExit``, so its
    ``with Pool`` blocks and ``finally`` clauses terminate the spawn workers. Python's default
    kills the parent alone and leaves its workers running until their current batch ends."""
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))


def torch_threads(n: int | None) -> None:
    """Set torch's threads in this process to ``n`` (None: leave them as they are)."""
    import torch

    if n is not None:
        torch.set_num_threads(n)


def worker_devices(device, workers: int, gpus: int | None = None) -> list:
    """The device each of ``workers`` processes plans on: ``cuda`` (or None where CUDA is present)
    with several GPUs visible spreads them round-robin, worker i on ``cuda:(i mod gpus)``; any
    other device is every worker's."""
    import torch

    if device is None and torch.cuda.is_available():
        device = "cuda"
    if str(device) != "cuda":
        return [device] * workers
    if gpus is None:
        gpus = torch.cuda.device_count()
    return [f"cuda:{i % gpus}" for i in range(workers)] if gpus > 1 else [device] * workers


def default_workers(device) -> int:
    """Evaluation processes when ``--workers`` is not given: the free cores, at most two on a CPU
    (each process plans there too); on a GPU the planner waits on the simulators, so every free core
    runs one."""
    from .checkpoint import default_device

    if default_device(device).type == "cuda":
        return free_cores(at_most=os.cpu_count() or 1)
    return free_cores()


def check_device(device) -> None:
    """Raise, before any worker starts, for a device this torch cannot plan on (``checkpoint.default_device``)."""
    from .checkpoint import default_device

    if device is not None:
        default_device(device)
