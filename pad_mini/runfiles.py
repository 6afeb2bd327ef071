"""The files a training run writes beside its checkpoint, and the lock that keeps a second run
off them."""
from __future__ import annotations

import os
from pathlib import Path


def snapshot_dir(out) -> Path:
    """Where a run keeps the weights it had every few updates: ``NAME.snapshots/`` beside ``NAME.pt``
    (PaD's and the baselines' runs alike; ``pad_mini.curve`` reads them)."""
    out = Path(out)
    return out.with_name(out.stem + ".snapshots")


class RunLock:
    """``NAME.lock`` beside a checkpoint while a run writes it: a second run on the same ``--out``
    is refused (a lock whose process has died is taken over)."""

    def __init__(self, out):
        self.path = Path(out).with_name(Path(out).name + ".lock")

    def __enter__(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                try:
                    pid = int(self.path.read_text() or 0)
                except (OSError, ValueError):
                    pid = 0
                if pid and _alive(pid):
                    raise FileExistsError(f"another run (pid {pid}) is writing {self.path.with_suffix('')}: "
                                          "wait for it or choose another --out") from None
                self.path.unlink(missing_ok=True)        # stale: its process is gone
                continue
            os.write(fd, str(os.getpid()).encode())
            os.close(fd)
            return self
        raise FileExistsError(f"cannot take the lock {self.path}")

    def __exit__(self, *exc):
        self.path.unlink(missing_ok=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def run_files(out) -> list[Path]:
    """Everything a run writes beside ``out``: the checkpoint, its log, its snapshots."""
    out = Path(out)
    return [p for p in (out, out.with_suffix(".log.jsonl"), snapshot_dir(out)) if p.exists()]
