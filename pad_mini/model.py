"""The PaD networks: encoder f, energy E, projector p (Sec. 4.1-4.2, Sec. 5, App. B),
and the separately trained inverse dynamics g (Sec. 4.5).

Nothing here mixes the samples of a batch (LayerNorm, never BatchNorm): the
gradient of ``E.sum()`` with respect to ``z`` is each sample's own gradient.
"""
from __future__ import annotations

import math

import torch
import torch.nn as nn
import torch.nn.functional as F

from .config import ModelConfig, PaDConfig
from .layout import CUBE_DIMS


def mlp(sizes: list[int], out_norm: bool = False) -> nn.Sequential:
    """Linear layers with GELU between them (len(sizes) - 1 layers)."""
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(nn.Linear(a, b))
        if i < len(sizes) - 2:
            layers.append(nn.GELU())
    if out_norm:
        layers.append(nn.LayerNorm(sizes[-1]))
    return nn.Sequential(*layers)


class Encoder(nn.Module):
    """f_theta: state -> latent, each state on its own (Sec. 4.1): 2-layer MLP + LayerNorm."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.net = mlp([cfg.obs_dim, cfg.encoder_hidden, cfg.latent_dim], out_norm=True)

    def forward(self, s: torch.Tensor) -> torch.Tensor:  # (..., S) -> (..., D)
        return self.net(s)


class Projector(nn.Module):
    """p_theta: the 2-layer MLP applied to every latent after the raw step (Eq. 1)."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.net = mlp([cfg.latent_dim, cfg.projector_hidden, cfg.latent_dim])

    def forward(self, z: torch.Tensor) -> torch.Tensor:  # (B, H, D) -> (B, H, D)
        return self.net(z)


class CausalSelfAttention(nn.Module):
    """Multi-head causal attention written out with matmuls and softmax.

    Written by hand because fused scaled-dot-product kernels have no double
    backward (pytorch/pytorch#116350), and training needs grad of grad_z E.
    """

    def __init__(self, width: int, n_heads: int):
        super().__init__()
        self.n_heads = n_heads
        self.qkv = nn.Linear(width, 3 * width)
        self.out = nn.Linear(width, width)

    def forward(self, x: torch.Tensor, mask: torch.Tensor, last_only: bool = False) -> torch.Tensor:
        """x (B, L, W) -> (B, L, W); with ``last_only`` the output at the last position alone, (B, 1, W)."""
        B, L, W = x.shape
        nh, hs = self.n_heads, W // self.n_heads
        if last_only:  # one query (the last token's), keys and values of all tokens
            q = F.linear(x[:, -1:], self.qkv.weight[:W], self.qkv.bias[:W])           # (B, 1, W)
            k, v = F.linear(x, self.qkv.weight[W:], self.qkv.bias[W:]).split(W, dim=-1)  # 2 x (B, L, W)
            mask = mask[-1:]                                                          # (1, L): sees all
        else:
            q, k, v = self.qkv(x).split(W, dim=-1)                   # 3 x (B, L, W)
        Lq = q.shape[1]
        q = q.view(B, Lq, nh, hs).transpose(1, 2)                    # (B, nh, Lq, hs)
        k = k.view(B, L, nh, hs).transpose(1, 2)                     # (B, nh, L, hs)
        v = v.view(B, L, nh, hs).transpose(1, 2)                     # (B, nh, L, hs)
        att = (q @ k.transpose(-2, -1)) * (1.0 / math.sqrt(hs))      # (B, nh, Lq, L)
        att = att.masked_fill(mask, float("-inf")).softmax(dim=-1)   # causal mask
        y = (att @ v).transpose(1, 2).reshape(B, Lq, W)              # (B, Lq, W)
        return self.out(y)


class Block(nn.Module):
    """Pre-LayerNorm decoder block: causal attention, then MLP."""

    def __init__(self, width: int, n_heads: int, mlp_ratio: int):
        super().__init__()
        self.ln1, self.ln2 = nn.LayerNorm(width), nn.LayerNorm(width)
        self.attn = CausalSelfAttention(width, n_heads)
        self.mlp = mlp([width, mlp_ratio * width, width])

    def forward(self, x: torch.Tensor, mask: torch.Tensor, last_only: bool = False) -> torch.Tensor:
        """(B, L, W) -> (B, L, W), or the last position's output alone (B, 1, W) with ``last_only``."""
        a = self.attn(self.ln1(x), mask, last_only)
        x = (x[:, -1:] if last_only else x) + a
        return x + self.mlp(self.ln2(x))


def sinusoidal(lam: torch.Tensor, n_freqs: int) -> torch.Tensor:
    """Fixed embedding of lambda in [0, 1] with log-spaced frequencies 1 .. 1000: (B,) -> (B, 2F)."""
    freqs = torch.logspace(0, 3, n_freqs, device=lam.device, dtype=lam.dtype)  # (F,)
    ang = lam[:, None] * freqs[None, :] * math.pi                                # (B, F)
    return torch.cat([ang.sin(), ang.cos()], dim=-1)                           # (B, 2F)


