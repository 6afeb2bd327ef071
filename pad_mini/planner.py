"""Multi-hypothesis planning by descent (Alg. 2) and action decoding (Sec. 4.4-4.5).

Batched over environments ``E`` and candidates ``B``: one call plans for
every environment at once (``E * B`` trajectories refined together).
"""
from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass

import torch

from .config import PlanConfig
from .model import PaD, InverseDynamics
from .normalize import Normalizer
from .refine import refine


@dataclass
class Plan:
    """What one planning call returns (per environment, for control and for plots)."""

    chosen: torch.Tensor        # (E,) index of the chosen candidate
    z_plan: torch.Tensor        # (E, H, D) the chosen future latents
    actions: torch.Tensor       # (E, N*s, A) decoded actions of its first N transitions, clipped
    lam: torch.Tensor           # (E, B) every candidate's lambda
    energy: torch.Tensor        # (E, B) every candidate's final energy (Alg. 2, line 9)
    top_k: torch.Tensor         # (E, K) indices of the K lowest energies
    latents: list               # T+1 tensors (E, B, H, D) before and after every refinement step ([]: not recorded)
    z_past: torch.Tensor        # (E, P_max, D) the encoded past window

    def for_env(self, i: int) -> "Plan":
        return Plan(self.chosen[i:i + 1], self.z_plan[i:i + 1], self.actions[i:i + 1], self.lam[i:i + 1],
                    self.energy[i:i + 1], self.top_k[i:i + 1], [z[i:i + 1] for z in self.latents],
                    self.z_past[i:i + 1])


def past_rows(t: int, stride: int, max_past: int, first: int = 0) -> list[int]:
    """The rows of row t's strided past, t-(P_max-1)s, ..., t-s, t, those at or after ``first``
    (an episode's first row); ``pad_past`` edge-pads a shorter past."""
    return [t - k * stride for k in range(max_past - 1, -1, -1) if t - k * stride >= first]


def pad_past(past: torch.Tensor, max_past: int) -> torch.Tensor:
    """Left-pad a past window (E, P, ...) to P_max by repeating its earliest entry, as in training."""
    P = past.shape[1]
    if P >= max_past:
        return past[:, -max_past:]
    return torch.cat([past[:, :1].expand(-1, max_past - P, *past.shape[2:]), past], dim=1)


def cpu_has_bf16() -> bool:
    """Native bfloat16 matmuls on this CPU (AVX512-BF16 or AMX), by oneDNN's own test."""
    return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())


def check_bf16(device) -> None:
    """Raise if bfloat16 planning would be slower than float32: on a CPU without native bfloat16
    matmuls autocast emulates them (a planning call ~13x slower, tests/benchmarks/plan_latency.py)."""
    if torch.device(device).type == "cpu" and not cpu_has_bf16():
        raise ValueError("this CPU has no native bfloat16 matmuls (AVX512-BF16 or AMX), so planning in "
                         "bfloat16 would be several times slower than float32: plan without --bf16 / bf16=True")


def check_plan_fits(plan_cfg: PlanConfig, horizon: int) -> None:
    """Refuse a plan setting that would execute more transitions than a plan holds (Sec. 4.4: N <= H)."""
    if plan_cfg.replan_every > horizon:
        raise ValueError(f"replan_every={plan_cfg.replan_every} is more than the plan's H={horizon} latents: "
                         f"a plan executes at most H transitions before the next one; choose N <= {horizon}")


