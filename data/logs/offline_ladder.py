"""Offline rungs of the ladder (pad_mini.curve.offline_metrics) on the validation split, for every
cycle of the play and noisy lines: plan error from noise (as a ratio to copying the current
latent, since each checkpoint has its own latent space), energy ranking of true against mismatched
futures, and the first-action error of the decoded plan (action units: comparable across runs).
Usage: .venv/bin/python data/logs/offline_ladder.py [KIND-RUN...]  -> data/results/offline_ladder.json
(default: every run below; named runs, and cross:RUN for a run on the other dataset's split,
are measured and merged into the existing file)"""
import json
import sys
from pathlib import Path

import torch

from pad_mini import data as data_mod
from pad_mini.curve import offline_metrics

torch.set_num_threads(1)
CK = Path("data/checkpoints")
RUNS = {"play": ["8k", "16k", "24k", "32k", "40k"], "noisy": ["8k", "16k", "24k", "32k", "40k", "32k-lowlr", "40k-lowlr", "40k-lowlr2", "32k-lowlr-seed1", "24k-s21", "16k-wide", "24k-wide"]}
OUT = Path("data/results/offline_ladder.json")
only = set(sys.argv[1:])
out = json.loads(OUT.read_text()) if only and OUT.exists() else {}


def measure(key: str, run: str, split: str) -> None:
    m = offline_metrics(CK / f"pad_cpu_cube-single-{run}.pt",
                        data_mod.load(f"data/datasets/cube-single-{split}-v0-val.npz"), n=2048, seed=0)
    m["plan_over_copy"] = m["plan_error"] / m["copy_error"]
    out[key] = m
    print(f"{key}: plan/copy {m['plan_over_copy']:.3f}  rank {m['rank_true_below_mismatched']:.3f}  "
          f"first action (plan) {m['first_action_error_plan']:.4f}  (clean) {m['first_action_error_clean']:.4f}", flush=True)


for kind, runs in RUNS.items():
    for r in runs:
        if (CK / f"pad_cpu_cube-single-{kind}-{r}.pt").exists() and (not only or f"{kind}-{r}" in only):
            measure(f"{kind}-{r}", f"{kind}-{r}", kind)
# the other dataset's validation split: is a model's weakness its data or itself?
CROSS = {"noisy-8k": "play", "noisy-24k": "play", "noisy-40k": "play", "play-40k": "noisy"}
for run, other in CROSS.items():
    if not only or f"cross:{run}" in only:
        measure(f"{run} on {other} val", run, other)
OUT.write_text(json.dumps(out, indent=1))
