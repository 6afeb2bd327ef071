"""The held-out episodes every notebook reads: 20 episodes per dataset, shipped in ``data/held_out/``.

Episode ``i`` of a generated file is seeded ``derive_seed(seed, i)`` (``pad_mini.data``). The
training files use seed 0 and episodes 0-999, their validation splits episodes 1000-1099; the
held-out files use seed 0 and episodes 1,000,000-1,000,019, so no training (or validation) episode
shares a seed with them (``tests/test_heldout.py`` checks the seeds and the first states). They
were written by::

    python -m pad_mini.data generate --dataset cube-single-play-v0 --episodes 20 --val-episodes 0 \\
        --first-episode 1000000 --seed 0 --out data/held_out/cube-single-play-v0.npz
    (the same with cube-single-noisy-v0)

about 20,000 rows and 5 MB per dataset.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import data
from .seeding import derive_seed

ROOT = Path(__file__).resolve().parents[1] / "data" / "held_out"
SEED = 0                   # the data seed, as for the training files
FIRST_EPISODE = 1_000_000  # episode indices FIRST_EPISODE ... FIRST_EPISODE + EPISODES - 1
EPISODES = 20
TRAINING_EPISODES = range(0, 1100)  # what `generate --episodes 1000 --seed 0` seeds: 1000 training + 100 validation


def command(dataset: str, root: Path = ROOT) -> str:
    """The command that wrote ``root/<dataset>.npz``."""
    return (f"python -m pad_mini.data generate --dataset {dataset} --episodes {EPISODES} --val-episodes 0 "
            f"--first-episode {FIRST_EPISODE} --seed {SEED} --out {Path(root) / (dataset + '.npz')}")


def path(dataset: str, root: Path = ROOT) -> Path:
    """``root/<dataset>.npz`` (``data/held_out/`` of the repository by default)."""
    if dataset not in data.KINDS:
        raise ValueError(f"unknown dataset {dataset!r}; expected one of {sorted(data.KINDS)}")
    p = Path(root) / f"{dataset}.npz"
    if not p.exists():
        raise FileNotFoundError(f"held-out episodes {p} not found (the repository ships them); write them with:\n"
                                f"  {command(dataset, root)}")
    return p


def episode_seeds(episodes: int = EPISODES) -> list[int]:
    """The env seeds of the held-out episodes, in file order."""
    return [derive_seed(SEED, FIRST_EPISODE + i) for i in range(episodes)]


def training_seeds() -> set[int]:
    """The env seeds of every episode of the training files and their validation splits."""
    return {derive_seed(SEED, i) for i in TRAINING_EPISODES}


def load(dataset: str, episodes: int | None = None, root: Path = ROOT) -> dict:
    """The first ``episodes`` (all if None) held-out episodes of ``dataset``, loaded as
    ``pad_mini.data.load`` loads a full file: OGBench's compact format plus ``valids``."""
    p = path(dataset, root)
    ds = data.load(p)
    bounds = data.episode_bounds(ds)
    n = len(bounds) if episodes is None else episodes
    if not 1 <= n <= len(bounds):
        raise ValueError(f"episodes must be between 1 and {len(bounds)} (the episodes in {p}), got {n}")
    end = int(bounds[n - 1, 1])
    return {k: v[:end] for k, v in ds.items()}


def describe(dataset: str, ds: dict) -> str:
    """One line saying what ``load(dataset, ...)`` returned."""
    n = len(data.episode_bounds(ds))
    return (f"{n} held-out {dataset} episodes ({len(ds['observations']):,} rows; data seed {SEED}, episodes "
            f"{FIRST_EPISODE:,}-{FIRST_EPISODE + n - 1:,}: no model here was trained on them)")


@dataclass
class States:
    """Raw rows of a few held-out episodes."""

    obs: np.ndarray      # (N, S)
    actions: np.ndarray  # (N, A)
    bounds: np.ndarray   # (episodes, 2) first and one-past-last row of each episode
    source: str          # where they came from


def states(dataset: str, episodes: int | None = None) -> States:
    """The first ``episodes`` held-out episodes of ``dataset`` as ``States`` (what notebooks 04-05 plan from)."""
    ds = load(dataset, episodes)
    return States(ds["observations"], ds["actions"], data.episode_bounds(ds), describe(dataset, ds))