class Energy(nn.Module):
    """E_theta(z_future | z_past, s_g, lambda) -> one scalar per sample (Sec. 4.2, Sec. 5).

    Token layout: conv tokens of [z_past ; z_future] (time reduced by the conv
    strides), then the goal token, then the lambda token; causal attention;
    the energy is read from the output at the last position, the only one that
    attends to every token.
    """

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.cfg = cfg
        c1, c2 = cfg.conv_channels
        s1, s2 = cfg.conv_strides
        # (i) 2-layer 1D conv, kernel 3: d -> c1 -> c2 (App. B)
        self.conv1 = nn.Conv1d(cfg.latent_dim, c1, 3, stride=s1, padding=1)
        self.conv2 = nn.Conv1d(c1, c2, 3, stride=s2, padding=1)
        self.to_width = nn.Identity() if c2 == cfg.width else nn.Linear(c2, cfg.width)
        self.n_traj_tokens = self._reduced(cfg.window)
        self.pos = nn.Parameter(torch.zeros(1, self.n_traj_tokens + 2, cfg.width))
        goal_in = cfg.obs_dim if cfg.goal_dims == "full" else CUBE_DIMS.stop - CUBE_DIMS.start
        self.goal_mlp = mlp([goal_in, cfg.goal_hidden, cfg.goal_hidden, cfg.width])       # 3-layer MLP
        self.lambda_mlp = mlp([2 * cfg.lambda_freqs, cfg.lambda_hidden, cfg.lambda_hidden, cfg.width])
        # (ii) decoder-only Transformer with causal masks
        self.blocks = nn.ModuleList(Block(cfg.width, cfg.n_heads, cfg.mlp_ratio) for _ in range(cfg.n_blocks))
        self.ln_f = nn.LayerNorm(cfg.width)
        # (iii) final linear map to a scalar energy
        self.head = nn.Linear(cfg.width, 1)
        L = self.n_traj_tokens + 2
        self.register_buffer("mask", torch.ones(L, L, dtype=torch.bool).triu(1), persistent=False)
        nn.init.normal_(self.pos, std=0.02)

    def _reduced(self, n: int) -> int:
        for s in self.cfg.conv_strides:
            n = (n + 2 - 3) // s + 1
        return n

    def goal_input(self, goal: torch.Tensor) -> torch.Tensor:
        """The part of the (normalised) goal state the goal token sees: (B, S) -> (B, S_g)."""
        return goal if self.cfg.goal_dims == "full" else goal[:, CUBE_DIMS]

    def tokens(self, z_future, z_past, goal, lam) -> torch.Tensor:
        """The Transformer's input sequence: (B, L_tok + 2, W)."""
        z = torch.cat([z_past, z_future], dim=1)                       # (B, P_max + H, D)
        x = F.gelu(self.conv1(z.transpose(1, 2)))                      # (B, c1, ~(P+H)/s1)
        x = F.gelu(self.conv2(x)).transpose(1, 2)                      # (B, L_tok, c2)
        x = self.to_width(x)                                           # (B, L_tok, W)
        g = self.goal_mlp(self.goal_input(goal))[:, None]              # (B, 1, W) goal token
        l = self.lambda_mlp(sinusoidal(lam, self.cfg.lambda_freqs))[:, None]  # (B, 1, W) lambda token
        return torch.cat([x, g, l], dim=1) + self.pos                  # (B, L_tok + 2, W)

    def forward(self, z_future, z_past, goal, lam) -> torch.Tensor:
        """z_future (B, H, D), z_past (B, P_max, D), goal (B, S) normalised, lam (B,) -> (B,)."""
        x = self.tokens(z_future, z_past, goal, lam)                   # (B, L, W)
        *first, last = self.blocks
        for block in first:
            x = block(x, self.mask)                                    # (B, L, W)
        # The energy is read at the last position only, so the last block computes that position
        # alone (its query, attention row and MLP): the same energy, 36-38 % fewer FLOPs (cpu presets).
        x = last(x, self.mask, last_only=True)                         # (B, 1, W)
        return self.head(self.ln_f(x[:, -1])).squeeze(-1)              # (B,)


class PaD(nn.Module):
    """The planning model: encoder f, energy E, projector p and the step size eta."""

    def __init__(self, cfg: PaDConfig | ModelConfig):
        super().__init__()
        mcfg = cfg.model if isinstance(cfg, PaDConfig) else cfg
        self.cfg = mcfg
        self.encoder = Encoder(mcfg)
        self.energy = Energy(mcfg)
        self.projector = Projector(mcfg) if mcfg.use_projector else nn.Identity()
        # eta > 0 through a softplus; initialised so that eta = eta_init (App. B: 2.5)
        self.eta_raw = nn.Parameter(torch.tensor(math.log(math.expm1(mcfg.eta_init))))

    @property
    def eta(self) -> torch.Tensor:
        return F.softplus(self.eta_raw)

    def num_parameters(self) -> int:
        """Trainable parameters of f + E + p (the paper's "almost 6.5M")."""
        return sum(p.numel() for p in self.parameters() if p.requires_grad)

    def count_by_part(self) -> dict:
        parts = {"encoder f": self.encoder, "energy E": self.energy, "projector p": self.projector}
        return {k: sum(p.numel() for p in m.parameters()) for k, m in parts.items()}


class InverseDynamics(nn.Module):
    """g_psi(z_t, z_{t+1}) -> the s actions between two latents (Sec. 4.5): MLP, 2 hidden layers.

    Trained on its own (detached latents): no gradient from it reaches f, E or p.
    """

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.stride, self.action_dim = cfg.stride, cfg.action_dim
        self.net = mlp([2 * cfg.latent_dim, cfg.idm_hidden, cfg.idm_hidden, cfg.stride * cfg.action_dim])

    def forward(self, z_t: torch.Tensor, z_next: torch.Tensor) -> torch.Tensor:
        """z_t (..., D), z_{t+1} (..., D) -> the s actions after z_t (..., s, A)."""
        out = self.net(torch.cat([z_t, z_next], dim=-1))
        return out.view(*out.shape[:-1], self.stride, self.action_dim)
