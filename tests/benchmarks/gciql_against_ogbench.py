"""GCIQL here against OGBench's own JAX agent: the same split, steps, batch and seed; their losses side by side.

OGBench's ``impls/main.py`` runs unchanged from a checkout of its repository, in a Python that has a CPU
``jax``, ``flax``, ``distrax``, ``ml_collections`` and ``wandb``; wandb is switched off by replacing its
``setup_wandb`` with ``wandb.init(mode="disabled")`` before ``main`` is imported (the file is not edited), and the split is handed to it as its
dataset directory (HOME points at a temporary folder holding links to the split). This package's GCIQL
(``pad_mini.gciql``) trains on the same file for the same steps. Each logged value is one batch's, so
both logs are averaged over blocks of ``--block`` updates before they are compared.

    python tests/benchmarks/gciql_against_ogbench.py --dataset data/datasets/400ep/cube-single-play-v0.npz \
        --impls ../ogbench/impls --jax-python ../jaxenv/bin/python --steps 3000 --block 500 --log-every 100 \
        --spread-seed 1 --out gciql-vs-ogbench.json
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

# OGBench's train.csv column -> this package's log key
KEYS = {"training/value/value_loss": "value_loss", "training/value/v_mean": "v_mean",
        "training/critic/critic_loss": "critic_loss", "training/critic/q_mean": "q_mean",
        "training/actor/actor_loss": "actor_loss", "training/actor/bc_loss": "actor_bc_loss",
        "training/actor/mse": "actor_mse"}

RUN_OGBENCH = """
import sys
sys.argv = ['main.py'] + {argv!r}
import wandb
import utils.log_utils as L
L.setup_wandb = lambda project='project', group=None, name=None, **kw: wandb.init(  # no wandb; the file is unchanged
    mode='disabled', project=project, group=group, name=name)
import main
from absl import app
app.run(main.main)
"""


def block_means(rows: list[dict], block: int, steps: int) -> dict:
    """{block end: {key: mean over the rows in (end - block, end]}}."""
    out = {}
    for end in range(block, steps + 1, block):
        sel = [r for r in rows if end - block < r["step"] <= end]
        out[end] = {k: float(np.mean([r[k] for r in sel])) for k in KEYS.values() if sel and k in sel[0]}
    return out


def run_ogbench(args, env_name: str, work: Path) -> tuple[list[dict], float]:
    data = work / "home" / ".ogbench" / "data"
    data.mkdir(parents=True)
    for suffix in ("", "-val"):
        src = args.dataset.with_name(args.dataset.stem + suffix + ".npz").resolve()
        if not src.exists():
            raise FileNotFoundError(f"{src} is missing: OGBench's loader needs the split and its -val file")
        (data / f"{env_name}{suffix}.npz").symlink_to(src)
    alpha = 1.0 if "play" in env_name else 0.03                       # impls/hyperparameters.sh, cube-single
    argv = [f"--env_name={env_name}", "--agent=agents/gciql.py", f"--agent.alpha={alpha}",
            f"--agent.batch_size={args.batch_size}", f"--seed={args.seed}", f"--train_steps={args.steps}",
            f"--log_interval={args.log_every}", f"--eval_interval={args.steps + 1}", "--eval_episodes=1",
            "--eval_tasks=1", "--video_episodes=0", f"--save_interval={args.steps + 1}",
            f"--save_dir={work / 'exp'}"]
    env = dict(os.environ, HOME=str(work / "home"), WANDB_MODE="disabled", JAX_PLATFORMS="cpu")
    t0 = time.time()
    subprocess.run([str(args.jax_python), "-c", RUN_OGBENCH.format(argv=argv)], cwd=args.impls, env=env, check=True)
    wall = time.time() - t0
    (csv_path,) = (work / "exp").rglob("train.csv")
    rows = []
    with csv_path.open() as f:
        for r in csv.DictReader(f):
            rows.append(dict(step=int(r["step"]), **{ours: float(r[theirs]) for theirs, ours in KEYS.items()}))
    return rows, wall


def run_ours(args, work: Path, seed: int) -> tuple[list[dict], float]:
    from pad_mini.gciql import GCIQLConfig, default_alpha, train_gciql

    cfg = GCIQLConfig(steps=args.steps, batch_size=args.batch_size, log_every=args.log_every,
                      alpha=default_alpha(args.dataset))
    out = work / f"ours-seed{seed}" / "gciql.pt"
    t0 = time.time()
    train_gciql(cfg, args.dataset, out, seed=seed, threads=args.threads)
    wall = time.time() - t0
    rows = [json.loads(line) for line in out.with_suffix(".log.jsonl").read_text().splitlines() if line.strip()]
    return [r for r in rows if "value_loss" in r], wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dataset", type=Path, required=True, help="a split made by pad_mini.data (its -val beside it)")
    ap.add_argument("--impls", type=Path, required=True, help="OGBench's impls/ folder, unchanged")
    ap.add_argument("--jax-python", type=Path, required=True, help="a Python with jax (CPU), flax, distrax, wandb")
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--batch-size", type=int, default=1024)
    ap.add_argument("--log-every", type=int, default=100)
    ap.add_argument("--block", type=int, default=500, help="updates each compared mean covers")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--spread-seed", type=int, default=None,
                    help="also train this package's GCIQL with this seed: the spread between seeds to judge a gap by")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    problems = [f"{p} does not exist" for p in (args.dataset, args.impls / "main.py", args.jax_python) if not p.exists()]
    if args.out.exists():
        problems.append(f"{args.out} exists: choose another --out")
    if args.steps < args.block or args.steps % args.block or args.block % args.log_every:
        problems.append("--steps must be a multiple of --block, and --block of --log-every")
    if problems:
        print(f"error: {'; '.join(problems)}", file=sys.stderr)
        return 2
    env_name = args.dataset.stem                                       # cube-single-play-v0
    with tempfile.TemporaryDirectory() as tmp:
        theirs, wall_theirs = run_ogbench(args, env_name, Path(tmp))
        ours, wall_ours = run_ours(args, Path(tmp), args.seed)
        other = None if args.spread_seed is None else run_ours(args, Path(tmp), args.spread_seed)[0]
    a, b = block_means(theirs, args.block, args.steps), block_means(ours, args.block, args.steps)
    result = dict(dataset=str(args.dataset), steps=args.steps, batch_size=args.batch_size, seed=args.seed,
                  block=args.block, ogbench=a, pad_mini=b, wall_s=dict(ogbench=wall_theirs, pad_mini=wall_ours))
    if other is not None:
        result[f"pad_mini_seed{args.spread_seed}"] = block_means(other, args.block, args.steps)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"| updates | " + " | ".join(f"{k} (OGBench / here)" for k in KEYS.values()) + " |")
    print("|---" * (len(KEYS) + 1) + "|")
    for end in a:
        print(f"| {end - args.block + 1}-{end} | "
              + " | ".join(f"{a[end].get(k, float('nan')):.4g} / {b[end].get(k, float('nan')):.4g}" for k in KEYS.values())
              + " |")
    if other is not None:
        c = result[f"pad_mini_seed{args.spread_seed}"]
        print(f"this package, seed {args.spread_seed}: " + "; ".join(
            f"{end - args.block + 1}-{end} " + ", ".join(f"{k} {c[end].get(k, float('nan')):.4g}" for k in KEYS.values())
            for end in c))
    print(f"wall time: OGBench {wall_theirs / 60:.1f} min, here {wall_ours / 60:.1f} min (same machine, one after the other)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
