"""How many CPU cores are free (the default for evaluation workers and training threads), and
stopping the worker processes that use them."""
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
