"""Hindsight goal relabeling with temporal targets (Sec. 4.3) and latent corruption.

A training window at current index t (inside one episode, never across its end):

    past   : states t-(P_max-1)s, ..., t-s, t        (P_max latents; the first P_max-P are
                                                      copies of the earliest of the P real ones)
    future : states t+s, t+2s, ..., t+Hs              (H latents)
    goal   : state t+G*s with G = round(G_lo + lambda (H - G_lo)), lambda ~ U(0, 1), G_lo = P_max

Our reading of the paper's "future index G in [P_max, H]": G counts future
latents from the first planned one (G = 1 is state t+s), so lambda = 1 puts the
goal on the last planned latent and lambda = 0 P_max latents ahead.
``Phase.goal_min`` lowers G_lo in a training phase (a deviation; 1: a goal may lie
one latent ahead). ``goal_lo`` and ``goal_index`` are the one source of G: the
sampler stores it in ``Windows.G``, the loss and the figures read it from there or
from these functions.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from .config import ModelConfig


def arccos_sample(n: int, gen: torch.Generator) -> torch.Tensor:
    """r in [0, 1] with density p(r) = 2/pi (1 - r^2)^(-1/2) (Sec. 4.3).

    Inverse CDF: F(r) = (2/pi) arcsin(r), so r = sin(pi u / 2) with u ~ U(0, 1).
    """
    u = torch.rand(n, generator=gen, device=gen.device)
    return torch.sin(0.5 * math.pi * u)


def past_lengths(n: int, max_past: int, gen: torch.Generator) -> torch.Tensor:
    """P in {1, ..., P_max}: r from the arccos density mapped linearly to [1, P_max]."""
    r = arccos_sample(n, gen)
    return (1 + torch.round(r * (max_past - 1))).long()


def goal_lo(cfg: ModelConfig, goal_min: int | None = None) -> int:
    """G's lower end, latents ahead: ``goal_min`` (a training phase's), else P_max (Sec. 4.3)."""
    return cfg.max_past if goal_min is None else goal_min


def goal_position(lam, lo: int, horizon: int):
    """lambda in [0, 1] mapped linearly to [lo, H] latents ahead, before rounding (Sec. 4.3); a tensor
    or an array. The figures' lambda <-> env-step axes use it unrounded."""
    return lo + lam * (horizon - lo)


def goal_lambda(G, lo: int, horizon: int):
    """The inverse of ``goal_position``: the lambda of a goal G latents ahead (unclipped)."""
    return (G - lo) / (horizon - lo)


def goal_index(lam: torch.Tensor, lo: int, horizon: int) -> torch.Tensor:
    """G = round(lo + lambda (H - lo)) in [lo, H], future latents ahead (G = 1: the first planned latent)."""
    return torch.round(goal_position(lam, lo, horizon)).long()


def mix_noise(z_clean: torch.Tensor, beta: torch.Tensor, eps: torch.Tensor) -> torch.Tensor:
    """sqrt(beta) z_clean + sqrt(1 - beta) eps (Sec. 4.3); ``beta`` broadcasts against (..., H, D)."""
    return beta.sqrt() * z_clean + (1 - beta).sqrt() * eps


def corrupt(z_clean: torch.Tensor, gen: torch.Generator):
    """z0 = sqrt(beta) z_clean + sqrt(1 - beta) eps, beta ~ U(0,1) per sample (Sec. 4.3).

    z_clean (B, H, D) -> (z0 (B, H, D), beta (B,)).
    """
    B = z_clean.shape[0]
    beta = torch.rand(B, generator=gen, device=gen.device).to(z_clean)              # (B,)
    eps = torch.randn(z_clean.shape, generator=gen, device=gen.device).to(z_clean)  # (B, H, D)
    return mix_noise(z_clean, beta[:, None, None], eps), beta


