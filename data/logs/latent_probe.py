"""Does the encoder collapse on noisy data? Linear probes (ridge, on 20K states; R^2 on 10K others)
from f(s) to parts of the state, and the latents' effective rank, per checkpoint, all on the noisy
validation split's first 40K states.
Usage: .venv/bin/python data/logs/latent_probe.py RUN...   e.g. noisy-8k noisy-40k-lowlr2 play-40k-idmref"""
import sys

import torch

from pad_mini import data as data_mod
from pad_mini.checkpoint import load_models
from pad_mini.layout import OBS_LAYOUT

torch.set_num_threads(1)
obs = torch.as_tensor(data_mod.load("data/datasets/cube-single-noisy-v0-val.npz")["observations"][:40000],
                      dtype=torch.float32)                                         # (N, S)
idx = torch.randperm(len(obs), generator=torch.Generator().manual_seed(0))
tr, te = idx[:20000], idx[20000:30000]
for run in sys.argv[1:]:
    _, model, _, norm, _ = load_models(f"data/checkpoints/pad_cpu_cube-single-{run}.pt", "cpu")
    with torch.no_grad():
        z = model.encoder(norm(obs))                                               # (N, D)
    X = torch.cat([z, torch.ones(len(z), 1)], 1)
    sv = torch.linalg.svdvals(z - z.mean(0))
    p = sv ** 2 / (sv ** 2).sum()
    row = [f"{run:22s} effective rank {torch.exp(-(p * torch.log(p + 1e-12)).sum()).item():5.1f}"]
    for part in ("effector_xyz", "cube_xyz", "gripper_opening", "joint_vel"):
        Y = obs[:, OBS_LAYOUT[part]]
        W = torch.linalg.solve(X[tr].T @ X[tr] + 1e-3 * torch.eye(X.shape[1]), X[tr].T @ Y[tr])
        r = Y[te] - X[te] @ W
        r2 = 1 - (r ** 2).sum(0) / ((Y[te] - Y[te].mean(0)) ** 2).sum(0)
        row.append(f"{part} R2 {r2.mean().item():.3f}")
    print("  ".join(row), flush=True)
