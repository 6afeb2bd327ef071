"""Figures of notebooks 04-06, and the README's figures (``make figures``).

    python -m pad_mini.figures [--data data] [--out DATA/figures] [--no-rollout] [--task K]

redraws the README's PNGs from the shipped results, logs and checkpoints (file locations
are arguments, relative to the current directory):

    success_per_task.png     the shipped files' reads (``results.shipped_read``) against the paper (Tables 1, 2)
    success_against_time.png curve-set success against training time, PaD and the baselines (``LEARNING``)
    training_curves.png      checkpoints/pad_cpu_cube-single-{play,noisy}.log.jsonl
    episode_lengths.png      the same results (paper Fig. 5)
    rollout_strip.png        one closed-loop episode of the play checkpoint, rendered (about a minute)
    lambda_over_episode.png  the lambda chosen at each planning call of that episode (paper Fig. 3, left)
 Notebooks import the helpers below,
call them and explain what they show; the method never imports this module.

Contents, by notebook:
    04  ``checkpoint_or_standin``, ``held_out_states``, ``past_window``, ``encode``,
        ``find_moving_segment``, ``lambda_to_steps``, ``steps_to_lambda``, ``PCA2``,
        ``plot_energy_descent``, ``plot_refinement_pca``, ``plan_to_states``, ``plot_plan_on_table``, ``plot_landscape``,
        ``landscape_sweep``, ``plot_landscape_sweep``
    05  ``idm_check``, ``plot_idm``, ``plot_decoded_plan``, ``plot_lambda_over_episode``,
        ``filmed_cases``, ``plot_success_bars``
    06  ``plot_success_bars``, ``plot_episode_lengths``, ``PAPER_PAD``, ``PAPER_STEPS``,
        ``lambda_vs_steps_left``, ``plot_lambda_vs_steps_left`` (lambda over all protocol episodes)
    make figures  ``main``, ``record_episode`` (one filmed episode with its lambda trace)
    make reproduce  ``plot_training_curve`` (one run's losses and learning rate, phases marked)
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import torch

from .layout import CUBE_XYZ, SUCCESS_RADIUS_M, TASK_IDS

KINDS = ("play", "noisy")
COLORS = {"play": "tab:blue", "noisy": "tab:orange"}  # as in notebooks 00-03
ACTION_NAMES = ("dx", "dy", "dz", "dyaw", "gripper")

# Published PaD success (%, mean, std over 8 seeds), rows task 1..5 then overall: Tables 1 and 2.
PAPER_PAD = {"play": np.array([(94, 3), (95, 2), (98, 3), (93, 4), (95, 5), (95, 2)]),
             "noisy": np.array([(99, 2), (99, 2), (100, 0), (94, 5), (98, 4), (98, 2)])}
# Published mean env steps of successful episodes, rows task 1..5 then overall: Table 3.
PAPER_STEPS = {"play": np.array([(83, 10), (73, 7), (66, 5), (83, 11), (84, 7), (78, 7)]),
               "noisy": np.array([(69, 8), (59, 4), (53, 7), (67, 7), (69, 8), (63, 6)])}


def style() -> None:
    """Readable defaults for every figure."""
    plt.rcParams.update({"figure.dpi": 100, "font.size": 11, "axes.grid": True, "grid.alpha": 0.3,
                         "axes.titlesize": 11, "legend.fontsize": 9})


def kind_of(name: str) -> str:
    """'play' or 'noisy' from a dataset, env or checkpoint name."""
    return "noisy" if "noisy" in str(name) else "play"


# ----------------------------------------------------------------------------------------------
# Models and held-out states
# ----------------------------------------------------------------------------------------------
def checkpoint_or_standin(path, dataset: str, load_pretrained: bool = True, steps: int = 300,
                          episodes: int = 4, rows: int = 300, seed: int = 0) -> tuple[Path, bool]:
    """The checkpoint at ``path`` if ``load_pretrained`` and it exists, else a freshly trained stand-in.

    The stand-in (preset ``tiny``, ``steps`` updates on freshly generated episodes, written to a
    temporary folder) makes every cell run without the shipped file: it shows the mechanics, not
    what PaD achieves. Returns ``(path, is_standin)`` and prints which one it is.
    """
    from . import data
    from .checkpoint import load_raw
    from .config import one_phase, preset
    from .train import train

    path = Path(path)
    if load_pretrained and path.exists():
        ck = load_raw(path)
        print(f"using {path}: preset {ck['config']['name']!r}, {ck['step']:,} updates, "
              f"{ck['wall_time_s'] / 3600:.1f} h of training, {ck['num_parameters']:,} parameters")
        return path, False
    why = "LOAD_PRETRAINED is False" if not load_pretrained else f"{path} does not exist"
    print(f"{why}: training a STAND-IN (preset 'tiny', {steps} updates on {episodes} generated episodes); "
          "its plots show the mechanics, not PaD's quality")
    work = Path(tempfile.mkdtemp(prefix="pad_mini_standin_"))
    arrays, _ = data.generate(data.KINDS[dataset], episodes, seed, rows=rows)
    data.save_npz(work / f"{dataset}.npz", arrays)
    cfg = preset("tiny")
    cfg = replace(cfg, train=one_phase(cfg.train, steps=steps))
    out = work / f"standin_{kind_of(dataset)}.pt"
    train(cfg, work / f"{dataset}.npz", out, seed=seed)
    return out, True


@dataclass
class States:
    """Raw rows of a few held-out episodes."""

    obs: np.ndarray      # (N, S)
    actions: np.ndarray  # (N, A)
    bounds: np.ndarray   # (episodes, 2) first and one-past-last row of each episode
    source: str          # where they came from


def held_out_states(dataset: str, episodes: int | None = None) -> States:
    """The first ``episodes`` shipped held-out episodes of ``dataset`` (``pad_mini.heldout``)."""
    from . import heldout
    from .data import episode_bounds

    ds = heldout.load(dataset, episodes)
    return States(ds["observations"], ds["actions"], episode_bounds(ds), heldout.describe(dataset, ds))


@torch.no_grad()
def encode(planner, obs: np.ndarray, batch: int = 8192) -> np.ndarray:
    """f(norm(s)) for raw states (N, S) -> latents (N, D)."""
    out = [planner.model.encoder(planner.norm(torch.as_tensor(obs[i:i + batch]).float().to(planner.device))).cpu()
           for i in range(0, len(obs), batch)]
    return torch.cat(out).numpy()


def past_window(obs: np.ndarray, t: int, stride: int, max_past: int, first_row: int = 0) -> np.ndarray:
    """The strided past of row t: states t-(P-1)s, ..., t-s, t inside its episode -> (P, S)."""
    return obs[[t - k * stride for k in range(max_past - 1, -1, -1) if t - k * stride >= first_row]]


def _goal_range(cfg, phase) -> tuple:
    """(s, G_lo, H) of a run's config in ``phase`` (default: its last, the one the model finished in)."""
    from .relabel import goal_lo

    mc = cfg.model
    return mc.stride, goal_lo(mc, (phase or cfg.train.phases[-1]).goal_min), mc.horizon


