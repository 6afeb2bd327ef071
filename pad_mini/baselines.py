"""The paper's Table 1 baselines, trained on the same datasets and read by the same evaluator:
GCBC (``pad_mini.gcbc``) and GCIQL (``pad_mini.gciql``).

    python -m pad_mini.baselines --dataset data/datasets/cube-single-play-v0.npz --out data/checkpoints/gcbc_play.pt
    python -m pad_mini.baselines --method gcbc --goals ogbench --dataset ... --out ...
    python -m pad_mini.baselines --method gciql --dataset data/datasets/cube-single-play-v0.npz \\
        --out data/checkpoints/gciql_play.pt [--steps N] [--seed S] [--alpha A] [--snapshot-every N] [--resume]
    python -m pad_mini.evaluate --checkpoint data/checkpoints/gciql_play.pt --out data/results/gciql-play-evalseed0.json

A run logs to ``OUT.log.jsonl``, checkpoints ``OUT`` every few minutes and at the end, keeps
weights-only snapshots in ``OUT.snapshots/step{N:07d}.pt`` with ``--snapshot-every N``, and stops
cleanly on Ctrl-C or SIGTERM (checkpoint first, then a line saying how to resume). Bad input is
refused with one line and exit status 2, before anything is written.
"""
from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from .cores import stop_workers_on_sigterm
from .gcbc import FORMAT, GCBCConfig, GCBCRun, is_gcbc, load_gcbc_agent, train_gcbc   # noqa: F401 (re-exported)
from .gciql import FORMAT as GCIQL_FORMAT, GCIQLConfig, GCIQLRun, default_alpha, load_gciql_agent
from .runner import fit

FORMATS = {FORMAT: "gcbc", GCIQL_FORMAT: "gciql"}   # checkpoint format -> method


def load_baseline_agent(path, method: str):
    """The evaluator's agent for a baseline checkpoint of ``method`` (``FORMATS[ckpt['format']]``)."""
    return {"gcbc": load_gcbc_agent, "gciql": load_gciql_agent}[method](path)


def check_out(out: Path, resume: bool) -> None:
    """``out`` may be written: new unless resuming, and its folder a folder (or creatable as one)."""
    if out.exists() and not resume:
        raise FileExistsError(f"{out} exists: pass --resume to continue it, or choose a new --out")
    if resume and not out.exists():
        raise FileNotFoundError(f"{out} not found: there is nothing to resume (drop --resume to start it)")
    from .checks import check_out_file

    check_out_file(out)


def config_from_args(args):
    """The method's config from the command line (its checks raise ValueError)."""
    over = {k: v for k, v in dict(steps=args.steps, batch_size=args.batch_size, lr=args.lr).items() if v is not None}
    if args.method == "gcbc":
        if args.alpha is not None:
            raise ValueError("--alpha is GCIQL's BC weight: GCBC has none (use --method gciql)")
        return GCBCRun, GCBCConfig(**over, **({} if args.goals is None else {"goals": args.goals}))
    if args.goals is not None:
        raise ValueError("--goals chooses GCBC's goals: GCIQL draws OGBench's (use --method gcbc)")
    alpha = default_alpha(args.dataset) if args.alpha is None else args.alpha
    return GCIQLRun, GCIQLConfig(**over, alpha=alpha)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pad_mini.baselines", description="Train a Table 1 baseline.")
    ap.add_argument("--method", choices=("gcbc", "gciql"), default="gcbc")
    ap.add_argument("--dataset", required=True, type=Path)
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--steps", type=int, default=None, help="gradient updates (default: GCBC 30,000, GCIQL 1M as OGBench)")
    ap.add_argument("--batch-size", type=int, default=None, help="default: GCBC 256, GCIQL 1024")
    ap.add_argument("--lr", type=float, default=None, help="Adam's learning rate (default 3e-4)")
    ap.add_argument("--seed", type=int, default=0, help="initialisation and batch draws, in [0, 2**63)")
    ap.add_argument("--alpha", type=float, default=None,
                    help="GCIQL's BC weight (default OGBench's: 1.0 on play, 0.03 on noisy)")
    ap.add_argument("--goals", choices=("near", "ogbench"), default=None,
                    help="GCBC's goals: near (PaD's windows, default) or ogbench (anywhere later in the episode)")
    ap.add_argument("--snapshot-every", type=int, default=None, help="keep weights every N updates in OUT.snapshots/")
    ap.add_argument("--minutes", type=float, default=None,
                    help="stop after this much training time (with a last snapshot): equal wall time with another run")
    ap.add_argument("--resume", action="store_true", help="continue the run stored in --out")
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    args = ap.parse_args(argv)
    stop_workers_on_sigterm()
    try:
        run_cls, cfg = config_from_args(args)
        if not 0 <= args.seed < 2**63:
            raise ValueError(f"--seed must lie in [0, 2**63), got {args.seed}")
        if args.snapshot_every is not None and args.snapshot_every < 1:
            raise ValueError(f"--snapshot-every must be a positive integer, got {args.snapshot_every}")
        if args.minutes is not None and not args.minutes > 0:
            raise ValueError(f"--minutes must be positive, got {args.minutes}")
        if args.threads < 1:
            raise ValueError(f"--threads must be at least 1, got {args.threads}")
        from .checks import warn_threads

        warn_threads(args.threads)
        check_out(args.out, args.resume)
        run = fit(run_cls, cfg, args.dataset, args.out, args.seed, resume=args.resume,
                  snapshot_every=args.snapshot_every or 0, threads=args.threads,
                  minutes=args.minutes)
    except (FileNotFoundError, FileExistsError, ValueError, TypeError, FloatingPointError) as e:
        print(f"error: {' '.join(str(e).split())}", file=sys.stderr)   # one line, whatever the message
        return 2
    if run.interrupted is not None:
        again = ["python", "-m", "pad_mini.baselines", *(argv if argv is not None else sys.argv[1:])]
        again += [] if args.resume else ["--resume"]
        print(f"stopped at update {run.step} of {cfg.steps}: checkpoint {args.out} written; resume with "
              f"`{shlex.join(again)}`", file=sys.stderr)
        return 128 + run.interrupted
    print(f"saved {args.out}: {run.num_parameters():,} parameters, {run.step} updates, "
          f"{run.wall / 60:.1f} min of training")
    return 0


if __name__ == "__main__":
    sys.exit(main())
