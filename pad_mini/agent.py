"""The agent a user copies into coursework: plan, execute N transitions, replan (Sec. 4.4).

    agent = Agent.from_checkpoint("data/checkpoints/pad_cpu_cube-single-play.pt")
    obs, info = env.reset(options=dict(task_id=1))
    agent.reset(info["goal"])
    action = agent.act(obs)          # (5,) in [-1, 1]

``BatchAgent`` does the same for several environments with one planning call.
"""
from __future__ import annotations

import time
from collections import deque
from dataclasses import replace

import numpy as np
import torch

from .checkpoint import load_models
from .checks import check_seed
from .gcdataset import check_finite
from .planner import Plan, Planner, past_rows


class BatchAgent:
    """Closed-loop control of ``E`` environments side by side, one batched plan per step."""

    def __init__(self, planner: Planner, stride: int, max_past: int):
        self.planner, self.stride, self.max_past = planner, stride, max_past
        self.history_len = (max_past - 1) * stride + 1  # raw observations the strided past needs
        self.obs_dim = planner.model.cfg.obs_dim
        self.last_plan: Plan | None = None
        self.plan_calls, self.plan_time_s = 0, 0.0
        self.reset(np.zeros((0, self.obs_dim)))

    def reset(self, goals: np.ndarray) -> None:
        """Start new episodes with goals (E, S) (``info['goal']`` from each env's reset)."""
        goals = np.asarray(goals, dtype=np.float32)
        if goals.ndim != 2 or goals.shape[1] != self.obs_dim:
            raise ValueError(f"goals must have shape (E, {self.obs_dim}), got {goals.shape}")
        check_finite("goals", goals)                   # a NaN goal would plan NaN latents
        self.goals = torch.as_tensor(goals)
        E = len(self.goals)
        self.hist = [deque(maxlen=self.history_len) for _ in range(E)]
        self.queue = [deque() for _ in range(E)]
        self.in_force: list[Plan | None] = [None] * E  # env i's plan whose actions it executes now
        self.replanned: list[int] = []                 # the envs the last ``act`` planned for

    def _past(self, i: int) -> torch.Tensor:
        """The strided past window of env i: states t-(P-1)s ... t, the current one last."""
        h = list(self.hist[i])
        idx = past_rows(len(h) - 1, self.stride, self.max_past)
        return torch.as_tensor(np.stack([h[j] for j in idx]), dtype=torch.float32)  # (P, S)

    def act(self, obs: np.ndarray, active=None) -> np.ndarray:
        """obs (E, S) -> actions (E, A). ``active`` (E,) bool: envs still running (others get zeros)."""
        obs = np.asarray(obs, dtype=np.float32)
        E = len(self.goals)
        if obs.shape != (E, self.obs_dim):
            raise ValueError(f"obs must have shape ({E}, {self.obs_dim}) for the {E} goals given to reset, "
                             f"got {obs.shape}")
        active = np.ones(E, bool) if active is None else np.asarray(active, bool)
        check_finite("obs", np.where(active[:, None], obs, 0.0))   # the running envs' states
        for i in np.flatnonzero(active):
            self.hist[i].append(obs[i])
        need = [int(i) for i in np.flatnonzero(active) if not self.queue[i]]
        if need:
            pasts = [self._past(i) for i in need]
            P = min(p.shape[0] for p in pasts)  # equal unless episodes started at different times
            past = torch.stack([p[-P:] for p in pasts])                            # (E', P, S)
            t0 = time.perf_counter()
            plan = self.planner.plan(past, self.goals[need], record=False)        # Alg. 2
            self.plan_time_s += time.perf_counter() - t0
            self.plan_calls += 1
            self.last_plan = plan
            for j, i in enumerate(need):
                self.queue[i].extend(plan.actions[j].numpy())                      # N*s decoded actions
                self.in_force[i] = plan.for_env(j)
        self.replanned = need
        out = np.zeros((E, self.planner.model.cfg.action_dim), dtype=np.float32)
        for i in np.flatnonzero(active):
            out[i] = self.queue[i].popleft()
        return out


class Agent:
    """One environment: ``reset(goal)``, ``act(obs)``; ``last_plan`` for plots."""

    def __init__(self, batch_agent: BatchAgent):
        self._agent = batch_agent

    @classmethod
    def from_checkpoint(cls, path, device=None, seed: int = 0, threads: int | None = 1, bf16: bool = False,
                        **overrides) -> "Agent":
        """``overrides``: num_candidates, top_k, refine_steps, replan_every (default: the checkpoint's)."""
        return cls(load_batch_agent(path, device, seed, threads, bf16, **overrides))

    @property
    def planner(self) -> Planner:
        return self._agent.planner

    @property
    def last_plan(self) -> Plan | None:
        return self._agent.last_plan

    def reset(self, goal: np.ndarray) -> None:
        """goal: the 28-d goal observation (``info['goal']`` from ``env.reset``)."""
        goal = np.asarray(goal, dtype=np.float32)
        if goal.shape != (self._agent.obs_dim,):
            raise ValueError(f"goal must have shape ({self._agent.obs_dim},), got {goal.shape}")
        check_finite("goal", goal)
        self._agent.reset(goal[None])

    def act(self, obs: np.ndarray) -> np.ndarray:
        """obs (S,) -> action (A,) in [-1, 1]."""
        if len(self._agent.goals) != 1:
            raise RuntimeError("call agent.reset(goal) before agent.act(obs)")
        obs = np.asarray(obs, dtype=np.float32)
        if obs.shape != (self._agent.obs_dim,):
            raise ValueError(f"obs must have shape ({self._agent.obs_dim},) (the cube-single state), got {obs.shape}")
        check_finite("obs", obs)
        return self._agent.act(obs[None])[0]


def load_batch_agent(path, device=None, seed: int = 0, threads: int | None = 1, bf16: bool = False,
                     **overrides) -> BatchAgent:
    """A BatchAgent from a checkpoint. ``threads``: torch's intra-op threads for this process
    (1 by default: with the other core busy, two threads wait on each other at every op,
    ``tests/benchmarks/plan_latency.py``; None leaves torch's default). ``bf16``: plan under
    bfloat16 autocast (``Planner.bf16``). ``overrides``: plan settings."""
    seed = check_seed(seed, "seed")
    if threads is not None:
        torch.set_num_threads(threads)
    cfg, model, idm, norm, _ = load_models(path, device)
    known = set(cfg.plan.__dataclass_fields__)
    bad = set(overrides) - known
    if bad:
        raise TypeError(f"unknown planner settings {sorted(bad)}; choose from {sorted(known)}")
    plan_cfg = replace(cfg.plan, **{k: v for k, v in overrides.items() if v is not None})
    dev = next(model.parameters()).device
    planner = Planner(model, idm, norm, plan_cfg, torch.Generator(device=dev).manual_seed(seed), bf16=bf16)
    return BatchAgent(planner, cfg.model.stride, cfg.model.max_past)