def lambda_to_steps(lam, cfg, phase=None) -> np.ndarray:
    """lambda -> env steps to the goal as training drew it (Sec. 4.3): s (G_lo + lambda (H - G_lo)),
    unrounded (``relabel.goal_position``), with G_lo of ``cfg`` (a ``PaDConfig``) in ``phase``
    (default: its last phase, the one the model finished training in)."""
    from .relabel import goal_position

    s, lo, H = _goal_range(cfg, phase)
    return s * goal_position(np.asarray(lam, dtype=float), lo, H)


def steps_to_lambda(steps, cfg, phase=None) -> np.ndarray:
    """The inverse of ``lambda_to_steps`` (unclipped: outside [0, 1] is outside the trained range)."""
    from .relabel import goal_lambda

    s, lo, H = _goal_range(cfg, phase)
    return goal_lambda(np.asarray(steps, dtype=float) / s, lo, H)


def find_moving_segment(states: States, span: int, stride: int, max_past: int, settle: int = 4) -> dict:
    """A held-out segment in which the demonstrator moved the cube by the most, over ``span`` rows.

    ``t_goal``: the row where the cube comes to rest (the goal state); ``t_first``: ``span`` rows
    earlier (the first start); ``t_arrive``: the first row the cube is within the success radius of
    where it ends. Returns ``episode, t_first, t_goal, t_arrive, cube_move_m`` (rows are global).
    """
    best = None
    for e, (a, b) in enumerate(states.bounds):
        c = states.obs[a:b, CUBE_XYZ]                                                      # (L, 3) obs units
        for tg in range((max_past - 1) * stride + span, len(c) - settle):
            rests = np.linalg.norm(c[tg + settle] - c[tg]) < 0.02 and np.linalg.norm(c[tg] - c[tg - 1]) > 0.01
            move = float(np.linalg.norm(c[tg] - c[tg - span]))
            if rests and (best is None or move > best[0]):
                best = (move, e, tg)
    if best is None:                                                                        # nothing settles
        best = (0.0, 0, min(int(states.bounds[0, 1] - states.bounds[0, 0]) - 1, (max_past - 1) * stride + span))
    move, e, tg = best
    a = int(states.bounds[e, 0])
    first = max(0, tg - span)
    c = states.obs[a:a + tg + 1, CUBE_XYZ]
    near = np.flatnonzero(np.linalg.norm(c[first:] - c[tg], axis=1) < 10 * SUCCESS_RADIUS_M)  # 4 cm, obs units
    arrive = first + (int(near[0]) if len(near) else tg - first)
    return dict(episode=e, t_first=a + first, t_goal=a + tg, t_arrive=a + arrive, cube_move_m=move / 10)


# ----------------------------------------------------------------------------------------------
# Notebook 04: refinement and landscapes
# ----------------------------------------------------------------------------------------------
class PCA2:
    """A 2-D PCA fitted on encoded dataset states (the manifold the projector should keep plans on)."""

    def __init__(self, z: np.ndarray):
        self.mean = z.mean(0)
        _, sv, vt = np.linalg.svd(z - self.mean, full_matrices=False)
        self.components, self.explained = vt[:2], sv[:2] ** 2 / (sv ** 2).sum()   # (2, D), (2,)

    def __call__(self, z) -> np.ndarray:
        """(..., D) -> (..., 2)."""
        return (np.asarray(z) - self.mean) @ self.components.T


def manifold_distance(z: np.ndarray, z_data: np.ndarray, max_data: int = 4000, seed: int = 0) -> np.ndarray:
    """Distance from each latent (M, D) to its nearest encoded dataset state -> (M,)."""
    rng = np.random.default_rng(seed)
    if len(z_data) > max_data:
        z_data = z_data[rng.choice(len(z_data), max_data, replace=False)]
    ref, q = torch.as_tensor(z_data).float(), torch.as_tensor(np.asarray(z).reshape(-1, z_data.shape[1])).float()
    return torch.cat([torch.cdist(q[i:i + 2048], ref).min(1).values for i in range(0, len(q), 2048)]).numpy()


def plot_energy_descent(energies: np.ndarray, chosen: int, ax=None):
    """Energy of every candidate before and after each refinement step, energies (T+1, B)."""
    ax = ax or plt.subplots(figsize=(5.5, 4))[1]
    t = np.arange(len(energies))
    ax.plot(t, energies, c="tab:blue", alpha=0.08, lw=1)
    ax.plot(t, np.median(energies, 1), "-o", c="k", lw=2, label="median over candidates")
    ax.plot(t, energies[:, chosen], "-o", c="tab:red", lw=2, label="chosen plan")
    ax.set(xticks=t, xlabel="refinement step t", ylabel="energy E(z$^{(t)}$) (a.u.)", title="does descent lower the energy?")
    ax.legend()
    return ax


