"""One command per shipped model: dataset, training, g, the protocol read and the learning curve.

    python -m pad_mini.reproduce --dataset play --seed 0      # make reproduce DATASET=play SEED=0
    python -m pad_mini.reproduce --dataset noisy --seed 0

Stages, each skipped when its output is complete and resumed when it is not (run the same command
again after an interruption):

1. ``data/datasets/cube-single-{play,noisy}-v0.npz``: regenerated with OGBench's oracles if missing
   (1000 episodes, seed 0, two worker processes);
2. ``data/checkpoints/pad_cpu-{play,noisy}_seed{N}.pt``: the recipe preset ``cpu-play`` / ``cpu-noisy``
   trained from scratch with training seed N, then g's final steps (``pad_mini.train``; a checkpoint
   every few minutes);
3. ``data/results/cpu-{play,noisy}-seed{N}-evalseed{E}.json``: the OGBench protocol, 5 tasks x 20
   episodes, eval seed E (0: the reported number; 1000 and up: the selection set);
4. ``data/results/cpu-{play,noisy}-seed{N}-curve.png``: the learning curve, phases marked.

Two runs side by side (one per core) take ``--threads 1`` each. ``--no-projector`` trains the
recipe without p (the ablation of Table 4); its files are named ``cpu-...-noproj``. ``--ship``
then writes the run as the shipped ``data/checkpoints/pad_cpu_cube-single-{play,noisy}.pt`` (weights
only) with its log (the shipped files are the training-seed-0 runs).
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

from . import data as data_mod
from .checkpoint import config_of, load_raw, save_atomic
from .config import preset
from .cores import free_cores, stop_workers_on_sigterm
from .runs import EPISODES, RECIPES, paths  # noqa: F401 (re-exported)

def trained(path: Path, cfg) -> bool:
    """True when ``path`` holds a finished run of ``cfg``: every update and g's final steps."""
    if not path.exists():
        return False
    ck = load_raw(path)
    return ck["step"] >= cfg.train.steps and ck.get("idm_step", 0) >= cfg.train.idm_final_steps


def shipped_path(dataset: str, root: Path = Path("data")) -> Path:
    return root / "checkpoints" / f"pad_cpu_cube-single-{dataset}.pt"


def ship(dataset: str, seed: int = 0, root: Path = Path("data"), plan=None) -> Path:
    """Write a finished run as the shipped file: everything but the optimizers' and the sampler's
    state (which only resuming needs; a third of the size), storing the recipe's plan setting
    (``plan``, default its preset's), and its training log beside it."""
    src, dst = paths(dataset, seed, 0, root)["checkpoint"], shipped_path(dataset, root)
    ck = load_raw(src)
    cfg = config_of(ck)
    if not trained(src, cfg):
        raise ValueError(f"{src} is not finished (step {ck['step']} of {cfg.train.steps}); run reproduce first")
    keep = {k: v for k, v in ck.items() if k not in ("optimizer", "idm_optimizer", "rng")}
    plan = plan or preset(RECIPES[dataset]).plan
    keep["config"] = replace(cfg, plan=plan).to_dict()
    save_atomic(dict(keep, shipped_from=src.name), dst)
    shutil.copyfile(src.with_suffix(".log.jsonl"), dst.with_suffix(".log.jsonl"))
    print(f"shipped {src} -> {dst}", flush=True)
    return dst


def stage(n: int, what: str, of: int = 4) -> None:
    print(f"[{n}/{of}] {what}", flush=True)


