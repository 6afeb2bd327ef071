"""Shared fixtures: a small generated dataset and a tiny model trained on it (fast mode)."""
from __future__ import annotations

from dataclasses import replace

import pytest

from pad_mini.config import one_phase, preset


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory):
    """6 play episodes of 400 rows, written with the real generator (``pad_mini.data``)."""
    from pad_mini.data import generate, save_npz

    path = tmp_path_factory.mktemp("data") / "cube-single-play-v0.npz"
    arrays, _ = generate("play", episodes=6, seed=0, rows=400, progress=False)
    save_npz(path, arrays)
    return path


@pytest.fixture(scope="session")
def tiny_checkpoint(small_dataset, tmp_path_factory):
    """The tiny preset trained 300 steps on ``small_dataset``: (path, Trainer)."""
    from pad_mini.train import train

    cfg = preset("tiny")
    cfg = replace(cfg, train=one_phase(cfg.train, steps=300))
    out = tmp_path_factory.mktemp("ckpt") / "tiny.pt"
    tr = train(cfg, small_dataset, out, seed=0, progress=False)
    return out, tr
