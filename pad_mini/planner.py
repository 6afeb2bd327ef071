"""Multi-hypothesis planning by descent (Alg. 2) and action decoding (Sec. 4.4-4.5).

Batched over environments ``E`` and candidates ``B``: one call plans for
every environment at once (``E * B`` trajectories refined together).
"""
from __future__ import annotations

from dataclasses import dataclass

import torch

from .config import PlanConfig
from .model import PaD, InverseDynamics
from .normalize import Normalizer
from .refine import refine
from .relabel import mix_noise


@dataclass
class Plan:
    """What one planning call returns (per environment, for control and for plots)."""

    chosen: torch.Tensor        # (E,) index of the chosen candidate
    z_plan: torch.Tensor        # (E, H, D) the chosen future latents
    actions: torch.Tensor       # (E, N*s, A) decoded actions of its first N transitions, clipped
    lam: torch.Tensor           # (E, B) every candidate's lambda
    energy: torch.Tensor        # (E, B) every candidate's final energy (Alg. 2, line 9)
    top_k: torch.Tensor         # (E, K) indices of the K lowest energies
    latents: list               # T+1 tensors (E, B, H, D): before and after every refinement step
    z_past: torch.Tensor        # (E, P_max, D) the encoded past window

    def for_env(self, i: int) -> "Plan":
        return Plan(self.chosen[i:i + 1], self.z_plan[i:i + 1], self.actions[i:i + 1], self.lam[i:i + 1],
                    self.energy[i:i + 1], self.top_k[i:i + 1], [z[i:i + 1] for z in self.latents],
                    self.z_past[i:i + 1])


def pad_past(past: torch.Tensor, max_past: int) -> torch.Tensor:
    """Left-pad a past window (E, P, ...) to P_max by repeating its earliest entry, as in training."""
    P = past.shape[1]
    if P >= max_past:
        return past[:, -max_past:]
    return torch.cat([past[:, :1].expand(-1, max_past - P, *past.shape[2:]), past], dim=1)