def reproduce(dataset: str, seed: int = 0, eval_seed: int = 0, threads: int | None = None,
              workers: int | None = None, root: Path = Path("data"), episodes: int = 20,
              progress: bool = True, cfg=None, projector: bool = True, recipe: str | None = None,
              curve: int | None = None, device=None) -> dict:
    """Run the stages for one recipe and training seed; return the protocol's result dict.
    ``recipe`` names another preset than the dataset's recipe (``lecture-play``); ``cfg`` replaces
    the preset (tests train the tiny preset through the same stages); ``projector=False`` is the
    ablation of Table 4 (refinement without p). ``curve``: keep the weights every ``curve`` updates
    (-1: a ninth of the run) and read them on the curve set (``pad_mini.curve``). ``device``: where
    training and planning run (None: CUDA when present, else the CPU)."""
    from .curve import default_every, read_curve
    from .cores import check_device, default_workers
    from .evaluate import evaluate, write_result
    from .train import train

    if dataset not in RECIPES:
        raise ValueError(f"unknown dataset {dataset!r}; choose one of {', '.join(RECIPES)}")
    if recipe is not None:
        preset(recipe)                                  # an unknown preset fails here, before any work
    if not 0 <= seed < 2**63 or not 0 <= eval_seed < 2**63:
        raise ValueError(f"--seed and --eval-seed must be in [0, 2**63), got {seed} and {eval_seed}")
    check_device(device)
    workers = default_workers(device) if workers is None else workers
    p = paths(dataset, seed, eval_seed, root, projector, recipe)
    cfg = cfg or preset(recipe or RECIPES[dataset])
    if not projector:
        cfg = replace(cfg, name=cfg.name + "-noproj", model=replace(cfg.model, use_projector=False))
    every = 0 if curve is None else default_every(cfg.train.steps) if curve == -1 else curve
    n = 5 if every else 4
    expect = dict(episodes=episodes, seed=eval_seed, planner=dict(asdict(cfg.plan), bf16=False))
    if p["result"].exists():                            # a read that is not this one is refused before any work
        _check_result(p["result"], **expect)
    t0 = time.time()

    stage(1, f"dataset {p['dataset']}", n)
    if p["dataset"].exists():
        data_mod.validate_file(p["dataset"])
    elif data_mod.main(["generate", "--dataset", f"cube-single-{dataset}-v0", "--episodes", str(p["episodes"]),
                        "--seed", "0", "--out", str(p["dataset"]), "--workers", "2"]) != 0:  # data/README.md's command
        raise ValueError(f"generating {p['dataset']} failed (its error is above)")

    stage(2, f"train {cfg.name} with seed {seed} -> {p['checkpoint']}", n)
    if trained(p["checkpoint"], cfg):
        print(f"    {p['checkpoint']} is complete", flush=True)
    else:   # a log without a checkpoint (a run killed before its first one) cannot resume: it restarts
        train(cfg, p["dataset"], p["checkpoint"], seed=seed, resume=p["checkpoint"].exists(),
              overwrite=not p["checkpoint"].exists(), progress=progress, snapshot_every=every,
              threads=free_cores() if threads is None else threads, device=device)

    stage(3, f"protocol, eval seed {eval_seed} -> {p['result']}", n)
    if p["result"].exists():
        res = _check_result(p["result"], checkpoint=p["checkpoint"], **expect)
        print(f"    {p['result']} exists and is this read", flush=True)
    else:
        partial = p["result"].with_name(p["result"].name + ".partial.jsonl")
        # The recipe's plan setting (B, K, T, N), whatever the run stored when it trained.
        res = evaluate(p["checkpoint"], episodes=episodes, seed=eval_seed, partial=partial,
                       workers=workers, progress=progress, device=device, **asdict(cfg.plan))
        res["command"] = (f"python -m pad_mini.reproduce --dataset {dataset} --seed {seed} "
                          f"--eval-seed {eval_seed}" + ("" if projector else " --no-projector")
                          + (f" --preset {recipe}" if recipe else ""))
        write_result(res, p["result"], partial)

    if every:
        stage(4, f"success against training time on the curve set -> {p['curveset']}", n)
        read_curve(p["checkpoint"], p["curveset"], workers=workers, progress=progress, device=device)

    stage(n, f"learning curve -> {p['curve']}", n)
    import matplotlib.pyplot as plt

    from .draw_results import plot_training_curve  # plotting only here: the method never imports it

    fig = plot_training_curve(p["checkpoint"].with_suffix(".log.jsonl"), cfg.train, title=p["checkpoint"].stem)
    fig.savefig(p["curve"], dpi=110, bbox_inches="tight")
    plt.close(fig)
    print(f"overall success {res['overall_success']:.2f} on eval seed {eval_seed} "
          f"(training {res['train_wall_time_s'] / 60:.0f} min; this command {(time.time() - t0) / 60:.0f} min)")
    return res


def _check_result(path: Path, **expect) -> dict:
    """The result in ``path`` if it is the read ``expect`` describes (``results.read_problems``)."""
    from .results import read_problems

    res = json.loads(path.read_text())
    problems = read_problems(res, **expect)
    if problems:
        raise ValueError(f"{path} exists but is not this stage's read ({'; '.join(problems)}): move it away "
                         "to read again")
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pad_mini.reproduce", description=__doc__.split("\n")[0])
    ap.add_argument("--dataset", required=True, help="play or noisy")
    ap.add_argument("--seed", type=int, default=0, help="training seed (initialisation, window draws)")
    ap.add_argument("--eval-seed", type=int, default=0, help="0: the reported read; >= 1000: selection set")
    ap.add_argument("--threads", type=int, default=None,
                    help="torch threads for training (default: 2 where two cores are free, else 1)")
    ap.add_argument("--workers", type=int, default=None, help="evaluation processes (default as --threads)")
    ap.add_argument("--no-projector", action="store_true", help="the projector ablation (Table 4)")
    ap.add_argument("--preset", default=None, help="another preset than the dataset's recipe (lecture-play)")
    ap.add_argument("--curve", type=int, nargs="?", const=-1, default=None, metavar="EVERY",
                    help="keep the weights every EVERY updates (default: a ninth of the run) and read each "
                         "on the curve set (5 tasks x 10 episodes, eval seed 2000; about 2-3 min a point)")
    ap.add_argument("--device", default=None,
                    help="where training and planning run: cpu, cuda or cuda:N (default: CUDA when present)")
    ap.add_argument("--ship", action="store_true",
                    help="then write the run as data/checkpoints/pad_cpu_cube-single-DATASET.pt (weights only)")
    args = ap.parse_args(argv)
    from .train import Interrupted

    stop_workers_on_sigterm()
    try:
        for flag, v in (("--threads", args.threads), ("--workers", args.workers)):
            if v is not None and v < 1:
                raise ValueError(f"{flag} must be at least 1, got {v}")
        from .checks import warn_threads

        warn_threads(args.threads)
        if args.ship and args.no_projector:
            raise ValueError("--ship writes the recipe's shipped file; the projector ablation is not shipped")
        if args.ship and args.preset:
            raise ValueError("--ship writes the recipe's shipped file; train the recipe (no --preset)")
        if args.curve is not None and args.curve < 1 and args.curve != -1:
            raise ValueError(f"--curve EVERY must be a positive number of updates, got {args.curve}")
        reproduce(args.dataset, args.seed, args.eval_seed, args.threads, args.workers,
                  projector=not args.no_projector, recipe=args.preset, curve=args.curve, device=args.device)
        if args.ship:
            ship(args.dataset, args.seed)
    except Interrupted as e:
        print(f"interrupted: {e}", file=sys.stderr)
        return 130
    except (FileNotFoundError, FileExistsError, ValueError, FloatingPointError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
