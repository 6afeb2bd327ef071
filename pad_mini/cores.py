"""How many CPU cores are free: the default for evaluation workers and training threads."""
from __future__ import annotations

import os

import psutil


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
