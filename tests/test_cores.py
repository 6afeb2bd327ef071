"""free_cores: the default for evaluation workers and training threads counts the cores busy now."""
import os

import psutil
import pytest

from pad_mini import cores


@pytest.fixture
def two_cpus(monkeypatch):
    if hasattr(os, "sched_getaffinity"):
        monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1})
    monkeypatch.setattr(os, "getloadavg", lambda: (2.0, 2.0, 2.0), raising=False)  # a job that just ended

    def sample(use):
        monkeypatch.setattr(psutil, "cpu_percent", lambda interval, percpu: list(use))
    return sample


@pytest.mark.parametrize("use, free", [([1.0, 3.0], 2), ([100.0, 2.0], 1), ([100.0, 100.0], 1), ([60.0, 40.0], 1)])
def test_free_cores_counts_the_cores_busy_now(two_cpus, use, free):
    two_cpus(use)
    assert cores.free_cores() == free


def test_free_cores_never_exceeds_its_cap(two_cpus):
    two_cpus([0.0, 0.0])
    assert cores.free_cores(at_most=1) == 1