@dataclass
class Windows:
    """A batch of relabeled training windows (raw, un-normalised states)."""

    past: torch.Tensor      # (B, P_max, S)
    future: torch.Tensor    # (B, H, S)
    goal: torch.Tensor      # (B, S)
    lam: torch.Tensor       # (B,)
    G: torch.Tensor         # (B,) the goal's index in latents ahead: goal = future[:, G - 1] (Sec. 4.3)
    actions: torch.Tensor   # (B, H, s, A): actions between consecutive latents (current, future...)
    past_len: torch.Tensor  # (B,) real past latents P
    index: torch.Tensor     # (B,) absolute row of the current state t


class WindowSampler:
    """Draws relabeled windows from episodes given as ``(E, 2)`` row bounds, gathered on ``device``
    where the arrays are kept (OGBench's 1M-row cube-single files take 132 MB there); draw with a
    generator on that device."""

    def __init__(self, observations: np.ndarray, actions: np.ndarray, bounds: np.ndarray, cfg: ModelConfig,
                 device="cpu"):
        self.obs = torch.as_tensor(observations, dtype=torch.float32, device=device)   # (N, S)
        self.act = torch.as_tensor(actions, dtype=torch.float32, device=device)        # (N, A)
        self.cfg = cfg
        s, P, H = cfg.stride, cfg.max_past, cfg.horizon
        need = (P - 1) * s + H * s + 1  # rows one window spans
        lengths = bounds[:, 1] - bounds[:, 0]
        keep = lengths >= need
        if not keep.any():
            raise ValueError(f"no episode is long enough for a window of {need} rows "
                             f"(P_max={P}, H={H}, stride={s}); longest has {lengths.max()} rows")
        self.bounds = torch.as_tensor(bounds[keep], dtype=torch.long, device=device)   # (E, 2)
        n_starts = torch.as_tensor(lengths[keep] - H * s, dtype=torch.float64)
        self.weights = (n_starts / n_starts.sum()).to(device)            # episodes weighted by windows

    def sample(self, batch: int, gen: torch.Generator, goal_min: int | None = None) -> Windows:
        """``goal_min``: G's lower end for this batch (a phase's ``Phase.goal_min``; None: P_max)."""
        cfg = self.cfg
        lo = goal_lo(cfg, goal_min)
        s, P_max, H = cfg.stride, cfg.max_past, cfg.horizon
        ep = torch.multinomial(self.weights, batch, replacement=True, generator=gen)   # (B,)
        a, b = self.bounds[ep, 0], self.bounds[ep, 1]                                  # (B,), (B,)
        P = past_lengths(batch, P_max, gen)                                            # (B,)
        first = a + (P - 1) * s                 # earliest t with P real past states
        last = b - 1 - H * s                    # latest t whose future stays in the episode
        first = torch.minimum(first, last)
        dev = self.obs.device
        t = first + (torch.rand(batch, generator=gen, device=dev) * (last - first + 1).double()).long().clamp_max(last - first)
        k = torch.arange(P_max - 1, -1, -1, device=dev)                                # (P_max,)
        back = torch.minimum(k[None, :], (P - 1)[:, None])                             # edge padding
        past_idx = t[:, None] - back * s                                               # (B, P_max)
        fut_idx = t[:, None] + torch.arange(1, H + 1, device=dev)[None, :] * s         # (B, H)
        lam = torch.rand(batch, generator=gen, device=dev)                             # (B,)
        G = goal_index(lam, lo, H)                                                     # (B,) in [G_lo, H]
        goal_idx = t + G * s                                                           # (B,)
        act_idx = t[:, None, None] + (torch.arange(H, device=dev)[:, None] * s
                                      + torch.arange(s, device=dev)[None, :])[None]      # (B, H, s)
        return Windows(past=self.obs[past_idx], future=self.obs[fut_idx], goal=self.obs[goal_idx],
                       lam=lam, G=G, actions=self.act[act_idx], past_len=P, index=t)
