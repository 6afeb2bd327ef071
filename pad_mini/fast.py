"""The one fast-mode switch of pad-mini.

Fast mode is on when ``PAD_MINI_FAST=1`` or ``CI`` is set (any non-empty value
other than ``0``/``false``). Notebooks and tests shrink their work with
``fast_or(full, fast)``; every code path still runs, just on less data.
"""
from __future__ import annotations

import os
from typing import TypeVar

T = TypeVar("T")

_OFF = {"", "0", "false", "no", "off"}


def _env_on(name: str) -> bool:
    return os.environ.get(name, "").strip().lower() not in _OFF


def is_fast() -> bool:
    """True when ``PAD_MINI_FAST`` or ``CI`` asks for fast mode (read at call time)."""
    return _env_on("PAD_MINI_FAST") or _env_on("CI")


def fast_or(full: T, fast: T) -> T:
    """Return ``fast`` in fast mode, else ``full``: ``steps = fast_or(20_000, 50)``."""
    return fast if is_fast() else full