def plot_refinement_pca(latents: list, z_past, chosen: int, top, pca: PCA2, z_data: np.ndarray, z_goal=None,
                        steps=None, max_points: int = 4000, seed: int = 0):
    """Candidates' latents (B*H points; top-K and chosen as paths) over the encoded dataset states,
    in the data's first two principal components, at refinement steps ``steps`` (default 0, 1, T/2, T).

    ``latents``: T+1 arrays (B, H, D); ``z_past`` (P, D); ``top`` (K,) candidate indices.
    """
    T = len(latents) - 1
    steps = sorted({0, min(1, T), T // 2, T}) if steps is None else steps
    rng = np.random.default_rng(seed)
    fig, axes = plt.subplots(1, len(steps), figsize=(4.4 * len(steps), 4.4), sharex=True, sharey=True)
    axes = np.atleast_1d(axes)
    d2 = pca(z_data[rng.choice(len(z_data), min(len(z_data), max_points), replace=False)])
    for ax, t in zip(axes, steps):
        z = np.asarray(latents[t])                                                          # (B, H, D)
        flat = z.reshape(-1, z.shape[-1])
        pts = pca(flat[rng.choice(len(flat), min(len(flat), max_points), replace=False)])
        ax.scatter(*d2.T, s=3, c="0.75", label="encoded dataset states f(s)", rasterized=True)
        ax.scatter(*pts.T, s=3, c="tab:blue", alpha=0.25, label="all candidates' latents", rasterized=True)
        for j, k in enumerate([k for k in np.asarray(top) if k != chosen]):
            ax.plot(*pca(z[k]).T, c="tab:orange", lw=1, alpha=0.8, label="other top-K" if j == 0 else None)
        ax.plot(*pca(z[chosen]).T, "-o", c="tab:red", ms=3, lw=1.8, label="chosen plan")
        ax.plot(*pca(np.asarray(z_past)).T, "s", c="k", ms=6, label="z_past")
        if z_goal is not None:
            ax.plot(*pca(np.asarray(z_goal)).T, "*", c="gold", mec="k", ms=16, label="f(s_g)")
        name = "z$^{(0)}$ ~ N(0, I)" if t == 0 else f"z$^{{({t})}}$ after {t} step(s) of Eq. (1)"
        ax.set_title(f"{name}\nmean distance to nearest data latent {manifold_distance(flat, z_data).mean():.2f}")
        ax.set_xlabel(f"PC 1 ({100 * pca.explained[0]:.0f}% of data variance)")
    axes[0].set_ylabel(f"PC 2 ({100 * pca.explained[1]:.0f}%)")
    h, l = axes[-1].get_legend_handles_labels()
    fig.legend(h, l, loc="lower center", ncol=len(l), markerscale=2, bbox_to_anchor=(0.5, 0.0))
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


def plan_to_states(z_plan: np.ndarray, z_data: np.ndarray, obs_data: np.ndarray, exclude=None) -> dict:
    """A plan's latents made physical by their nearest encoded dataset state (no decoder is trained).

    ``z_plan (H, D)``, ``z_data (N, D) = f(norm(obs_data))``, ``obs_data (N, S)`` raw states;
    ``exclude (first, end)``: rows never matched (the episode the start and goal come from, so that
    the mapping cannot copy the demonstrator's own path). Returns ``index (H,)`` rows of ``obs_data``,
    ``obs (H, S)`` those states and ``dist (H,)`` the latent distance to them (compare it with the true
    future's, mapped the same way: a plan latent much farther than that has no close real state).
    """
    zp, zd = torch.as_tensor(np.asarray(z_plan, np.float32)), torch.as_tensor(np.asarray(z_data, np.float32))
    d = torch.cdist(zp, zd)                                                                 # (H, N)
    if exclude is not None:
        d[:, int(exclude[0]):int(exclude[1])] = float("inf")
    dist, index = d.min(1)                                                                  # (H,), (H,)
    return dict(index=index.numpy(), obs=np.asarray(obs_data)[index.numpy()], dist=dist.numpy())


def plot_plan_on_table(plan_states: dict, actual: np.ndarray, goal_obs: np.ndarray, stride: int, title: str = ""):
    """The chosen plan as the nearest dataset states of its latents (cube and effector, top view and
    cube height), beside the path the demonstrator actually took from the same start, ``actual (L, S)``."""
    from .plots import part_xyz_m

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.6), gridspec_kw=dict(width_ratios=[1.1, 1]))
    cube_p, eff_p = part_xyz_m(plan_states["obs"]), part_xyz_m(plan_states["obs"], "effector")   # (H, 3)
    cube_a, eff_a = part_xyz_m(actual), part_xyz_m(actual, "effector")                            # (L, 3)
    g = part_xyz_m(goal_obs)
    a1.plot(cube_a[:, 0], cube_a[:, 1], "-", c="k", lw=2, label="cube, as the demonstrator moved it")
    a1.plot(eff_a[:, 0], eff_a[:, 1], ":", c="k", lw=1.2, label="effector, demonstrator")
    a1.plot(cube_p[:, 0], cube_p[:, 1], "-o", c="tab:red", ms=4, lw=1.5, label="cube, the plan (nearest states)")
    a1.plot(eff_p[:, 0], eff_p[:, 1], ":o", c="tab:orange", ms=3, lw=1, label="effector, the plan")
    a1.plot(*cube_a[0, :2], "ks", ms=8, label="start")
    a1.plot(*g[:2], "*", c="gold", mec="k", ms=18, label="goal s_g (cube)")
    a1.set(xlabel="x (m)", ylabel="y (m)", title=title or "the chosen plan on the table (top view)")
    a1.set_aspect("equal", adjustable="datalim")
    a1.legend(fontsize=7)
    t_plan = stride * np.arange(1, len(cube_p) + 1)                                       # env steps ahead
    a2.plot(np.arange(len(cube_a)), 100 * cube_a[:, 2], c="k", lw=2, label="cube height, demonstrator")
    a2.plot(t_plan, 100 * cube_p[:, 2], "-o", c="tab:red", ms=4, label="cube height, the plan")
    a2.set(xlabel="env steps after the start", ylabel="cube height z (cm)", title="cube height over time")
    a2.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _readable_ylim(en: np.ndarray):
    """y limits that keep the low end of an energy cloud readable when a few candidates are far above."""
    lo_e, q98 = float(np.min(en)), float(np.quantile(en, 0.98))
    if np.max(en) > q98 + 0.5 * (q98 - lo_e):
        return lo_e - 0.05 * (q98 - lo_e), q98 + 0.15 * (q98 - lo_e)
    span = float(np.max(en)) - lo_e
    return lo_e - 0.05 * span, float(np.max(en)) + 0.05 * span


