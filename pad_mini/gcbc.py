"""GCBC, the paper's Table 1 baseline: goal-conditioned behaviour cloning with hindsight goals.

An MLP policy a_t = pi(s_t, s_g) regressed onto the recorded action (the mean of a Gaussian of
fixed std, as OGBench's ``impls/agents/gcbc.py``). Two ways to draw the goal s_g (``goals``):

- ``near`` (the default, and what ``data/results/gcbc-*`` hold): PaD's own relabeling (Sec. 4.3),
  the state G latents ahead in the same episode (16-96 env steps with the cpu presets' windows);
- ``ogbench``: OGBench's GCBC, ``GCDataset`` with ``actor_p_trajgoal=1``, ``actor_geom_sample=False``:
  a state drawn uniformly from anywhere later in the episode (``pad_mini.gcdataset``).

It plans nothing, which is what it teaches: one forward pass per step. OGBench trains it with MLPs
(512, 512, 512), Adam 3e-4, batch 1024 for 1M updates; the budget here is in the checkpoint and the
result file. Departures from OGBench's GCBC: states and goals are normalised (PaD's normaliser;
OGBench normalises nothing), the loss is the MSE (OGBench: -log N(a; mu, I), 0.5 x the summed
squared error plus a constant: the same minimiser), the default batch is 256.

    python -m pad_mini.baselines --dataset data/datasets/cube-single-play-v0.npz --out data/checkpoints/gcbc_play.pt
    python -m pad_mini.evaluate --checkpoint data/checkpoints/gcbc_play.pt --workers 2 --out data/results/gcbc-play-evalseed0.json
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
import torch
import torch.nn.functional as F

from .config import preset
from .gcdataset import GoalMix, GoalSampler, check_finite
from .model import mlp
from .normalize import Normalizer
from .relabel import WindowSampler
from .runner import BaselineRun, fit

FORMAT = "pad_mini/gcbc-1"
GOALS = ("near", "ogbench")
OGBENCH_ACTOR_GOALS = GoalMix(0.0, 1.0, 0.0, geom=False)   # gcbc.py get_config: actor_p_trajgoal=1, no geometric
OGBENCH_VALUE_GOALS = GoalMix(0.0, 1.0, 0.0, geom=False)   # unused by GCBC; drawn to keep OGBench's stream


@dataclass
class GCBCConfig:
    """The policy and its training; ``goals`` picks how the hindsight goals are drawn."""

    hidden: tuple = (512, 512, 512)   # OGBench's baselines' MLPs
    steps: int = 30_000               # gradient updates (OGBench: 1M)
    batch_size: int = 256             # OGBench: 1024
    lr: float = 3e-4                  # Adam, as OGBench
    obs_std_floor: float = 0.05       # as PaD's normalisation
    windows: str = "cpu-play"         # goals='near': whose stride, H and goal range draw the hindsight goals
    goals: str = "near"               # 'near' (PaD's windows) or 'ogbench' (anywhere later in the episode)
    discount: float = 0.99            # goals='ogbench': GCDataset's geometric offset (unused by GCBC's actor goals)
    log_every: int = 500
    checkpoint_minutes: float = 5.0   # a resumable checkpoint at least this often

    def __post_init__(self):
        if self.steps < 1 or self.batch_size < 1 or not self.lr > 0 or self.log_every < 1:
            raise ValueError(f"steps, batch_size, lr and log_every must be positive, got {self.steps}, "
                             f"{self.batch_size}, {self.lr}, {self.log_every}")
        if self.goals not in GOALS:
            raise ValueError(f"goals must be one of {', '.join(GOALS)}, got {self.goals!r}")


class GCBCPolicy(torch.nn.Module):
    """pi(s_t, s_g) -> a_t: an MLP of the normalised state and the normalised 28-d goal."""

    def __init__(self, cfg: GCBCConfig, obs_dim: int = 28, action_dim: int = 5):
        super().__init__()
        self.net = mlp([2 * obs_dim, *cfg.hidden, action_dim])

    def forward(self, s: torch.Tensor, g: torch.Tensor) -> torch.Tensor:  # (B, S), (B, S) -> (B, A)
        return self.net(torch.cat([s, g], dim=-1))


class GCBCRun(BaselineRun):
    FORMAT, NAME = FORMAT, "GCBC"

    def __init__(self, cfg: GCBCConfig, dataset_path, out, seed: int = 0, snapshot_every: int = 0):
        super().__init__(cfg, dataset_path, out, seed, snapshot_every)
        ds = self.ds
        self.norm = Normalizer.fit(ds["observations"], cfg.obs_std_floor)
        if cfg.goals == "near":
            from .data import episode_bounds

            self.sampler = WindowSampler(ds["observations"], ds["actions"], episode_bounds(ds), preset(cfg.windows).model)
        else:
            self.sampler = GoalSampler(ds, cfg.discount, seed)
        torch.manual_seed(seed)
        self.gen = torch.Generator().manual_seed(seed)
        self.policy = GCBCPolicy(cfg)
        self.opt = torch.optim.Adam(self.policy.parameters(), lr=self.cfg.lr)

    def batch(self):
        """(s_t, s_g, a_t), un-normalised: (B, S), (B, S), (B, A)."""
        if self.cfg.goals == "near":
            w = self.sampler.sample(self.cfg.batch_size, self.gen)
            return w.past[:, -1], w.goal, w.actions[:, 0, 0]
        b = self.sampler.sample(self.cfg.batch_size, OGBENCH_VALUE_GOALS, OGBENCH_ACTOR_GOALS)
        return tuple(torch.as_tensor(b[k]) for k in ("observations", "actor_goals", "actions"))

    def update(self) -> dict:
        s, g, a = self.batch()
        loss = F.mse_loss(self.policy(self.norm(s), self.norm(g)), a)
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        self.opt.step()
        return {"loss": loss.item()}

    def weights(self) -> dict:
        return {"policy": self.policy.state_dict(), "normalizer": self.norm.state_dict()}

    def train_state(self) -> dict:
        rng = self.gen.get_state() if self.cfg.goals == "near" else self.sampler.state()
        return {"optimizer": self.opt.state_dict(), "rng": rng}

    def load_train_state(self, ck: dict) -> None:
        self.policy.load_state_dict(ck["policy"])
        self.opt.load_state_dict(ck["optimizer"])
        self.norm = Normalizer.from_state_dict(ck["normalizer"])
        if self.cfg.goals == "near":
            self.gen.set_state(ck["rng"])
        else:
            self.sampler.set_state(ck["rng"])

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.policy.parameters())


def train_gcbc(cfg: GCBCConfig, dataset, out, seed: int = 0, progress: bool = True, **kw) -> dict:
    """Behaviour cloning on (s_t, hindsight goal, a_t); writes ``out`` and returns what it holds.
    ``kw``: ``resume``, ``snapshot_every``, ``stop_at``, ``threads`` (``pad_mini.runner.fit``)."""
    return fit(GCBCRun, cfg, dataset, out, seed, progress=progress, **kw).state()


class GCBCAgent:
    """The evaluator's agent interface (``reset(goals)``, ``act(obs, active)``) for a GCBC policy."""

    def __init__(self, policy: GCBCPolicy, norm: Normalizer):
        self.policy, self.norm = policy.eval(), norm
        self.plan_calls, self.plan_time_s, self.last_plan = 0, 0.0, None
        self.goals = torch.zeros(0, 28)

    def reset(self, goals: np.ndarray) -> None:
        check_finite("goals", goals)
        self.goals = self.norm(torch.as_tensor(np.asarray(goals), dtype=torch.float32))   # (E, S)

    def act(self, obs: np.ndarray, active=None) -> np.ndarray:
        check_finite("observations", obs)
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
