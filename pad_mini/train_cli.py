"""The training command line (``python -m pad_mini.train`` runs ``main``)::

    python -m pad_mini.train --dataset data/datasets/cube-single-play-v0.npz --preset cpu-play \\
        --out data/checkpoints/NAME.pt [--seed 0] [--resume]

    torchrun --nproc_per_node=N -m pad_mini.train --preset paper --dataset ... --out ... [--device cuda]

Under ``torchrun`` the processes train data-parallel: the batch is split over them. Every argument
is checked before the dataset is read or a file is written; bad input gets one line and exit
status 2, an interrupt exit status 130 with the checkpoint saved.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import torch

from . import distributed as dist_mod
from .config import PRECISIONS, one_phase, preset
from .cores import free_cores
from .optim import precision_context
from .train import Interrupted, train


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pad_mini.train", description="Train PaD (Alg. 1) and g.")
    ap.add_argument("--dataset", required=True, type=Path)
    ap.add_argument("--preset", default="cpu-play", help="cpu-play, cpu-noisy, paper or tiny (pad_mini/config.py)")
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--steps", type=int, default=None,
                    help="gradient updates of a single-phase preset (paper, tiny; default: the preset's)")
    ap.add_argument("--batch-size", type=int, default=None)
    ap.add_argument("--lr", type=float, default=None, help="peak learning rate (default: the preset's)")
    ap.add_argument("--lr-min", type=float, default=None, help="end of the cosine decay (default: the preset's)")
    ap.add_argument("--refine-steps", type=int, default=None,
                    help="T in training (Alg. 1); planning uses the same T, as in the paper")
    ap.add_argument("--no-projector", action="store_true", help="the projector ablation (Table 4)")
    ap.add_argument("--seed", type=int, default=0, help="initialisation and window draws")
    ap.add_argument("--resume", action="store_true", help="continue the run stored in --out")
    ap.add_argument("--overwrite", action="store_true", help="replace the run stored in --out (and its log)")
    ap.add_argument("--ema-decay", type=float, default=None,
                    help="average the weights that plan with this decay (default: the preset's; 0: none)")
    ap.add_argument("--curve", type=int, nargs="?", const=-1, default=None, metavar="EVERY",
                    help="keep the weights every EVERY updates (default: a ninth of the run) and read "
                         "each on the curve set after training (pad_mini.curve)")
    ap.add_argument("--stop-at", type=int, default=None, help="stop (with a checkpoint) at this step")
    ap.add_argument("--threads", type=int, default=None,
                    help="torch CPU threads (default: 2 where two cores are free, else 1)")
    ap.add_argument("--device", default=None,
                    help="cpu, cuda or cuda:N (default: CUDA when present); under torchrun cuda is each "
                         "process's GPU, cuda:LOCAL_RANK")
    ap.add_argument("--precision", default=None, choices=PRECISIONS,
                    help="default: the preset's (float32; lecture-play: auto). tf32: CUDA's TF32 matmuls; bfloat16: "
                         "autocast (CUDA, or a CPU with native bfloat16); auto: bfloat16 where native, else float32")
    args = ap.parse_args(argv)
    world = dist_mod.World()
    try:
        world = dist_mod.from_env()
        cfg = preset(args.preset)
        phase = {k: v for k, v in dict(steps=args.steps, lr=args.lr, lr_min=args.lr_min).items() if v is not None}
        if phase and len(cfg.train.phases) > 1:
            raise ValueError(f"preset {cfg.name!r} trains in {len(cfg.train.phases)} phases of its own "
                             f"({cfg.train.steps} updates): --steps, --lr and --lr-min set single-phase runs; "
                             "stop it early with --stop-at N")
        if args.lr is not None and args.lr_min is None:
            phase["lr_min"] = min(cfg.train.phases[0].lr_min, args.lr)
        over = {k: v for k, v in dict(batch_size=args.batch_size, refine_steps=args.refine_steps,
                                      ema_decay=args.ema_decay, precision=args.precision).items() if v is not None}
        cfg = replace(cfg, train=replace(one_phase(cfg.train, **phase) if phase else cfg.train, **over))
        if args.refine_steps is not None:  # Sec. 5: the same T at inference
            cfg = replace(cfg, plan=replace(cfg.plan, refine_steps=args.refine_steps))
        if args.no_projector:
            cfg = replace(cfg, model=replace(cfg.model, use_projector=False))
        if args.threads is not None and args.threads < 1:
            raise ValueError(f"--threads must be at least 1, got {args.threads}")
        from .checks import check_out_file, warn_threads

        warn_threads(args.threads)
        check_out_file(args.out)
        if args.resume and args.overwrite:
            raise ValueError("--resume continues the run in --out and --overwrite replaces it: choose one")
        if not 0 <= args.seed < 2**63:
            raise ValueError(f"--seed must be in [0, 2**63), got {args.seed}")
        from .curve import default_every
        every = 0 if args.curve is None else default_every(cfg.train.steps) if args.curve == -1 else args.curve
        if every < 0:
            raise ValueError(f"--curve EVERY must be a positive number of updates, got {args.curve}")
        if cfg.train.batch_size % world.size:
            raise ValueError(f"--batch-size {cfg.train.batch_size} does not split over {world.size} processes: "
                             f"give a multiple of {world.size}")
        device = dist_mod.device_for(world, args.device)
        if device.type == "cuda" and not torch.cuda.is_available():
            raise ValueError(f"--device {args.device}: this torch sees no CUDA device (torch.cuda.is_available() "
                             "is False); train on the CPU with --device cpu")
        precision_context(cfg.train.precision, device)    # an unsupported precision fails before any work
        dist_mod.init(world, device)
        threads = args.threads or max(1, free_cores() // world.size)    # processes share the free cores
        tr = train(cfg, args.dataset, args.out, args.seed, args.resume, device, args.stop_at, threads=threads,
                   overwrite=args.overwrite, snapshot_every=every, world=world, progress=world.main)
        if every and tr.step >= cfg.train.steps and world.main:
            from .curve import read_curve

            read_curve(args.out)
    except Interrupted as e:
        print(f"interrupted: {e}", file=sys.stderr)
        return 130
    except (FileNotFoundError, FileExistsError, ValueError, FloatingPointError) as e:
        print(f"error: {e}" if world.size == 1 else f"error (rank {world.rank}): {e}", file=sys.stderr)
        return 2
    finally:
        dist_mod.close(world)
    if world.main:
        print(f"saved {args.out} at step {tr.step} ({tr.model.num_parameters():,} parameters, "
              f"{tr.wall / 60:.1f} min of training{f' on {world.size} processes' if world.size > 1 else ''})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