def plot_landscape(plan, cfg, env: int = 0, ax=None, title: str | None = None, lam_true=None, legend=True,
                   ylim=None):
    """Paper Fig. 3 (right, bottom row): final energy against lambda for all B candidates of env ``env``
    of a ``Plan``; the top-K circled, the chosen plan a star; top axis: lambda in env steps as the run's
    config ``cfg`` (a ``PaDConfig``) drew goals in its last phase (``lambda_to_steps``).
    ``ylim``: shared limits (default: this env's readable range)."""
    ax = ax or plt.subplots(figsize=(5.5, 4))[1]
    lam, en = plan.lam[env].numpy(), plan.energy[env].numpy()
    top, ch = plan.top_k[env].numpy(), int(plan.chosen[env])
    ax.scatter(lam, en, s=10, c="tab:blue", alpha=0.45, label=f"all {len(lam)} candidates")
    ax.set_ylim(*(ylim or _readable_ylim(en)))
    ax.scatter(lam[top], en[top], s=40, facecolor="none", edgecolor="tab:orange", lw=1.8, label=f"top-{len(top)}")
    ax.scatter(lam[ch], en[ch], s=200, marker="*", c="tab:red", edgecolor="k", zorder=5, label="chosen")
    if lam_true is not None:
        ax.axvline(float(np.clip(lam_true, 0, 1)), ls="--", c="k", lw=1, label="λ of the demonstrator's time to goal")
    ax.set(xlim=(-0.02, 1.02), xlabel="λ (normalised time-to-reach)", ylabel="final energy E (a.u.)")
    sec = ax.secondary_xaxis("top", functions=(lambda l: lambda_to_steps(l, cfg), lambda st: steps_to_lambda(st, cfg)))
    sec.set_xlabel("goal distance in training (env steps)")
    if title:
        ax.set_title(title)
    if legend:
        ax.legend(fontsize=8)
    return ax


def landscape_sweep(planner, states: States, segment: dict, n_starts: int = 5):
    """Plans from ``n_starts`` rows along ``segment`` towards its fixed goal, in ONE batched call (E = starts).

    Returns ``(plan, starts (E,) rows, steps_left (E,))`` (steps the demonstrator still needed).
    """
    from .planner import pad_past

    s, P = planner.model.cfg.stride, planner.model.cfg.max_past
    starts = np.unique(np.round(np.linspace(segment["t_first"], max(segment["t_first"], segment["t_arrive"] - s),
                                            n_starts)).astype(int))
    first = int(states.bounds[segment["episode"], 0])
    pasts = torch.cat([pad_past(torch.as_tensor(past_window(states.obs, int(t), s, P, first))[None], P)
                       for t in starts])                                                   # (E, P_max, S)
    goal = torch.as_tensor(states.obs[segment["t_goal"]])[None].expand(len(starts), -1)   # (E, S)
    return planner.plan(pasts, goal, record=False), starts, segment["t_arrive"] - starts


def plot_landscape_sweep(plan, cfg, steps_left, ncols: int = 3):
    """One landscape per start (fixed goal) on a grid with a shared energy axis, then the top-K and
    chosen lambda against the steps left (``cfg``: the run's ``PaDConfig``)."""
    E = len(steps_left)
    nrows = -(-(E + 1) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.4 * ncols, 3.9 * nrows), squeeze=False)
    axes = axes.ravel()
    lims = np.array([_readable_ylim(plan.energy[i].numpy()) for i in range(E)])            # (E, 2)
    ylim = (lims[:, 0].min(), lims[:, 1].max())                                             # one scale for all
    for i in range(E):
        plot_landscape(plan, cfg, env=i, ax=axes[i], lam_true=float(steps_to_lambda(steps_left[i], cfg)),
                       title=f"{steps_left[i]} env steps to the goal", legend=(i == 0), ylim=ylim)
        if i % ncols:
            axes[i].set_ylabel("")
    ax, d = axes[E], np.asarray(steps_left)
    lam = plan.lam.numpy()
    top_lam = np.take_along_axis(lam, plan.top_k.numpy(), 1)                               # (E, K)
    ax.plot(np.repeat(d, top_lam.shape[1]), top_lam.reshape(-1), "o", mfc="none", c="tab:orange", label="top-K λ")
    ax.plot(d, lam[np.arange(E), plan.chosen.numpy()], "*-", c="tab:red", ms=13, mec="k", label="chosen λ")
    dd = np.linspace(0, max(d.max(), 1), 100)
    ax.plot(dd, np.clip(steps_to_lambda(dd, cfg), 0, 1), "--", c="k", label="λ matching the steps left")
    ax.set(xlabel="env steps the demonstrator still needed", ylabel="λ", ylim=(-0.05, 1.05),
           title="λ as the goal comes nearer")
    ax.legend(fontsize=8)
    for extra in axes[E + 1:]:
        extra.set_visible(False)
    fig.tight_layout()
    return fig


# ----------------------------------------------------------------------------------------------
# Notebook 05: inverse dynamics and the closed loop
# ----------------------------------------------------------------------------------------------
@torch.no_grad()
def idm_check(planner, states: States) -> dict:
    """a = g(z_t, z_{t+s}) on encoded held-out pairs against the s actions the dataset took after s_t (Sec. 4.5).

    Returns per-dimension ``mse``, ``var`` (the MSE of always predicting the mean action), ``r2``,
    and ``rows``, ``pred``, ``true`` (M, s, A) for plotting.
    """
    s = planner.model.cfg.stride
    z = torch.as_tensor(encode(planner, states.obs)).to(planner.device)                   # (N, D)
    rows = np.concatenate([np.arange(a, b - s) for a, b in states.bounds])                 # t and t+s in one episode
    pred = planner.idm(z[rows], z[rows + s]).clamp(-1, 1).cpu().numpy()                   # (M, s, A)
    true = states.actions[rows[:, None] + np.arange(s)[None]]                             # (M, s, A)
    mse = ((pred - true) ** 2).reshape(-1, true.shape[-1]).mean(0)
    var = true.reshape(-1, true.shape[-1]).var(0)
    return dict(rows=rows, pred=pred, true=true, mse=mse, var=var, r2=1 - mse / np.maximum(var, 1e-12), stride=s)


