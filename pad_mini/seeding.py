"""One seeding call for python, numpy, torch and (optionally) an environment."""
from __future__ import annotations

import random

import numpy as np
import torch


def seed_everything(seed: int, env=None) -> np.random.Generator:
    """Seed ``random``, numpy's global RNG, torch (CPU and CUDA) and ``env``.

    OGBench's scripted oracles draw from numpy's *global* RNG, so it is seeded
    too. ``env`` (a gymnasium env) is reset with ``seed``; its observation is
    discarded. Returns a fresh ``np.random.Generator(seed)`` for code that
    prefers an explicit generator (``env.action_space.seed`` does nothing in
    OGBench: its ``action_space`` is rebuilt on every access).
    """
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)
    if env is not None:
        env.reset(seed=seed)
    return np.random.default_rng(seed)
