"""The losses of training as inference (Alg. 1) and of the inverse dynamics model (Sec. 4.5).

``pad_loss`` encodes a batch of relabeled windows, corrupts the future latents, refines them T steps
through the energy (second order) and sums the smooth-L1 to the clean latents after each step;
``loss_stats`` is what a log row shows of it. ``idm_loss`` and ``idm_refined_loss`` train g.
``pad_mini.train`` runs them (``Trainer``).
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from .config import Phase
from .model import PaD, InverseDynamics
from .normalize import Normalizer
from .refine import refine
from .relabel import Windows, corrupt


def encode_windows(model: PaD, norm: Normalizer, w: Windows, device):
    """Alg. 1 lines 2-3: z_past = f(s_past), z_clean = sg(f(s_future)); goal normalised."""
    z_past = model.encoder(norm(w.past.to(device)))                    # (B, P_max, D)
    with torch.no_grad():
        z_clean = model.encoder(norm(w.future.to(device)))             # (B, H, D), stop-gradient
    return z_past, z_clean, norm(w.goal.to(device)), w.lam.to(device)


def latent_loss(z, z_clean, first_weight: float = 1.0, goal_weight: float = 1.0, goal_pos=None):
    """Smooth-L1 between a trajectory (B, H, D) and z_clean (Alg. 1 line 12), as a weighted mean over
    positions, so w = 1 everywhere is the paper's plain mean. cpu-preset options: ``first_weight``
    weighs the first future latent (the transition executed) w times each other one; ``goal_weight``
    weighs, in each window, the latent of its hindsight goal (0-based position ``goal_pos`` (B,)).
    Where a window's goal is its first latent, that latent weighs ``first_weight * goal_weight``."""
    if first_weight == 1.0 and goal_weight == 1.0:
        return F.smooth_l1_loss(z, z_clean)
    per = F.smooth_l1_loss(z, z_clean, reduction="none").mean(dim=2)   # (B, H)
    weights = torch.ones_like(per)                                      # (B, H)
    weights[:, 0] *= first_weight
    if goal_weight != 1.0:
        weights[torch.arange(per.shape[0]), goal_pos] *= goal_weight    # the goal's latent, per window
    return (weights * per).sum() / weights.sum()


@dataclass
class PadLoss:
    """Alg. 1 on one batch: the loss, its part after each refinement step, and the latents it used."""

    loss: torch.Tensor      # () sum over the T steps (Alg. 1 line 12), with the graph to theta
    per_step: list          # T tensors (): the smooth-L1 of z^1 ... z^T against z_clean
    z0: torch.Tensor        # (B, H, D) the corrupted start (Alg. 1 line 6)
    z_final: torch.Tensor   # (B, H, D) z^T
    z_past: torch.Tensor    # (B, P_max, D) f(s_past), with its graph
    z_clean: torch.Tensor   # (B, H, D) sg(f(s_future))
    goal: torch.Tensor      # (B, S) normalised
    lam: torch.Tensor       # (B,)


def pad_loss(model: PaD, norm: Normalizer, w: Windows, gen: torch.Generator, steps: int,
             phase: Phase | None = None) -> PadLoss:
    """Alg. 1: encode, corrupt, refine T steps (second order), sum of smooth-L1 to z_clean.

    ``phase``: the loss weights in force (``Phase.first_weight``, ``.goal_weight``; None: 1 and 1,
    the paper's plain mean); the goal's latent is the one the sampler drew (``Windows.G``)."""
    device = next(model.parameters()).device
    z_past, z_clean, goal, lam = encode_windows(model, norm, w, device)  # Alg. 1 lines 2-3
    z0, _ = corrupt(z_clean, gen)                                       # Alg. 1 lines 4-6
    ref = refine(model, z0, z_past, goal, lam, steps, create_graph=True)  # Alg. 1 lines 8-14
    fw, gw = (1.0, 1.0) if phase is None else (phase.first_weight, phase.goal_weight)
    goal_pos = (w.G - 1).to(z0.device)                                  # (B,) 0-based position of G
    per_step = [latent_loss(z, z_clean, fw, gw, goal_pos) for z in ref.latents[1:]]  # Alg. 1 line 12
    return PadLoss(torch.stack(per_step).sum(), per_step, z0, ref.latents[-1], z_past, z_clean, goal, lam)


@torch.no_grad()
def loss_stats(model: PaD, out: PadLoss) -> dict:
    """What a log row shows of one ``pad_loss``: each step's loss, the energy gap E(z^T) - E(z_clean)
    (its sign is unconstrained) and the loss of returning z^0 unchanged (no refinement)."""
    stats = {f"loss_step{t + 1}": l.item() for t, l in enumerate(out.per_step)}
    z_past = out.z_past.detach()
    e_ref = model.energy(out.z_final.detach(), z_past, out.goal, out.lam)   # (B,)
    e_clean = model.energy(out.z_clean, z_past, out.goal, out.lam)          # (B,)
    stats["energy_gap"] = (e_ref - e_clean).mean().item()
    stats["loss_identity"] = F.smooth_l1_loss(out.z0, out.z_clean).item()
    return stats


def idm_loss(idm: InverseDynamics, z_past, z_clean, actions):
    """Sec. 4.5: MSE of g(z_t, z_{t+1}) against the s recorded actions, on detached latents (in
    float32: a bfloat16-autocast training forward hands them over in bfloat16)."""
    z = torch.cat([z_past[:, -1:], z_clean], dim=1).detach().float()    # (B, H+1, D): current, future
    return F.mse_loss(idm(z[:, :-1], z[:, 1:]), actions)                # (B, H, s, A)


def idm_refined_loss(model: PaD, idm: InverseDynamics, z_past, goal, lam, actions, steps: int,
                     gen: torch.Generator):
    """g on what it decodes in closed loop: (f(s_t), the first latent of a plan refined from noise).

    The plan is Alg. 2's (z^0 ~ N(0, I), T refinement steps, no second order) with the window's
    hindsight goal and lambda; the target is the s recorded actions after s_t. A cpu-preset option
    (``TrainConfig.idm_latents = 'refined'``); the paper trains g on encoded latents only (Sec. 4.5).
    """
    B, H, D = z_past.shape[0], model.cfg.horizon, model.cfg.latent_dim
    z0 = torch.randn(B, H, D, generator=gen, device=gen.device).to(z_past)       # (B, H, D) Alg. 2, line 2
    z_plan = refine(model, z0, z_past, goal, lam, steps, create_graph=False).latents[-1]  # (B, H, D)
    return F.mse_loss(idm(z_past[:, -1].detach(), z_plan[:, 0].detach()), actions[:, 0])  # (B, s, A)
