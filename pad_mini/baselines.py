"""GCBC, the paper's Table 1 baseline: goal-conditioned behaviour cloning with hindsight goals.

An MLP policy a_t = pi(s_t, s_g) regressed onto the recorded action (a Gaussian of fixed std, as
OGBench's GCBC), with the goals of PaD's own relabeling (Sec. 4.3: the state G latents ahead in the
same episode) on the same datasets. It plans nothing, which is what it teaches: one forward pass
per step. OGBench trains it with MLPs (512, 512, 512), Adam 3e-4, batch 1024 for 1M updates; the
budget here is in the checkpoint and the result file.

    python -m pad_mini.baselines --dataset data/datasets/cube-single-play-v0.npz --out data/checkpoints/gcbc_play.pt
    python -m pad_mini.evaluate --checkpoint data/checkpoints/gcbc_play.pt --workers 2 --out data/results/gcbc-play-evalseed0.json
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from . import data as data_mod
from .checkpoint import save_atomic
from .config import preset
from .cores import stop_workers_on_sigterm
from .model import mlp
from .normalize import Normalizer
from .relabel import WindowSampler

FORMAT = "pad_mini/gcbc-1"


@dataclass
class GCBCConfig:
    """The policy and its training; goals are drawn as the ``windows`` preset's relabeling draws them."""

    hidden: tuple = (512, 512, 512)   # OGBench's baselines' MLPs
    steps: int = 30_000               # gradient updates (OGBench: 1M)
    batch_size: int = 256             # OGBench: 1024
    lr: float = 3e-4                  # Adam, as OGBench
    obs_std_floor: float = 0.05       # as PaD's normalisation
    windows: str = "cpu-play"         # whose stride, H and goal range draw the hindsight goals
    log_every: int = 500

    def __post_init__(self):
        if self.steps < 1 or self.batch_size < 1 or not self.lr > 0:
            raise ValueError(f"steps, batch_size and lr must be positive, got {self.steps}, {self.batch_size}, {self.lr}")


class GCBCPolicy(torch.nn.Module):
    """pi(s_t, s_g) -> a_t: an MLP of the normalised state and the normalised 28-d goal."""

    def __init__(self, cfg: GCBCConfig, obs_dim: int = 28, action_dim: int = 5):
        super().__init__()
        self.net = mlp([2 * obs_dim, *cfg.hidden, action_dim])

    def forward(self, s: torch.Tensor, g: torch.Tensor) -> torch.Tensor:  # (B, S), (B, S) -> (B, A)
        return self.net(torch.cat([s, g], dim=-1))


def train_gcbc(cfg: GCBCConfig, dataset, out, seed: int = 0, progress: bool = True) -> dict:
    """Behaviour cloning on (s_t, hindsight goal, a_t) from PaD's window sampler; writes ``out``."""
    from tqdm.auto import tqdm

    out = Path(out)
    if out.exists():
        raise FileExistsError(f"{out} exists: choose a new --out")
    torch.set_num_threads(1)
    ds = data_mod.load(dataset)
    norm = Normalizer.fit(ds["observations"], cfg.obs_std_floor)
    windows = preset(cfg.windows).model
    sampler = WindowSampler(ds["observations"], ds["actions"], data_mod.episode_bounds(ds), windows)
    torch.manual_seed(seed)
    gen = torch.Generator().manual_seed(seed)
    policy = GCBCPolicy(cfg)
    opt = torch.optim.Adam(policy.parameters(), lr=cfg.lr)
    log, t0 = [], time.time()
    for step in tqdm(range(1, cfg.steps + 1), desc="train GCBC", disable=not progress):
        w = sampler.sample(cfg.batch_size, gen)
        s, g, a = norm(w.past[:, -1]), norm(w.goal), w.actions[:, 0, 0]   # (B, S), (B, S), (B, A): a_t
        loss = F.mse_loss(policy(s, g), a)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if step % cfg.log_every == 0 or step == cfg.steps:
            log.append({"step": step, "loss": loss.item(), "wall_time_s": round(time.time() - t0, 2)})
    ck = {"format": FORMAT, "config": asdict(cfg), "policy": policy.state_dict(), "normalizer": norm.state_dict(),
          "step": cfg.steps, "wall_time_s": time.time() - t0, "seed": seed, "dataset": str(dataset),
          "dataset_fingerprint": data_mod.fingerprint(ds),
          "num_parameters": sum(p.numel() for p in policy.parameters())}
    save_atomic(ck, out)
    out.with_suffix(".log.jsonl").write_text("".join(json.dumps(r) + "\n" for r in log))
    return ck


class GCBCAgent:
    """The evaluator's agent interface (``reset(goals)``, ``act(obs, active)``) for a GCBC policy."""

    def __init__(self, policy: GCBCPolicy, norm: Normalizer):
        self.policy, self.norm = policy.eval(), norm
        self.plan_calls, self.plan_time_s, self.last_plan = 0, 0.0, None
        self.goals = torch.zeros(0, 28)

    def reset(self, goals: np.ndarray) -> None:
        self.goals = self.norm(torch.as_tensor(np.asarray(goals), dtype=torch.float32))   # (E, S)

    def act(self, obs: np.ndarray, active=None) -> np.ndarray:
        t0 = time.perf_counter()
        with torch.no_grad():
            a = self.policy(self.norm(torch.as_tensor(np.asarray(obs), dtype=torch.float32)), self.goals)
        self.plan_calls += 1
        self.plan_time_s += time.perf_counter() - t0
        a = a.clamp(-1.0, 1.0).numpy()                                                    # (E, A)
        if active is not None:
            a[~np.asarray(active, bool)] = 0.0
        return a


def is_gcbc(ckpt: dict) -> bool:
    return isinstance(ckpt, dict) and ckpt.get("format") == FORMAT


def load_gcbc_agent(path) -> GCBCAgent:
    ck = torch.load(path, map_location="cpu", weights_only=False)
    if not is_gcbc(ck):
        raise ValueError(f"{path} is not a GCBC checkpoint (format {FORMAT!r})")
    cfg = replace(GCBCConfig(), **{k: tuple(v) if isinstance(v, list) else v for k, v in ck["config"].items()})
    policy = GCBCPolicy(cfg)
    policy.load_state_dict(ck["policy"])
    return GCBCAgent(policy, Normalizer.from_state_dict(ck["normalizer"]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pad_mini.baselines", description="Train GCBC (Table 1's baseline).")
    ap.add_argument("--dataset", required=True, type=Path)
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--steps", type=int, default=GCBCConfig.steps)
    ap.add_argument("--batch-size", type=int, default=GCBCConfig.batch_size)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    stop_workers_on_sigterm()
    try:
        ck = train_gcbc(GCBCConfig(steps=args.steps, batch_size=args.batch_size), args.dataset, args.out, args.seed)
    except (FileNotFoundError, FileExistsError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"saved {args.out}: {ck['num_parameters']:,} parameters, {ck['step']} updates, "
          f"{ck['wall_time_s'] / 60:.1f} min")
    return 0


if __name__ == "__main__":
    sys.exit(main())
