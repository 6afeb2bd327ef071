"""GCIQL, the strongest baseline of the paper's Table 1: goal-conditioned implicit Q-learning with a
DDPG+BC actor, ported from OGBench's ``impls/agents/gciql.py`` (the version OGBench's numbers use).

With value goals g ~ GCDataset (0.2 current / 0.5 future, geometric / 0.3 random), r = 0 if s = g
else -1, m = 1 - [s = g], and actor goals g' drawn uniformly from later in the episode:

    L_V  = E[ |tau - 1(Q^ - V < 0)| (Q^ - V)^2 ],  Q^ = min(Q'_1, Q'_2)(s, a, g),  V = V(s, g)
    L_Q  = E[ sum_k (Q_k(s, a, g) - (r + gamma m V(s', g)))^2 ]            (V not differentiated)
    L_pi = -E[Q(s, clip(mu), g')] / sg(E|Q|) - alpha E[log N(a; mu, I)],   mu = pi(s, g')
    Q'   <- tau_p Q + (1 - tau_p) Q'                                  (after each update)

one Adam over V, Q_1, Q_2 and pi. The policy is mu, clipped to [-1, 1] (OGBench evaluates with
temperature 0). ``alpha`` is 1.0 on play and 0.03 on noisy (``impls/hyperparameters.sh``).

    python -m pad_mini.baselines --method gciql --dataset data/datasets/cube-single-play-v0.npz \\
        --out data/checkpoints/gciql_play.pt [--steps N] [--alpha A] [--snapshot-every N] [--resume]
    python -m pad_mini.evaluate --checkpoint data/checkpoints/gciql_play.pt --out data/results/gciql-play-evalseed0.json

Departures from OGBench, all numeric or of bookkeeping, none of the method:
- torch in place of JAX/flax; the initialisers are flax's reproduced (variance scaling 1.0, fan_avg,
  uniform; zero biases; 1e-2 on the actor's mean layer; LayerNorm eps 1e-6 with each twin's own scale
  and bias; tanh-approximate GELU),
  but torch's random numbers differ, so a seed gives another initialisation than OGBench's.
- the actor is called through the critic with the critic's weights detached (``functional_call``)
  where OGBench stops the gradient by calling the critic without ``grad_params``: the same gradient.
- float32 matmuls on CPU through torch's kernels (XLA's differ in rounding).
- checkpoints every few minutes, resume, snapshots and a JSON-lines log in place of wandb/CSV logging;
  no validation-split losses and no evaluation during training (``pad_mini.evaluate`` reads it after).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
from torch.func import functional_call

from .gcdataset import GoalMix, GoalSampler, check_finite
from .runner import BaselineRun, fit

FORMAT = "pad_mini/gciql-1"
ALPHA = {"cube-single-play-v0": 1.0, "cube-single-noisy-v0": 0.03}   # hyperparameters.sh, lines 604 and 656


@dataclass
class GCIQLConfig:
    """OGBench's ``gciql.get_config()`` with its cube-single settings; one line per field."""

    actor_hidden: tuple = (512, 512, 512)   # actor_hidden_dims
    value_hidden: tuple = (512, 512, 512)   # value_hidden_dims (V and both Q)
    layer_norm: bool = True                 # in V and Q, after each hidden activation (networks.py MLP)
    discount: float = 0.99                  # gamma, also the geometric goal offset's 1 - p
    tau: float = 0.005                      # Polyak rate of the target critics
    expectile: float = 0.9                  # IQL's expectile
    alpha: float = 1.0                      # BC weight of DDPG+BC: 1.0 play, 0.03 noisy (hyperparameters.sh)
    lr: float = 3e-4                        # Adam
    batch_size: int = 1024
    steps: int = 1_000_000                  # main.py train_steps
    value_goals: tuple = (0.2, 0.5, 0.3)    # value_p_curgoal, value_p_trajgoal, value_p_randomgoal
    value_geom_sample: bool = True
    actor_goals: tuple = (0.0, 1.0, 0.0)    # actor_p_curgoal, actor_p_trajgoal, actor_p_randomgoal
    actor_geom_sample: bool = False         # uniform over the rest of the episode
    log_every: int = 1000                   # updates between log rows (main.py log_interval: 5000)
    checkpoint_minutes: float = 5.0         # a resumable checkpoint at least this often

    def __post_init__(self):
        if self.steps < 1 or self.batch_size < 1 or self.log_every < 1:
            raise ValueError(f"steps, batch_size and log_every must be positive integers, got "
                             f"{self.steps}, {self.batch_size}, {self.log_every}")
        if not self.lr > 0:
            raise ValueError(f"lr must be positive, got {self.lr}")
        if not self.alpha >= 0 or not math.isfinite(self.alpha):
            raise ValueError(f"alpha must be a finite number >= 0, got {self.alpha}")
        if not 0 < self.expectile < 1 or not 0 < self.discount < 1 or not 0 < self.tau <= 1:
            raise ValueError(f"expectile and discount must lie in (0, 1) and tau in (0, 1], got "
                             f"{self.expectile}, {self.discount}, {self.tau}")
        GoalMix(*self.value_goals, self.value_geom_sample)
        GoalMix(*self.actor_goals, self.actor_geom_sample)


