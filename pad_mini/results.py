"""The protocol's result files read back over training seeds, as the paper reports them (mean ± std).

    reads = recipe_reads("play")                 # {training seed: result dict} for the reads that exist
    mean, std = mean_std(overall(reads))         # percent, std over training seeds (ddof=1)
    shipped_read("play")                         # the path of the shipped file's reported read
    only_in(a, b)                                # episodes two reads of the same seeds disagree on
    failures(result)                             # how the failed episodes end
    read_problems(result, seed=0, checkpoint=p)  # how a result differs from the read expected ([]: none)

A read that is not the protocol's (other episodes, tasks or eval seed) or that names a checkpoint
whose file here holds other weights is left out of ``recipe_reads``, with a warning that says why.
"""
from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

from .checkpoint import file_sha256, weights_sha256
from .evaluate import LIFTED
from .layout import TASK_IDS
from .runs import paths

SEEDS = (0, 1, 2)   # the recipe's training seeds (data/experiments.md, "The recipes")
PROTOCOL_EPISODES = 20   # per task (paper Sec. 5, OGBench)


def same_weights(result: dict, checkpoint) -> bool:
    """True when ``result`` was read on the file ``checkpoint`` (same bytes), or on one with the same
    weights (a shipped file and its run: ``weights_sha256``, recorded since it was added)."""
    if result.get("checkpoint_sha256") == file_sha256(checkpoint):
        return True
    if result.get("weights_sha256") is None:
        return False
    from .baselines import FORMATS
    from .checkpoint import READABLE, load_raw

    return result["weights_sha256"] == weights_sha256(load_raw(checkpoint, formats=READABLE + tuple(FORMATS)))


def read_problems(result: dict, episodes: int = PROTOCOL_EPISODES, tasks=TASK_IDS, seed: int | None = None,
                  checkpoint=None, planner: dict | None = None) -> list:
    """How a result file differs from the read a reader expects, one phrase each (empty: it is that
    read): episodes per task (as stated and as recorded), tasks, eval seed, plan setting, and the
    weights of ``checkpoint`` when that file exists."""
    out, n = [], result.get("episodes_per_task")
    if n != episodes:
        out.append(f"{n} episodes per task, not {episodes}")
    counts = {k: len(t.get("episodes", ())) for k, t in result.get("per_task", {}).items()}
    if any(c != n for c in counts.values()):
        out.append(f"it records {counts} episodes per task while saying {n}")
    if list(result.get("tasks", ())) != list(tasks) or [int(k) for k in counts] != list(tasks):
        out.append(f"tasks {result.get('tasks')}, not {list(tasks)}")
    if seed is not None and result.get("seed") != seed:
        out.append(f"eval seed {result.get('seed')}, not {seed}")
    if planner is not None and result.get("planner") != planner:
        out.append(f"plan setting {result.get('planner')}, not {planner}")
    if checkpoint is not None and Path(checkpoint).is_file() and not same_weights(result, checkpoint):
        out.append(f"it was read on a checkpoint with sha {result.get('checkpoint_sha256')}, and {checkpoint} "
                   f"is another file with other weights (sha {file_sha256(checkpoint)})")
    return out


def named_checkpoint(result: dict, root: Path = Path("data")) -> Path | None:
    """The checkpoint a result names, in ``root``'s checkpoints folder, when that file is there."""
    p = Path(root) / "checkpoints" / Path(str(result.get("checkpoint", ""))).name
    return p if p.is_file() else None


def shipped_read(dataset: str, root: Path = Path("data")) -> Path:
    """The reported read (eval seed 0) of the shipped file: its training-seed-0 run's read."""
    return paths(dataset, 0, 0, root=Path(root))["result"]


def recipe_reads(dataset: str, eval_seed: int = 0, seeds=SEEDS, root: Path = Path("data"),
                 projector: bool = True) -> dict:
    """``{seed: result}`` for each training seed of a recipe whose protocol read on ``eval_seed`` exists
    and is that read (``read_problems``: the run's checkpoint, or the one the file names, when here)."""
    out = {}
    for s in seeds:
        p = paths(dataset, s, eval_seed, root=Path(root), projector=projector)
        if p["result"].exists():
            res = json.loads(p["result"].read_text())
            ckpt = p["checkpoint"] if p["checkpoint"].is_file() else named_checkpoint(res, root)
            problems = read_problems(res, seed=eval_seed, checkpoint=ckpt)
            if problems:
                warnings.warn(f"{p['result']} is left out: {'; '.join(problems)}", stacklevel=2)
                continue
            out[s] = res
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