def plot_idm(check: dict, length: int = 120):
    """Dataset actions against g's decoding over the first ``length`` env steps of the first episode."""
    s, rows = check["stride"], check["rows"]
    k = np.flatnonzero((rows < rows[0] + length) & ((rows - rows[0]) % s == 0))           # back-to-back pairs
    t = (rows[k][:, None] + np.arange(s)[None]).reshape(-1)                                # (M * s,)
    pred, true = check["pred"][k].reshape(len(t), -1), check["true"][k].reshape(len(t), -1)
    fig, axes = plt.subplots(len(ACTION_NAMES), 1, figsize=(10, 7), sharex=True)
    for i, ax in enumerate(axes):
        ax.plot(t, true[:, i], c="k", lw=1.2, label="dataset action")
        ax.plot(t, pred[:, i], c="tab:red", lw=1.2, alpha=0.8, label="g(z$_t$, z$_{t+s}$)")
        ax.set(ylabel=f"{ACTION_NAMES[i]}\n(R² {check['r2'][i]:.2f})", ylim=(-1.1, 1.1))
    axes[0].legend(loc="upper right", ncol=2)
    axes[0].set_title("inverse dynamics on held-out dataset transitions (actions in [-1, 1])")
    axes[-1].set_xlabel("dataset row (env step)")
    fig.tight_layout()
    return fig


def plot_decoded_plan(actions: np.ndarray, executed: int, stride: int, ax=None):
    """The actions g decodes along a whole plan (H*s, A); only the first ``executed`` are run."""
    ax = ax or plt.subplots(figsize=(10, 3.6))[1]
    for i, name in enumerate(ACTION_NAMES):
        ax.plot(actions[:, i], lw=1.4, label=name)
    ax.axvspan(-0.5, executed - 0.5, color="gold", alpha=0.35, label=f"executed before replanning (N·s = {executed})")
    for k in range(0, len(actions) + 1, stride):
        ax.axvline(k - 0.5, c="0.85", lw=0.6, zorder=0)
    ax.set(xlim=(-0.5, len(actions) - 0.5), ylim=(-1.05, 1.05), ylabel="action ([-1, 1])",
           xlabel="env step of the plan (thin lines: one planned latent every s steps)",
           title="g decodes every planned transition; the agent runs only the first N of them")
    ax.legend(ncol=3, fontsize=8, loc="lower right")
    return ax


def plot_lambda_over_episode(plan_steps, lam_chosen, length: int, cfg, success: bool, ax=None):
    """Paper Fig. 3 (left): the chosen lambda of each planning call against the env steps that remained
    until the episode ended, beside the lambda that many steps would mean in training (``cfg``: the
    run's ``PaDConfig``, ``steps_to_lambda``)."""
    ax = ax or plt.subplots(figsize=(8, 4))[1]
    left = length - np.asarray(plan_steps)
    ax.plot(left, lam_chosen, "o-", c="tab:red", ms=4, lw=1.2, label="chosen λ at each planning call")
    dd = np.linspace(0, max(left.max(), 1), 100)
    ax.plot(dd, np.clip(steps_to_lambda(dd, cfg), 0, 1), "--", c="k", label="λ matching the steps left (clipped)")
    ax.invert_xaxis()                                                                      # time runs left to right
    ax.set(xlabel="env steps left until the episode ended", ylabel="λ", ylim=(-0.03, 1.03),
           title=f"one episode: {'success' if success else 'failure'} after {length} steps")
    ax.legend(fontsize=8)
    return ax


def filmed_cases(data_dir) -> list[dict]:
    """A success and a failure of each shipped model among its filmed episodes (``videos/<kind>/task<k>.mp4``,
    the first protocol episode of each task, described by ``results/videos_<kind>.json``).

    Each case: ``kind, task, path, success, length, final_cm`` (cube-goal distance at the end) and, for a
    failure, ``end``: its end state as ``results.failures`` counts it (lifted the cube or not, holding it
    at the end or not); None for a success. A model with no filmed failure (or success) gives one case."""
    from .results import failures

    out = []
    for kind in KINDS:
        desc = Path(data_dir) / "results" / f"videos_{kind}.json"
        if not desc.exists():
            continue
        eps = [(int(t), v["episodes"][0]) for t, v in json.loads(desc.read_text())["per_task"].items()]
        for want in (True, False):
            task, ep = next(((t, e) for t, e in eps if bool(e["success"]) == want), (None, None))
            if ep is None:
                continue
            end = None
            if not want:
                f = failures({"per_task": {str(task): {"episodes": [ep]}}})
                end = (("lifted the cube" if f["lifted"] else "never lifted the cube") + ", "
                       + ("still holding it" if f["holding"] else "not holding it") + " at the end")
            out.append(dict(kind=kind, task=task, path=Path(data_dir) / "videos" / kind / f"task{task}.mp4",
                            success=want, length=int(ep["length"]), final_cm=10 * float(ep["final_dist"]), end=end))
    return out


def lambda_vs_steps_left(result: dict) -> dict:
    """Paper Fig. 3 (left) in closed loop, over every successful episode of a protocol read: the
    chosen lambda of each planning call against the env steps left until success. The paper's
    "lambda decreases as the goal nears" predicts a positive rank correlation.

    Returns the pooled Spearman rho (scipy) with its p-value and number of (lambda, steps) pairs,
    and the number of episodes (with 3 or more calls) whose own rho is positive."""
    from scipy.stats import spearmanr

    pairs, per_episode = [], []
    for task in result["per_task"].values():
        for ep in task["episodes"]:
            if not ep["success"] or "lambda_chosen" not in ep:
                continue
            left = [ep["length"] - t for t, _ in ep["lambda_chosen"]]
            lam = [l for _, l in ep["lambda_chosen"]]
            pairs += list(zip(left, lam))
            if len(lam) >= 3 and len(set(lam)) > 1:
                per_episode.append(spearmanr(left, lam).statistic)
    if len(pairs) < 3:
        raise ValueError("no lambda traces in this result: read it again with this version's evaluator")
    left, lam = np.array(pairs).T
    rho = spearmanr(left, lam)
    return dict(rho=float(rho.statistic), p=float(rho.pvalue), pairs=len(pairs), left=left, lam=lam,
                episodes=len(per_episode), episodes_positive=int(np.sum(np.array(per_episode) > 0)))


