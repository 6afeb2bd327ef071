"""One seeding call for python, numpy, torch and (optionally) an environment, and derived seeds."""
from __future__ import annotations

import random

import numpy as np
import torch


def derive_seed(*keys: int) -> int:
    """A 32-bit seed determined by ``keys`` alone (numpy's ``SeedSequence``): the seed of one data
    episode is ``derive_seed(seed, episode)``, whichever worker runs it."""
    return int(np.random.SeedSequence(list(keys)).generate_state(1)[0])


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


def rng_bytes(gen: torch.Generator) -> bytes:
    """A generator's state as bytes, which ``torch.load``'s ``map_location`` leaves alone."""
    return gen.get_state().numpy().tobytes()


def rng_state(saved) -> torch.Tensor:
    """The CPU ByteTensor ``Generator.set_state`` takes, from ``rng_bytes`` or from the tensor that
    files written before the device work hold (loaded on whatever device ``map_location`` named)."""
    if isinstance(saved, (bytes, bytearray)):
        return torch.frombuffer(bytearray(saved), dtype=torch.uint8)
    if saved.is_meta:
        raise ValueError("the checkpoint's generator state was loaded on the meta device: load it on a real one")
    return saved.to("cpu", torch.uint8)
