"""How many CPU cores are free: the default for evaluation workers and training threads."""
from __future__ import annotations

import os


def free_cores(at_most: int = 2) -> int:
    """Cores this process may use minus the 1-minute load average, rounded, in [1, at_most]:
    2 on an idle 2-core machine, 1 when another job holds a core."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    busy = os.getloadavg()[0] if hasattr(os, "getloadavg") else 0.0
    return max(1, min(at_most, cores - int(busy + 0.5)))