def plot_lambda_vs_steps_left(stats: dict, cfg, ax=None, title: str = ""):
    """The pooled pairs of ``lambda_vs_steps_left``, with the lambda that many steps would mean in training
    (``cfg``: the run's ``PaDConfig``, ``steps_to_lambda``)."""
    ax = ax or plt.subplots(figsize=(7, 4))[1]
    ax.scatter(stats["left"], stats["lam"], s=6, alpha=0.3, label="chosen λ at a planning call")
    dd = np.linspace(0, stats["left"].max(), 100)
    ax.plot(dd, np.clip(steps_to_lambda(dd, cfg), 0, 1), "--", c="k", label="λ matching the steps left")
    ax.invert_xaxis()
    ax.set(xlabel="env steps left until success", ylabel="chosen λ", ylim=(-0.03, 1.03),
           title=f"{title} Spearman ρ = {stats['rho']:+.2f} over {stats['pairs']} calls")
    ax.legend(fontsize=8)
    return ax


# ----------------------------------------------------------------------------------------------
# Results: success per task (Tables 1, 2) and episode lengths (Table 3, Fig. 5)
# ----------------------------------------------------------------------------------------------
def wilson(k: int, n: int, z: float = 1.96) -> tuple:
    """Wilson 95% interval of a success rate k/n -> (low, high)."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    c, h = (p + z * z / (2 * n)) / (1 + z * z / n), z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, c - h), min(1.0, c + h)


def plot_success_bars(results: dict, ax=None):
    """Per-task and overall success of each ``{label: result}`` (evaluate's dict) with Wilson 95%
    intervals; the paper's PaD (Tables 1, 2) as diamonds."""
    ax = ax or plt.subplots(figsize=(10, 4.2))[1]
    x, width = np.arange(len(TASK_IDS) + 1), 0.8 / max(len(results), 1)
    for i, (label, res) in enumerate(results.items()):
        kind = kind_of(res["env"])
        counts = [(sum(e["success"] for e in t["episodes"]), len(t["episodes"])) for t in res["per_task"].values()]
        counts.append(tuple(map(sum, zip(*counts))))                                       # overall: pooled
        rate = np.array([k / n for k, n in counts])
        ci = np.array([wilson(k, n) for k, n in counts])                                   # (6, 2)
        pos = x[[*(TASK_IDS.index(int(t)) for t in res["per_task"]), -1]] + (i - (len(results) - 1) / 2) * width
        ax.bar(pos, 100 * rate, width, color=COLORS[kind], alpha=1.0 if i % 2 == 0 else 0.55, label=label,
               yerr=100 * np.abs(np.stack([rate - ci[:, 0], ci[:, 1] - rate])), capsize=3)
        ax.plot(x + (i - (len(results) - 1) / 2) * width, PAPER_PAD[kind][:, 0], "D", c="k", ms=6,
                label="PaD paper (8 seeds, published)" if i == 0 else None)
    ax.set_xticks(x, [f"task {k}" for k in TASK_IDS] + ["overall"])
    ax.set(ylabel="success rate (%)", ylim=(0, 105), title="closed-loop success per task (bars: Wilson 95% intervals)")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return ax


def plot_episode_lengths(results: dict, ax=None):
    """Paper Fig. 5: lengths of successful episodes, tasks pooled, ``{kind: result}``, as outlines (no
    blended colours); solid: our mean, dashed: the paper's (Table 3)."""
    ax = ax or plt.subplots(figsize=(8, 4.2))[1]
    for kind, res in results.items():
        lengths = [l for t in res["per_task"].values() for l in t["lengths_success"]]
        ax.hist(lengths, bins=np.arange(0, 205, 10), color=COLORS[kind], histtype="step", lw=2,
                label=f"ours, {kind} ({len(lengths)} successes)")
        ax.axvline(np.mean(lengths), ls="-", c=COLORS[kind], lw=1.5, label=f"ours, {kind} mean {np.mean(lengths):.0f}")
        ax.axvline(PAPER_STEPS[kind][-1, 0], ls="--", c=COLORS[kind], lw=1.5,
                   label=f"PaD-{kind}, paper mean {PAPER_STEPS[kind][-1, 0]}")
    ax.set(xlim=(0, 200), xlabel="episode length (env steps, successful episodes)", ylabel="episodes",
           title="episode-length distributions (paper Fig. 5)")
    ax.legend(fontsize=8)
    return ax


# ----------------------------------------------------------------------------------------------
# make figures: the README's PNGs
# ----------------------------------------------------------------------------------------------
def _result(data: Path, kind: str) -> dict | None:
    """The shipped read of ``kind``, if it exists and is the protocol's read (else None, saying why)."""
    from .results import named_checkpoint, read_problems, shipped_read

    path = shipped_read(kind, root=data)
    if not path.exists():
        return None
    res = json.loads(path.read_text())
    problems = read_problems(res, seed=0, checkpoint=named_checkpoint(res, data))
    if problems:
        print(f"left out {path}: {'; '.join(problems)}")
        return None
    return res


def fig_loop(data: Path = None):
    """PaD's training (Alg. 1) and planning (Alg. 2) loops, sharing one refinement step (Eq. 1). Reads no file."""
    from matplotlib.patches import FancyBboxPatch

    fig, ax = plt.subplots(figsize=(12, 4.6))
    ax.set(xlim=(0, 12), ylim=(0, 4.6))
    ax.axis("off")

    def box(x, y, text, color, w=1.9, h=0.95):
        ax.add_patch(FancyBboxPatch((x - w / 2, y - h / 2), w, h, boxstyle="round,pad=0.05", fc=color, ec="k", lw=1))
        ax.text(x, y, text, ha="center", va="center", fontsize=8.5)

    def arrow(x0, y0, x1, y1, text=None, ha="center"):
        ax.annotate("", xy=(x1, y1), xytext=(x0, y0), arrowprops=dict(arrowstyle="->", lw=1.3))
        if text:
            dx = {"right": -0.1, "left": 0.1, "center": 0.0}[ha]
            ax.text((x0 + x1) / 2 + dx, (y0 + y1) / 2, text, ha=ha, va="center", fontsize=7.5)

    train, plan, shared = "#dbe9f6", "#fde3c8", "#d9f0d3"
    ax.text(0.1, 4.35, "training, Alg. 1 (every update)", fontsize=10, weight="bold", color="tab:blue")
    ax.text(0.1, 0.0, "planning, Alg. 2 (every N planned transitions)", fontsize=10, weight="bold", color="tab:orange")
    top, bot, mid = 3.6, 1.1, 2.35
    box(1.1, top, "a data window:\npast, future,\nhindsight goal, λ", train)
    box(3.5, top, "z_clean = sg(f(future))\nz⁰ = √β z_clean\n+ √(1−β) ε", train)
    box(6.0, mid, "T steps of Eq. (1), one function\n(refine_step) for both loops:\nz ← p(z − η ∇_z E),\nz detached between steps",
        shared, w=2.5, h=1.25)
    box(8.6, top, r"loss = $\sum_t$ smooth-L1" "\n" r"$(z^t, z_{clean})$", train)
    box(10.9, top, r"backward through $\nabla_z E$" "\n" "(second order):\nupdate f, E, p, η", train)
    box(1.1, bot, "observe s_past;\ngoal s_g", plan)
    box(3.5, bot, "B candidates:\nz⁰ ~ N(0, I),\nλ ~ U(0, 1)", plan)
    box(8.6, bot, "keep the K lowest E;\npick one, logits −λ", plan)
    box(10.9, bot, "g decodes the first\nN transitions;\nthe env executes them", plan)
    arrow(2.1, top, 2.5, top)
    arrow(4.5, top - 0.5, 4.85, mid + 0.4, "z⁰ (corrupted)", ha="right")
    arrow(7.15, mid + 0.4, 7.6, top - 0.5, r"$z^1 \dots z^T$", ha="left")
    arrow(9.6, top, 9.9, top)
    arrow(2.1, bot, 2.5, bot)
    arrow(4.5, bot + 0.5, 4.85, mid - 0.4, "z⁰ (noise), λ", ha="right")
    arrow(7.15, mid - 0.4, 7.6, bot + 0.5, r"$z^T$ and $E(z^T)$", ha="left")
    arrow(9.6, bot, 9.9, bot)
    ax.annotate("", xy=(1.1, bot - 0.52), xytext=(10.9, bot - 0.52), arrowprops=dict(arrowstyle="->", lw=1.1, ls="--"))
    ax.text(6.0, bot - 0.47, "replan from the new state", ha="center", va="bottom", fontsize=7.5)
    return fig, "PaD's training and planning loops"


def fig_success(data: Path):
    results = {f"ours, {k}, eval seed 0": r for k in KINDS if (r := _result(data, k)) is not None}
    if not results:
        return None, f"no {data}/results/*-evalseed0.json"
    fig, ax = plt.subplots(figsize=(11, 4.2))
    plot_success_bars(results, ax=ax)
    fig.tight_layout()
    return fig, ", ".join(results)


def fig_lengths(data: Path):
    results = {k: r for k in KINDS if (r := _result(data, k)) is not None}
    if not results:
        return None, f"no {data}/results/*-evalseed0.json"
    fig, ax = plt.subplots(figsize=(7, 4))
    plot_episode_lengths(results, ax=ax)
    fig.tight_layout()
    return fig, "successful episode lengths"


def fig_training_curves(data: Path):
    from .plots import plot_training_logs, read_log

    logs = {k: read_log(p) for k in KINDS if (p := data / "checkpoints" / f"pad_cpu_cube-single-{k}.log.jsonl").exists()}
    logs = {k: v for k, v in logs.items() if v}
    if not logs:
        return None, f"no training log in {data}/checkpoints/"
    return plot_training_logs(logs), f"logs of {', '.join(logs)}"


def plot_training_curve(log_path, train_cfg, title: str = ""):
    """One run's learning curve: the last refinement step's smooth-L1 (Alg. 1 line 12, on the logged
    batch, with the phase's loss weights) and the learning rate, with the recipe's phase boundaries."""
    from .plots import read_log

    rows = read_log(log_path)
    step = np.array([r["step"] for r in rows])
    last = max((k for k in rows[-1] if k.startswith("loss_step")), key=lambda k: int(k[len("loss_step"):]))
    fig, (ax_l, ax_r) = plt.subplots(1, 2, figsize=(12, 3.8))
    ax_l.plot(step, [r[last] for r in rows], lw=0.8)
    ax_l.set(yscale="log", xlabel="update", ylabel=f"{last} (weighted as in training)", title=title)
    ax_r.plot(step, [r["lr"] for r in rows], lw=1.0)
    ax_r.set(yscale="log", xlabel="update", ylabel="learning rate", title="schedule (cosine per phase)")
    for end in np.cumsum([ph.steps for ph in train_cfg.phases])[:-1]:
        for ax in (ax_l, ax_r):
            ax.axvline(end, color="0.6", ls="--", lw=0.8)
    fig.tight_layout()
    return fig


def record_episode(agent, env_name: str, task: int, seed: int, render_every: int = 20) -> dict:
    """One closed-loop episode of a ``BatchAgent`` (E = 1): ``frames`` (goal | scene, every ``render_every``
    steps and the last), and ``plan_steps``, ``lam`` (the chosen lambda) of every planning call."""
    from .envs import make_eval_env
    from .video import side_by_side

    env = make_eval_env(env_name, render=True)
    obs, info = env.reset(seed=seed, options=dict(task_id=task, render_goal=True))
    goal_frame, out = info["goal_rendered"], dict(frames={}, plan_steps=[], lam=[])
    agent.reset(info["goal"][None])
    t, done = 0, False
    while not done:
        if t % render_every == 0:
            out["frames"][t] = side_by_side(goal_frame, env.render())
        action = agent.act(obs[None])[0]
        if agent.replanned:                                                                # a new plan at this step
            plan = agent.last_plan
            out["plan_steps"].append(t)
            out["lam"].append(float(plan.lam[0, plan.chosen[0]]))
        obs, _, terminated, truncated, info = env.step(action)
        t, done = t + 1, terminated or truncated
    out["frames"][t] = side_by_side(goal_frame, env.render())
    env.close()
    return dict(out, length=t, success=bool(info["success"]))


def fig_rollout(data: Path, task: int | None = None, seed: int = 0):
    """One filmed episode of the play checkpoint: a strip of frames, and the lambda of each planning call."""
    from .agent import load_batch_agent
    from .checkpoint import config_of, load_raw
    from .evaluate import episode_seed

    path = data / "checkpoints" / "pad_cpu_cube-single-play.pt"
    if not path.exists():
        return None, f"no {path}"
    res = _result(data, "play")
    if task is None:  # the task with the best measured success
        task = int(max(res["per_task"], key=lambda k: res["per_task"][k]["success_rate"])) if res else 1
    agent = load_batch_agent(path, seed=seed)
    ep = record_episode(agent, "cube-single-play-v0", task, episode_seed(seed, task, 0))
    steps = sorted(ep["frames"])
    steps = [steps[i] for i in np.unique(np.linspace(0, len(steps) - 1, 6).round().astype(int))]
    strip, axes = plt.subplots(1, len(steps), figsize=(3.4 * len(steps), 2.0))
    for ax, t in zip(axes, steps):
        ax.imshow(ep["frames"][t])
        ax.set_title(f"step {t}", fontsize=9)
        ax.axis("off")
    pc, outcome = agent.planner.cfg, f"{'success' if ep['success'] else 'failure'} after {ep['length']} steps"
    strip.suptitle(f"PaD-play ({load_raw(path)['step']:,} updates; B = {pc.num_candidates}, T = {pc.refine_steps}), "
                   f"task {task}, goal left, scene right: {outcome}", fontsize=10)
    strip.tight_layout()
    ax = plot_lambda_over_episode(ep["plan_steps"], ep["lam"], ep["length"], config_of(load_raw(path)), ep["success"])
    ax.set_title(f"PaD-play, task {task} ({outcome}): the chosen λ of each planning call (paper Fig. 3, left)")
    lam = ax.figure
    return {"rollout_strip.png": strip, "lambda_over_episode.png": lam}, f"task {task}, {outcome}"


# Success against training time (README, notebook 06): method -> the stem of its curve files,
# data/results/STEM-seedN-curveset.json, all on the same 400-episode play split and machine.
LEARNING = {"PaD (lecture-play)": "lecture-play", "GCIQL": "gciql-400ep-play", "GCBC": "gcbc-400ep-play"}


def plot_success_against_time(curves: dict, axes=None):
    """Curve-set success against training minutes (left) and updates (right): one line per method,
    the mean over its training seeds, a band of one std where there are several. ``curves``: method ->
    ``pad_mini.curve.curves`` output."""
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(12, 4), sharey=True)
    for i, (name, c) in enumerate(curves.items()):
        color, mean = f"C{i}", 100 * c["success"].mean(0)          # (K,)
        label = f"{name} ({c['seeds']} seed{'s' if c['seeds'] > 1 else ''})"
        for ax, x in ((axes[0], c["minutes"].mean(0)), (axes[1], c["step"])):
            ax.plot(x, mean, "o-", color=color, label=label, ms=4)
            if c["seeds"] > 1:
                sd = 100 * c["success"].std(0)
                ax.fill_between(x, mean - sd, mean + sd, color=color, alpha=0.2, lw=0)
    axes[0].set(xlabel="training wall time (min)", ylabel="success on the curve set (%)", ylim=(0, 100))
    axes[1].set(xlabel="gradient updates", xscale="log")
    axes[0].legend(loc="upper left")
    for ax in axes:
        ax.grid(alpha=0.3)
    return axes


