"""The refinement step of Eq. (1), the ONE function that training and planning share.

    z^{t+1} = p( z^t - eta * grad_z E(z^t | z_past, s_g, lambda) )          # Eq. (1)

Training calls it with ``create_graph=True`` (second order: the loss reaches
theta through grad_z E); planning with ``create_graph=False``. Either way z is
detached between steps (the paper's stop-gradient, Alg. 1 line 13).
"""
from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class Refinement:
    """What ``refine`` returns: the trajectory after every step and the energies seen."""

    latents: list       # T+1 tensors (B, H, D): z^0 (the input) ... z^T
    energies: list      # T tensors (B,): E(z^t) evaluated before step t+1


def refine_step(model, z, z_past, goal, lam, create_graph: bool):
    """One step of Eq. (1). Returns ``(z_next (B, H, D), energy (B,))`` at the input ``z``.

    ``E.sum()`` is differentiated: correct only because samples never interact
    inside ``model.energy`` (no BatchNorm), so each sample gets its own gradient.
    A non-finite gradient raises in planning; in training (``create_graph``) it makes the loss
    non-finite, which the trainer checks on logging steps and before every checkpoint, so the
    step does not wait on the host to read a flag.
    """
    with torch.enable_grad():  # planning works even when the caller is under no_grad
        z = z.detach().requires_grad_(True)                   # stop-gradient between steps (Alg. 1, line 13)
        energy = model.energy(z, z_past, goal, lam)           # (B,)     Alg. 1, line 9
        (grad,) = torch.autograd.grad(energy.sum(), z, create_graph=create_graph)  # (B, H, D)
        if not create_graph and not torch.isfinite(grad).all():
            raise FloatingPointError("non-finite grad_z E in refinement: lower eta or the learning rate")
        z_raw = z - model.eta * grad                          # raw descent step, Alg. 1, line 10
        z_next = model.projector(z_raw)                       # projection p_theta, Alg. 1, line 11
    if not create_graph:
        z_next, energy = z_next.detach(), energy.detach()
    return z_next, energy


def refine(model, z0, z_past, goal, lam, steps: int, create_graph: bool) -> Refinement:
    """T refinement steps from ``z0`` (B, H, D); Alg. 1 lines 8-14 and Alg. 2 lines 4-8."""
    latents, energies = [z0], []
    z = z0
    for _ in range(steps):
        z, e = refine_step(model, z, z_past, goal, lam, create_graph)
        latents.append(z)
        energies.append(e)
    return Refinement(latents, energies)
