"""free_cores: the default for evaluation workers and training threads counts the cores busy now;
``kill PID`` of a command with worker processes stops them too."""
import os
import subprocess
import sys
import time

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


def _terminate_once_workers_run(args: list) -> tuple[int, list]:
    """Start ``python -m ARGS``, wait until two of its children have done work, SIGTERM the parent;
    return its exit status and the children still alive a minute later."""
    proc = subprocess.Popen([sys.executable, "-m", *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    parent, workers = psutil.Process(proc.pid), []
    for _ in range(600):                                   # spawned workers import torch / mujoco first
        workers = parent.children()
        if len([w for w in workers if w.cpu_times().user > 0.5]) >= 2:
            break
        time.sleep(0.2)
    assert len(workers) >= 2, f"{args[0]} started no workers"
    proc.terminate()
    rc = proc.wait(timeout=120)
    return rc, psutil.wait_procs(workers, timeout=60)[1]


def test_sigterm_to_the_evaluator_stops_its_workers(tiny_checkpoint, tmp_path):
    out = tmp_path / "res.json"
    rc, alive = _terminate_once_workers_run(["pad_mini.evaluate", "--checkpoint", str(tiny_checkpoint[0]),
                                             "--episodes", "200", "--envs", "2", "--num-candidates", "8",
                                             "--workers", "2", "--out", str(out)])
    assert rc == 143 and not alive, f"workers left running: {[w.pid for w in alive]}"
    assert not out.exists()


def test_sigterm_to_dataset_generation_stops_its_workers(tmp_path):
    out = tmp_path / "cube-single-play-v0.npz"
    rc, alive = _terminate_once_workers_run(["pad_mini.data", "generate", "--dataset", "cube-single-play-v0",
                                             "--episodes", "200", "--rows", "400", "--workers", "2",
                                             "--out", str(out)])
    assert rc == 143 and not alive, f"workers left running: {[w.pid for w in alive]}"
    assert not out.exists()
