"""Where a recipe run's files live: its dataset, checkpoint, result and curve files (read by
``reproduce`` and by the readers in ``results``)."""
from __future__ import annotations

from pathlib import Path

RECIPES = {"play": "cpu-play", "noisy": "cpu-noisy"}
EPISODES = {"lecture-play": 400}   # training episodes a preset's dataset holds when not OGBench's 1000


def paths(dataset: str, seed: int, eval_seed: int, root: Path = Path("data"), projector: bool = True,
          recipe: str | None = None) -> dict:
    recipe = recipe or RECIPES[dataset]
    name = recipe + ("" if projector else "-noproj")
    episodes = EPISODES.get(recipe, 1000)
    folder = root / "datasets" / ("" if episodes == 1000 else f"{episodes}ep")
    return dict(dataset=folder / f"cube-single-{dataset}-v0.npz", episodes=episodes,
                checkpoint=root / "checkpoints" / f"pad_{name}_seed{seed}.pt",
                result=root / "results" / f"{name}-seed{seed}-evalseed{eval_seed}.json",
                curveset=root / "results" / f"{name}-seed{seed}-curveset.json",
                curve=root / "results" / f"{name}-seed{seed}-curve.png")