# -- networks (impls/utils/networks.py) --------------------------------------------------------
class Dense(nn.Module):
    """flax ``nn.Dense`` with ``default_init(scale)`` (variance scaling, fan_avg, uniform), zero bias;
    with ``ensemble = E`` it holds E independent layers (networks.py ``ensemblize``): (E, B, in) -> (E, B, out)."""

    def __init__(self, d_in: int, d_out: int, ensemble: int = 0, scale: float = 1.0):
        super().__init__()
        lead = (ensemble,) if ensemble else ()
        limit = math.sqrt(3 * scale / ((d_in + d_out) / 2))
        self.weight = nn.Parameter(torch.empty(*lead, d_in, d_out).uniform_(-limit, limit))   # flax's (in, out)
        self.bias = nn.Parameter(torch.zeros(*lead, 1, d_out) if ensemble else torch.zeros(d_out))

    def forward(self, x):
        return torch.baddbmm(self.bias, x, self.weight) if self.weight.ndim == 3 else torch.addmm(self.bias, x, self.weight)


class LayerNorm(nn.Module):
    """flax ``nn.LayerNorm`` (eps 1e-6, learned scale and bias); with ``ensemble = E`` each of the E
    members has its own scale and bias, as under flax's ``nn.vmap``: (E, B, H) -> (E, B, H)."""

    def __init__(self, d: int, ensemble: int = 0):
        super().__init__()
        shape = (ensemble, 1, d) if ensemble else (d,)
        self.weight, self.bias = nn.Parameter(torch.ones(shape)), nn.Parameter(torch.zeros(shape))

    def forward(self, x):
        return F.layer_norm(x, x.shape[-1:], eps=1e-6) * self.weight + self.bias


class MLP(nn.Module):
    """networks.py ``MLP``: Dense, then GELU (and LayerNorm) after every layer but the last,
    or after the last too with ``activate_final``."""

    def __init__(self, sizes, layer_norm: bool = False, activate_final: bool = False, ensemble: int = 0):
        super().__init__()
        layers = []
        for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
            layers.append(Dense(a, b, ensemble))
            if i + 2 < len(sizes) or activate_final:
                layers.append(nn.GELU(approximate="tanh"))          # flax nn.gelu: approximate=True
                if layer_norm:
                    layers.append(LayerNorm(b, ensemble))
        self.net = nn.Sequential(*layers)

    def forward(self, x):
        return self.net(x)


class GCValue(nn.Module):
    """networks.py ``GCValue``: V(s, g), or with ``action_dim`` the twin critics Q_1,2(s, a, g) -> (2, B)."""

    def __init__(self, obs_dim: int, hidden, layer_norm: bool, action_dim: int = 0):
        super().__init__()
        self.twin = action_dim > 0
        self.net = MLP([2 * obs_dim + action_dim, *hidden, 1], layer_norm, ensemble=2 if self.twin else 0)

    def forward(self, s, g, a=None):   # (B, S), (B, S), (B, A) -> (B,) or (2, B)
        x = torch.cat([s, g] if a is None else [s, g, a], dim=-1)
        if self.twin:
            x = x.expand(2, *x.shape)                               # (2, B, 2S + A): one input, two nets
        return self.net(x).squeeze(-1)


class GCActor(nn.Module):
    """networks.py ``GCActor`` with ``const_std=True``: the mean mu(s, g) of N(mu, I)."""

    def __init__(self, obs_dim: int, action_dim: int, hidden):
        super().__init__()
        self.trunk = MLP([2 * obs_dim, *hidden], activate_final=True)   # no LayerNorm in the actor
        self.mean = Dense(hidden[-1], action_dim, scale=1e-2)           # final_fc_init_scale

    def forward(self, s, g):   # (B, S), (B, S) -> (B, A)
        return self.mean(self.trunk(torch.cat([s, g], dim=-1)))


