"""Success against training time: a run's snapshots read in closed loop on the curve set.

    python -m pad_mini.train ... --curve           # keep weights every ninth of the run, then read them
    python -m pad_mini.curve data/checkpoints/NAME.pt [--episodes 10] [--weights both] [--finish-g N]

A run trained with ``--curve`` keeps its planning weights every few updates in ``NAME.snapshots/``
(``pad_mini.train.Trainer.snapshot``). Each is read with the OGBench protocol's five tasks on the
**curve set**: eval seed ``CURVE_SEED`` (the reported numbers use seed 0, choices the selection set
1000), ``CURVE_EPISODES`` episodes per task; the finished run (after g's final steps) is the last
point. The points go to ``NAME-curve.json`` beside the checkpoint, one per snapshot with its
update, training wall time and per-episode outcomes; a read that is stopped resumes point by point.
With ``--finish-g N`` each snapshot is first given N steps of g alone on its frozen encoder
(``pad_mini.finish``), so a point reads what a run stopped there would ship. Baselines that keep
snapshots in the same layout (``pad_mini.baselines --snapshot-every``) are read
the same way.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path

import numpy as np

from .cores import free_cores, stop_workers_on_sigterm
from .layout import TASK_IDS
from .runfiles import snapshot_dir

CURVE_SEED = 2000      # disjoint from seed 0 (reported) and 1000 (selection set): pad_mini.evaluate.episode_seed
CURVE_EPISODES = 10    # per task: 50 episodes a point, one standard error about 7 points at 50 %


def default_every(steps: int) -> int:
    """A ninth of the run, rounded to 500 updates (at least 1)."""
    return max(1, round(steps / 9 / 500) * 500) if steps >= 4500 else max(1, steps // 9)


def curve_path(out) -> Path:
    out = Path(out)
    return out.with_name(out.stem + "-curve.json")


def snapshots(out, weights: str = "planning") -> list[Path]:
    """The run's snapshot files in update order: ``planning`` (what plans: the EMA when the run keeps
    one), ``raw`` (the un-averaged weights of an EMA run) or ``both``."""
    files = sorted(snapshot_dir(out).glob("step*.pt"))
    raw = [f for f in files if f.stem.endswith("-raw")]
    plan = [f for f in files if not f.stem.endswith("-raw")]
    return {"planning": plan, "raw": raw, "both": plan + raw}[weights]


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def read_curve(out, result=None, episodes: int = CURVE_EPISODES, tasks=TASK_IDS, weights: str = "planning",
               workers: int | None = None, progress: bool = True, final: bool = True, steps=None,
               device=None, finish_g: int = 0) -> dict:
    """Read every snapshot of the run ``out`` (only those of the updates in ``steps`` if given; with
    ``final``, the finished checkpoint too) on the curve set; write and return the curve (``result``,
    default ``NAME-curve.json``). ``device``: where the planner runs (``pad_mini.evaluate.evaluate``).
    ``finish_g``: read each snapshot after that many steps of g on its encoder (``pad_mini.finish``;
    the finished run is read as it is)."""
    import torch

    from .checkpoint import load_raw
    from .evaluate import evaluate, write_result
    from .finish import finish, finished_path

    out = Path(out)
    result = Path(result) if result is not None else curve_path(out)
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    if weights not in ("planning", "raw", "both"):
        raise ValueError(f"weights must be planning, raw or both, got {weights!r}")
    if finish_g < 0:
        raise ValueError(f"finish_g must be >= 0 (0: read the snapshots as they are), got {finish_g}")
    files = snapshots(out, weights)
    if steps is not None:
        files = [f for f in files if int(f.stem[4:11]) in set(steps)]
    if final and out.exists():
        files.append(out)
    if not files:
        raise FileNotFoundError(f"{snapshot_dir(out)} holds no snapshots: train with --curve")
    setting = dict(seed=CURVE_SEED, episodes_per_task=episodes, tasks=list(tasks))
    if finish_g:
        setting["finish_g"] = finish_g           # absent: snapshots read as they are (files before it)
    curve = dict(run=str(out), **setting, points=[])
    if result.exists():
        old = json.loads(result.read_text())
        keys = [*setting, "finish_g"]
        if any(old.get(k) != setting.get(k) for k in keys):
            raise ValueError(f"{result} holds a curve read with {({k: old.get(k) for k in keys})}, not "
                             f"{({k: setting.get(k) for k in keys})}: choose another result file or delete it")
        curve = old
    done = {p["checkpoint_sha256"] for p in curve["points"]}
    workers = free_cores() if workers is None else workers
    for f in files:
        if finish_g and f != out:
            name = f"{finished_path(f, finish_g).parent.name}/{f.name}"
            f = finish(f, finish_g, progress=progress)          # kept: a second read finds it done
        else:
            name = f.name
        sha = _sha(f)
        if sha in done:
            continue
        if f == out:
            from .baselines import FORMATS as BASELINES
            from .checkpoint import READABLE, config_of

            ck = load_raw(out, formats=READABLE + tuple(BASELINES))
            if ck["format"] in BASELINES:
                if ck["step"] < ck["config"]["steps"]:
                    continue                                   # stopped early: its snapshots are the curve
            else:
                tc = config_of(ck).train
                if ck["step"] < tc.steps or ck.get("idm_step", 0) < tc.idm_final_steps:
                    continue                                   # unfinished: only its snapshots count
        t0 = time.time()
        partial = result.with_name(result.name + f".{sha}.partial.jsonl")
        res = evaluate(f, episodes=episodes, tasks=tasks, seed=CURVE_SEED, workers=workers, partial=partial,
                       progress=progress, device=device)
        kind = "final" if f == out else torch.load(f, map_location="cpu", weights_only=False).get("weights")
        point = dict(snapshot=name, weights=kind,
                     step=res["train_step"], wall_time_s=res["train_wall_time_s"], checkpoint_sha256=sha,
                     success=res["overall_success"],
                     per_task={k: v["success_rate"] for k, v in res["per_task"].items()},
                     outcomes={k: "".join("1" if e["success"] else "0" for e in v["episodes"])
                               for k, v in res["per_task"].items()},
                     read_s=round(time.time() - t0, 1))
        curve["points"].append(point)
        curve["points"].sort(key=lambda p: (is_raw(p), p["step"], p["weights"] == "final"))
        write_result(curve, result, partial)
        if progress:
            print(f"    {name}: {point['success']:.0%} at update {point['step']} "
                  f"({point['wall_time_s'] / 60:.0f} min of training; read in {point['read_s'] / 60:.1f} min)",
                  flush=True)
    return curve


def is_raw(point: dict) -> bool:
    """An EMA run's un-averaged weights, read as they are (given g's final steps, they act)."""
    return point["snapshot"].endswith("-raw.pt") and not str(point.get("weights")).endswith("+g")


def acting(curve: dict, raw: bool = False) -> list[dict]:
    """The points of the weights that act (planning weights, the finished run, finished snapshots, a
    baseline's snapshots), or with ``raw`` those of an EMA run's un-averaged weights, in update order."""
    return sorted((p for p in curve["points"] if is_raw(p) == raw), key=lambda p: p["step"])


def curves(paths) -> dict:
    """Several training seeds' curves of one method as arrays over their common points (each
    snapshot, then the finished run where it was read):
    ``step`` (K,), ``minutes`` (S, K) and ``success`` (S, K) for S seeds (K: the points all seeds have)."""
    key = lambda p: (p["step"], p["weights"] == "final")   # noqa: E731 (a finished run: after its snapshot)
    runs = [acting(json.loads(Path(p).read_text())) for p in paths]
    common = sorted(set.intersection(*[{key(p) for p in r} for r in runs])) if runs else []
    pick = [[next(p for p in r if key(p) == k) for k in common] for r in runs]
    return dict(step=np.array([k[0] for k in common]), minutes=np.array([[p["wall_time_s"] / 60 for p in r] for r in pick]),
                success=np.array([[p["success"] for p in r] for r in pick]), seeds=len(runs))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pad_mini.curve", description=__doc__.split("\n")[0])
    ap.add_argument("checkpoint", type=Path, help="a run trained with --curve (its snapshots lie beside it)")
    ap.add_argument("--out", type=Path, default=None, help="default: NAME-curve.json beside the checkpoint")
    ap.add_argument("--episodes", type=int, default=CURVE_EPISODES, help="per task")
    ap.add_argument("--weights", default="planning", help="planning (default), raw (an EMA run's trained "
                                                          "weights) or both")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--steps", nargs="+", default=None, metavar="N|final",
                    help="read only the snapshots of these updates, and the finished run if 'final' is among them")
    ap.add_argument("--finish-g", type=int, default=0, metavar="N",
                    help="first train g N steps alone on each snapshot's encoder, as a run stopped there would "
                         "(kept in NAME.snapshots/gN/)")
    args = ap.parse_args(argv)
    stop_workers_on_sigterm()
    try:
        if args.workers is not None and args.workers < 1:
            raise ValueError(f"--workers must be at least 1, got {args.workers}")
        steps = None if args.steps is None else [s for s in args.steps if s != "final"]
        if steps and not all(s.isdigit() for s in steps):
            raise ValueError(f"--steps takes update counts and 'final', got {' '.join(args.steps)}")
        curve = read_curve(args.checkpoint, args.out, args.episodes, weights=args.weights, workers=args.workers,
                           final=args.steps is None or "final" in args.steps,
                           steps=None if steps is None else [int(s) for s in steps], finish_g=args.finish_g)
    except (FileNotFoundError, ValueError, FloatingPointError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"{len(curve['points'])} points -> {args.out or curve_path(args.checkpoint)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
