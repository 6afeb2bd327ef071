"""Checks of command-line input made before any work starts: output paths, seeds, threads.

Each raises ``ValueError`` with one line naming the argument and what to do (the commands print it
after ``error:`` and exit with status 2); ``warn_threads`` only warns.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

SEED_END = 2**63   # seeds lie in [0, 2**63): torch.manual_seed takes a signed 64-bit integer


def check_seed(seed, flag: str = "--seed") -> int:
    """``seed`` as an int in [0, 2**63); numpy integers pass."""
    import numbers

    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or not 0 <= seed < SEED_END:
        raise ValueError(f"{flag} must be an integer in [0, 2**63), got {seed!r}")
    return int(seed)


def _creatable_under(path: Path, flag: str) -> None:
    """The nearest existing folder above ``path`` is a writable folder, not a file."""
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ValueError(f"{flag} {path} lies inside {parent}, which is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{flag} {path}: cannot create files under {parent} (not writable)")


def check_out_file(path, flag: str = "--out") -> Path:
    """``path`` can be written as a file: not a folder, its folder a folder (or creatable as one)."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{flag} {path} is a folder: give a file name such as {path / 'out'}")
    if path.exists() and not os.access(path, os.W_OK):
        raise ValueError(f"{flag} {path} exists and is not writable")
    _creatable_under(path, flag)
    return path


def check_out_dir(path, flag: str = "--out") -> Path:
    """``path`` is a writable folder, or one that can be created."""
    path = Path(path)
    if path.exists():
        if not path.is_dir():
            raise ValueError(f"{flag} {path} is a file: give a folder")
        if not os.access(path, os.W_OK | os.X_OK):
            raise ValueError(f"{flag} {path}: the folder is not writable")
        return path
    _creatable_under(path, flag)
    return path


def warn_threads(n: int | None, flag: str = "--threads") -> None:
    """One line on stderr when ``n`` threads exceed the cores this process may use: torch's threads
    then wait on each other at every op (a run many times slower, not faster)."""
    from .cores import usable_cores

    cores = usable_cores()
    if n is not None and n > cores:
        print(f"warning: {flag} {n} is more than the {cores} cores this process may use; its threads will "
              f"wait on each other (many times slower): use {flag} {cores} or fewer", file=sys.stderr)