class GCIQLNets(nn.Module):
    """V, the twin critics, their targets and the actor (gciql.py ``create``)."""

    def __init__(self, cfg: GCIQLConfig, obs_dim: int = 28, action_dim: int = 5):
        super().__init__()
        self.value = GCValue(obs_dim, cfg.value_hidden, cfg.layer_norm)
        self.critic = GCValue(obs_dim, cfg.value_hidden, cfg.layer_norm, action_dim)
        self.target_critic = GCValue(obs_dim, cfg.value_hidden, cfg.layer_norm, action_dim)
        self.target_critic.load_state_dict(self.critic.state_dict())   # create(): target = critic
        self.target_critic.requires_grad_(False)
        self.actor = GCActor(obs_dim, action_dim, cfg.actor_hidden)
        self.obs_dim, self.action_dim = obs_dim, action_dim

    def trained_parameters(self):
        return [*self.value.parameters(), *self.critic.parameters(), *self.actor.parameters()]


# -- the losses (gciql.py GCIQLAgent) ----------------------------------------------------------
def expectile_loss(adv, diff, expectile: float):
    """gciql.py ``expectile_loss``: |tau - 1(adv < 0)| diff^2, elementwise."""
    weight = torch.where(adv >= 0, expectile, 1 - expectile)
    return weight * diff ** 2


def value_loss(value, target_critic, batch: dict, expectile: float):
    """gciql.py ``value_loss``: V(s, g) regressed on min(Q'_1, Q'_2)(s, a, g) with the expectile loss."""
    with torch.no_grad():
        q = target_critic(batch["observations"], batch["value_goals"], batch["actions"]).min(dim=0).values   # (B,)
    v = value(batch["observations"], batch["value_goals"])                                                  # (B,)
    loss = expectile_loss(q - v, q - v, expectile).mean()
    return loss, {"value_loss": loss.item(), "v_mean": v.mean().item()}


def critic_loss(critic, value, batch: dict, discount: float):
    """gciql.py ``critic_loss``: both Q(s, a, g) regressed on r + gamma m V(s', g)."""
    with torch.no_grad():
        next_v = value(batch["next_observations"], batch["value_goals"])                            # (B,)
        q = batch["rewards"] + discount * batch["masks"] * next_v                                   # (B,)
    q12 = critic(batch["observations"], batch["value_goals"], batch["actions"])                     # (2, B)
    loss = ((q12 - q) ** 2).sum(dim=0).mean()
    return loss, {"critic_loss": loss.item(), "q_mean": q.mean().item()}


def gaussian_log_prob(a, mu):
    """log N(a; mu, I) summed over the action's dims (distrax ``MultivariateNormalDiag``, scale 1)."""
    return -0.5 * ((a - mu) ** 2).sum(-1) - 0.5 * a.shape[-1] * math.log(2 * math.pi)


def actor_loss(actor, critic, batch: dict, alpha: float):
    """gciql.py ``actor_loss``, DDPG+BC: -Q(s, clip(mu), g) / sg(mean |Q|) - alpha log N(a; mu, I)."""
    s, g = batch["observations"], batch["actor_goals"]
    mu = actor(s, g)                                                                # (B, A)
    frozen = {k: p.detach() for k, p in critic.named_parameters()}                  # critic not trained here
    q = functional_call(critic, frozen, (s, g, mu.clamp(-1, 1))).min(dim=0).values  # (B,)
    q_loss = -q.mean() / (q.abs().mean().detach() + 1e-6)                           # OGBench's Q normalisation
    log_prob = gaussian_log_prob(batch["actions"], mu)                              # (B,)
    bc_loss = -(alpha * log_prob).mean()
    loss = q_loss + bc_loss
    return loss, {"actor_loss": loss.item(), "actor_q_loss": q_loss.item(), "actor_bc_loss": bc_loss.item(),
                  "actor_q_mean": q.mean().item(), "actor_mse": F.mse_loss(mu, batch["actions"]).item()}


@torch.no_grad()
def polyak(target: nn.Module, source: nn.Module, tau: float) -> None:
    """gciql.py ``target_update``: target <- tau source + (1 - tau) target."""
    for t, s in zip(target.parameters(), source.parameters()):
        t.mul_(1 - tau).add_(s, alpha=tau)


def gciql_update(nets: GCIQLNets, opt: torch.optim.Optimizer, batch: dict, cfg: GCIQLConfig) -> dict:
    """gciql.py ``update``: the three losses at the current weights, one Adam step on their sum, and the
    target critics averaged with the critics as they were *before* the step (as OGBench's target_update
    reads ``self.network``, the pre-update parameters)."""
    l_v, info = value_loss(nets.value, nets.target_critic, batch, cfg.expectile)
    l_q, info_q = critic_loss(nets.critic, nets.value, batch, cfg.discount)
    l_pi, info_pi = actor_loss(nets.actor, nets.critic, batch, cfg.alpha)
    loss = l_v + l_q + l_pi
    if not torch.isfinite(loss):
        raise FloatingPointError(f"non-finite GCIQL loss (value {l_v.item()}, critic {l_q.item()}, actor {l_pi.item()})")
    opt.zero_grad(set_to_none=True)
    loss.backward()
    polyak(nets.target_critic, nets.critic, cfg.tau)
    opt.step()
    return {**info, **info_q, **info_pi}