def fig_success_against_time(data: Path):
    from .curve import curves

    found = {name: sorted((data / "results").glob(f"{stem}-seed*-curveset.json")) for name, stem in LEARNING.items()}
    found = {name: curves(paths) for name, paths in found.items() if paths}
    if not found:
        return None, f"no {data}/results/*-curveset.json"
    fig, axes = plt.subplots(1, 2, figsize=(12, 4), sharey=True)
    plot_success_against_time(found, axes)
    fig.tight_layout()
    return fig, ", ".join(found)


FIGURES = {"pad_loop.png": fig_loop, "success_per_task.png": fig_success,
           "success_against_time.png": fig_success_against_time, "training_curves.png": fig_training_curves,
           "episode_lengths.png": fig_lengths, "rollout_strip.png": fig_rollout}  # the last also draws
# lambda_over_episode.png, from the same episode


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pad_mini.figures", description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, default=Path("data"), help="the data folder (default: ./data)")
    ap.add_argument("--out", type=Path, default=None, help="where the PNGs go (default: DATA/figures)")
    ap.add_argument("--no-rollout", action="store_true", help="skip the rendered rollout (about a minute)")
    ap.add_argument("--task", type=int, default=None, help="task of the rollout (default: best measured)")
    args = ap.parse_args(argv)
    out = args.out or args.data / "figures"
    from .checks import check_out_dir

    try:
        if not args.data.is_dir():
            raise ValueError(f"--data {args.data} is not a folder (the one holding checkpoints/ and results/)")
        if args.task is not None and args.task not in TASK_IDS:
            raise ValueError(f"--task {args.task} is not a cube-single task: choose one of {list(TASK_IDS)}")
        check_out_dir(out)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    plt.switch_backend("Agg")
    style()
    out.mkdir(parents=True, exist_ok=True)
    written = 0
    for name, make in FIGURES.items():
        if name == "rollout_strip.png" and args.no_rollout:
            continue
        figs, note = make(args.data, args.task) if name == "rollout_strip.png" else make(args.data)
        if figs is None:
            print(f"skipped {name}: {note}")
            continue
        for fname, fig in (figs.items() if isinstance(figs, dict) else [(name, figs)]):
            fig.savefig(out / fname, dpi=110, bbox_inches="tight")
            plt.close(fig)
            written += 1
            print(f"wrote {out / fname} ({note})")
    print(f"{written} figure(s) written to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
