"""The protocol's result files read back over training seeds, as the paper reports them (mean ± std).

    reads = recipe_reads("play")                 # {training seed: result dict} for the reads that exist
    mean, std = mean_std(overall(reads))         # percent, std over training seeds (ddof=1)
    shipped_read("play")                         # the path of the shipped file's reported read
    only_in(a, b)                                # episodes two reads of the same seeds disagree on
    failures(result)                             # how the failed episodes end
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .evaluate import LIFTED
from .reproduce import paths

SEEDS = (0, 1, 2)   # the recipe's training seeds (data/experiments.md, "The recipes")


def shipped_read(dataset: str, root: Path = Path("data")) -> Path:
    """The reported read (eval seed 0) of the shipped file: its training-seed-0 run's read."""
    return paths(dataset, 0, 0, root=Path(root))["result"]


def recipe_reads(dataset: str, eval_seed: int = 0, seeds=SEEDS, root: Path = Path("data"),
                 projector: bool = True) -> dict:
    """``{seed: result}`` for each training seed of a recipe whose protocol read on ``eval_seed`` exists."""
    out = {}
    for s in seeds:
        p = paths(dataset, s, eval_seed, root=Path(root), projector=projector)["result"]
        if p.exists():
            out[s] = json.loads(p.read_text())
    return out


def overall(reads: dict) -> np.ndarray:
    """Overall success in percent, one value per read, in seed order: (n,)."""
    return np.array([100.0 * reads[s]["overall_success"] for s in sorted(reads)])


def mean_std(values) -> tuple:
    """Mean and sample standard deviation (ddof=1; nan below two values)."""
    v = np.asarray(values, dtype=float)
    return float(v.mean()) if v.size else float("nan"), float(v.std(ddof=1)) if v.size > 1 else float("nan")


def fmt(values) -> str:
    """A table cell: ``"87.3 ± 4.2 (3 seeds)"``, ``"89 (1 seed)"`` or ``"–"`` when nothing was read."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return "–"
    if v.size == 1:
        return f"{v[0]:.0f} (1 seed)"
    m, s = mean_std(v)
    return f"{m:.1f} ± {s:.1f} ({v.size} seeds)"


def episodes(result: dict) -> list:
    """Every episode of a protocol read, task by task, in the order they ran."""
    return [e for t in result["per_task"].values() for e in t["episodes"]]


def only_in(a: dict, b: dict) -> tuple:
    """Two reads of the same episodes (same eval seed): how many succeed in ``a`` only, in ``b`` only."""
    ea, eb = episodes(a), episodes(b)
    if [e["seed"] for e in ea] != [e["seed"] for e in eb]:
        raise ValueError("the two reads ran different episodes (another eval seed or task list)")
    return (sum(x["success"] and not y["success"] for x, y in zip(ea, eb)),
            sum(y["success"] and not x["success"] for x, y in zip(ea, eb)))


def failures(result: dict) -> dict:
    """The failed episodes by their end state: ever lifted the cube, still holding it at the end."""
    failed = [e for e in episodes(result) if not e["success"]]
    return dict(failed=len(failed), lifted=sum(e["max_lift"] > LIFTED for e in failed),
                holding=sum(bool(e["final_contact"]) for e in failed))