def to_torch(batch: dict) -> dict:
    """A sampler batch (numpy) as float32 tensors, index arrays dropped."""
    return {k: torch.as_tensor(np.asarray(v, np.float32)) for k, v in batch.items() if not k.endswith("idxs")}


# -- a run -----------------------------------------------------------------------------------
class GCIQLRun(BaselineRun):
    FORMAT, NAME = FORMAT, "GCIQL"

    def __init__(self, cfg: GCIQLConfig, dataset_path, out, seed: int = 0, snapshot_every: int = 0):
        super().__init__(cfg, dataset_path, out, seed, snapshot_every)
        S, A = self.ds["observations"].shape[1], self.ds["actions"].shape[1]
        self.sampler = GoalSampler(self.ds, cfg.discount, seed)
        self.value_mix = GoalMix(*cfg.value_goals, cfg.value_geom_sample)
        self.actor_mix = GoalMix(*cfg.actor_goals, cfg.actor_geom_sample)
        torch.manual_seed(seed)
        self.nets = GCIQLNets(cfg, S, A)
        self.opt = torch.optim.Adam(self.nets.trained_parameters(), lr=cfg.lr)   # optax.adam defaults = torch's

    def update(self) -> dict:
        batch = to_torch(self.sampler.sample(self.cfg.batch_size, self.value_mix, self.actor_mix))
        return gciql_update(self.nets, self.opt, batch, self.cfg)

    def weights(self) -> dict:
        return {"nets": self.nets.state_dict(), "obs_dim": self.nets.obs_dim, "action_dim": self.nets.action_dim}

    def train_state(self) -> dict:
        return {"optimizer": self.opt.state_dict(), "rng": self.sampler.state()}

    def load_train_state(self, ck: dict) -> None:
        self.nets.load_state_dict(ck["nets"])
        self.opt.load_state_dict(ck["optimizer"])
        self.sampler.set_state(ck["rng"])

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.nets.trained_parameters())


def default_alpha(dataset) -> float:
    """OGBench's alpha for the dataset's name (``hyperparameters.sh``); other names need ``--alpha``."""
    name = Path(str(dataset)).stem
    if name not in ALPHA:
        raise ValueError(f"no OGBench alpha for a dataset named {name!r} (known: {', '.join(ALPHA)}): pass --alpha")
    return ALPHA[name]


def train_gciql(cfg: GCIQLConfig, dataset, out, seed: int = 0, **kw) -> GCIQLRun:
    """Train (``resume=True``: continue) a GCIQL run into ``out``; options of ``pad_mini.runner.fit``."""
    return fit(GCIQLRun, cfg, dataset, out, seed, **kw)


# -- the evaluator's agent -------------------------------------------------------------------
class GCIQLAgent:
    """``reset(goals)``, ``act(obs, active)`` for ``pad_mini.evaluate``: the actor's mean, clipped."""

    def __init__(self, actor: GCActor):
        self.actor = actor.eval()
        self.plan_calls, self.plan_time_s, self.last_plan = 0, 0.0, None
        self.goals = None

    def reset(self, goals: np.ndarray) -> None:
        check_finite("goals", goals)
        self.goals = torch.as_tensor(np.asarray(goals), dtype=torch.float32)           # (E, S)

    def act(self, obs: np.ndarray, active=None) -> np.ndarray:
        import time

        check_finite("observations", obs)
        t0 = time.perf_counter()
        with torch.no_grad():
            a = self.actor(torch.as_tensor(np.asarray(obs), dtype=torch.float32), self.goals)
        self.plan_calls += 1
        self.plan_time_s += time.perf_counter() - t0
        a = a.clamp(-1.0, 1.0).numpy()                                                  # sample_actions: clip
        if active is not None:
            a[~np.asarray(active, bool)] = 0.0
        return a


def config_from(ck: dict) -> GCIQLConfig:
    return replace(GCIQLConfig(), **{k: tuple(v) if isinstance(v, list) else v for k, v in ck["config"].items()})


def load_gciql_agent(path) -> GCIQLAgent:
    from .checkpoint import load_raw

    ck = load_raw(path, formats=(FORMAT,))
    nets = GCIQLNets(config_from(ck), ck["obs_dim"], ck["action_dim"])
    nets.load_state_dict(ck["nets"])
    return GCIQLAgent(nets.actor)