class Planner:
    """Alg. 2 with the trained f, E, p and the inverse dynamics g."""

    def __init__(self, model: PaD, idm: InverseDynamics, norm: Normalizer, plan_cfg: PlanConfig,
                 generator: torch.Generator | None = None):
        self.model, self.idm, self.norm, self.cfg = model, idm, norm, plan_cfg
        self.device = next(model.parameters()).device
        self.gen = generator or torch.Generator(device="cpu").manual_seed(0)

    def plan(self, past_obs: torch.Tensor, goal_obs: torch.Tensor, record: bool = True,
             warm: torch.Tensor | None = None) -> Plan:
        """past_obs (E, P, S) raw strided past states ending with the current one; goal_obs (E, S).

        ``record=False`` keeps only the first and last latents (cheaper in closed loop).
        ``warm`` (E, H, D): each env's previous plan, already shifted to start now (``shift_plan``),
        or NaN rows where an env has none; used only when ``cfg.warm_start`` > 0.
        """
        mc, pc = self.model.cfg, self.cfg
        E, B, K = past_obs.shape[0], pc.num_candidates, min(pc.top_k, pc.num_candidates)
        H, D = mc.horizon, mc.latent_dim
        dev = self.device
        with torch.no_grad():
            z_past = pad_past(self.model.encoder(self.norm(past_obs.to(dev))), mc.max_past)  # (E, P_max, D)
            goal = self.norm(goal_obs.to(dev))                                             # (E, S)
        z_past_b = z_past.repeat_interleave(B, dim=0)                                      # (E*B, P_max, D) Alg. 2 l.1
        goal_b = goal.repeat_interleave(B, dim=0)                                          # (E*B, S)
        z0 = torch.randn(E * B, H, D, generator=self.gen).to(dev)                          # Alg. 2, line 2
        lam = torch.rand(E * B, generator=self.gen).to(dev)                                # Alg. 2, line 3
        if pc.warm_start and warm is not None:
            z0 = self.warm_init(z0.view(E, B, H, D), warm.to(dev)).view(E * B, H, D)
        ref = refine(self.model, z0, z_past_b, goal_b, lam, pc.refine_steps, create_graph=False)  # lines 4-8
        zT = ref.latents[-1]                                                               # (E*B, H, D)
        with torch.no_grad():
            energy = self.model.energy(zT, z_past_b, goal_b, lam).view(E, B)               # Alg. 2, line 9
            lam_eb = lam.view(E, B)
            top = torch.topk(-energy, K, dim=1).indices                                    # (E, K) line 10
            logits = -pc.lambda_scale * lam_eb.gather(1, top)                              # (E, K) line 11
            pick = torch.multinomial(torch.softmax(logits, dim=1).cpu(), 1, generator=self.gen).squeeze(1)
            chosen = top.gather(1, pick.to(dev)[:, None]).squeeze(1)                       # (E,)
            z_all = zT.view(E, B, H, D)
            z_plan = z_all[torch.arange(E, device=dev), chosen]                            # (E, H, D) line 12
            actions = self.decode(z_past[:, -1], z_plan, pc.replan_every)                  # (E, N*s, A)
        keep = ref.latents if record else [ref.latents[0], ref.latents[-1]]
        return Plan(chosen.cpu(), z_plan.cpu(), actions.cpu(), lam_eb.cpu(), energy.cpu(), top.cpu(),
                    [z.view(E, B, H, D).cpu() for z in keep], z_past.cpu())

    def warm_init(self, z0: torch.Tensor, warm: torch.Tensor) -> torch.Tensor:
        """Start the first ``warm_start`` candidates of each env from its previous plan (a deviation).

        z0 (E, B, H, D) noise, warm (E, H, D) shifted previous plans (NaN: none) -> (E, B, H, D).
        Each warm candidate is the previous plan corrupted as a training window is (Sec. 4.3:
        sqrt(beta) z + sqrt(1 - beta) eps, beta ~ U(0, 1)), so refinement starts inside the
        distribution it was trained on; the other candidates stay pure noise (Alg. 2, line 2).
        """
        W = min(self.cfg.warm_start, z0.shape[1])
        has = ~torch.isnan(warm).flatten(1).any(1)                                         # (E,)
        if W == 0 or not has.any():
            return z0
        beta = torch.rand(z0.shape[0], W, 1, 1, generator=self.gen).to(z0)                # (E, W, 1, 1)
        z_w = mix_noise(warm[:, None].nan_to_num(), beta, z0[:, :W])                      # (E, W, H, D)
        z0 = z0.clone()
        z0[has, :W] = z_w[has]
        return z0

    def decode(self, z_now: torch.Tensor, z_plan: torch.Tensor, n: int) -> torch.Tensor:
        """Sec. 4.5: a = g(z_t, z_{t+1}) for the first ``n`` planned transitions -> (E, n*s, A) in [-1, 1].

        With ``idm_gap = k``: a = g(z_t, z_{t+k}), the s actions after z_t read off the plan k ahead.
        """
        E, k = z_plan.shape[0], self.idm.gap
        n = min(n, z_plan.shape[1] + 1 - k)
        z = torch.cat([z_now[:, None], z_plan], dim=1)                                     # (E, H+1, D)
        a = self.idm(z[:, :n], z[:, k:k + n])                                              # (E, n, s, A)
        return a.reshape(E, -1, a.shape[-1]).clamp(-1.0, 1.0)


def shift_plan(z_plan: torch.Tensor, n: int) -> torch.Tensor:
    """A plan (E, H, D) advanced by the ``n`` transitions executed since: drop its first ``n``
    latents and repeat its last one at the end -> (E, H, D), the warm start of the next call."""
    n = min(n, z_plan.shape[1] - 1)
    return torch.cat([z_plan[:, n:], z_plan[:, -1:].expand(-1, n, -1)], dim=1)