class Planner:
    """Alg. 2 with the trained f, E, p and the inverse dynamics g."""

    def __init__(self, model: PaD, idm: InverseDynamics, norm: Normalizer, plan_cfg: PlanConfig,
                 generator: torch.Generator | None = None, bf16: bool = False):
        self.model, self.idm, self.norm, self.cfg = model, idm, norm, plan_cfg
        check_plan_fits(plan_cfg, model.cfg.horizon)
        self.device = next(model.parameters()).device
        self.norm = norm.to(self.device)
        self.gen = generator or torch.Generator(device=self.device).manual_seed(0)   # z0, lambda drawn there
        if self.gen.device.type != self.device.type:
            raise ValueError(f"the planner's generator is on {self.gen.device}, its model on {self.device}: "
                             "draw on the model's device, torch.Generator(device=...)")
        self.bf16 = bf16  # refine and score candidates under bfloat16 autocast (matmuls ~2x faster on a CPU with AVX512-BF16)
        if bf16:
            check_bf16(self.device)

    def precision(self):
        """The autocast context planning runs in: bfloat16 if asked, else none (float32)."""
        return torch.autocast(self.device.type, dtype=torch.bfloat16) if self.bf16 else nullcontext()

    def plan(self, past_obs: torch.Tensor, goal_obs: torch.Tensor, record: bool = True) -> Plan:
        """past_obs (E, P, S) raw strided past states ending with the current one; goal_obs (E, S).

        ``record=False`` keeps no candidate's latents (``latents`` is empty): closed loop needs only
        the chosen plan, and on a GPU copying every candidate back to the host would cost more than
        planning (E * B * H * D floats per step).
        """
        mc, pc = self.model.cfg, self.cfg
        E, B, K = past_obs.shape[0], pc.num_candidates, pc.top_k
        H, D = mc.horizon, mc.latent_dim
        dev = self.device
        with torch.no_grad():
            z_past = pad_past(self.model.encoder(self.norm(past_obs.to(dev))), mc.max_past)  # (E, P_max, D)
            goal = self.norm(goal_obs.to(dev))                                             # (E, S)
        z_past_b = z_past.repeat_interleave(B, dim=0)                                      # (E*B, P_max, D) Alg. 2 l.1
        goal_b = goal.repeat_interleave(B, dim=0)                                          # (E*B, S)
        z0 = torch.randn(E * B, H, D, generator=self.gen, device=dev)                      # Alg. 2, line 2
        lam = torch.rand(E * B, generator=self.gen, device=dev)                            # Alg. 2, line 3
        with self.precision():
            ref = refine(self.model, z0, z_past_b, goal_b, lam, pc.refine_steps, create_graph=False)  # lines 4-8
            with torch.no_grad():
                energy = self.model.energy(ref.latents[-1], z_past_b, goal_b, lam).float().view(E, B)  # line 9
        zT = ref.latents[-1].float()                                                       # (E*B, H, D)
        with torch.no_grad():
            lam_eb = lam.view(E, B)
            top = torch.topk(-energy, K, dim=1).indices                                    # (E, K) line 10
            logits = -lam_eb.gather(1, top)                                                # (E, K) line 11
            pick = torch.multinomial(torch.softmax(logits, dim=1), 1, generator=self.gen)  # (E, 1)
            chosen = top.gather(1, pick).squeeze(1)                                        # (E,)
            z_all = zT.view(E, B, H, D)
            z_plan = z_all[torch.arange(E, device=dev), chosen]                            # (E, H, D) line 12
            actions = self.decode(z_past[:, -1], z_plan, pc.replan_every)                  # (E, N*s, A)
        keep = ref.latents if record else []
        return Plan(chosen.cpu(), z_plan.cpu(), actions.cpu(), lam_eb.cpu(), energy.cpu(), top.cpu(),
                    [z.float().view(E, B, H, D).cpu() for z in keep], z_past.cpu())

    def decode(self, z_now: torch.Tensor, z_plan: torch.Tensor, n: int) -> torch.Tensor:
        """Sec. 4.5: a = g(z_t, z_{t+1}) for the first ``n`` planned transitions -> (E, n*s, A) in [-1, 1]."""
        E, n = z_plan.shape[0], min(n, z_plan.shape[1])
        z = torch.cat([z_now[:, None], z_plan[:, :n]], dim=1)                              # (E, n+1, D)
        a = self.idm(z[:, :-1], z[:, 1:])                                                  # (E, n, s, A)
        return a.reshape(E, -1, a.shape[-1]).clamp(-1.0, 1.0)
