"""Figures of planning (notebooks 04-05): refinement, energy landscapes, inverse dynamics, lambda in
closed loop, pure matplotlib on arrays and ``Plan`` fields (``lessons`` runs the planner that makes
them). The method never imports this module.

    04  lambda_to_steps, steps_to_lambda, manifold_distance, plot_energy_descent, plot_refinement_pca,
        plot_plan_on_table, plot_landscape, plot_landscape_sweep
    05  plot_idm, plot_decoded_plan, plot_lambda_over_episode
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import torch

from .draw import ACTION_NAMES, PCA2, part_xyz_m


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


# ----------------------------------------------------------------------------------------------
# 04: refinement and landscapes
# ----------------------------------------------------------------------------------------------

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


def plot_plan_on_table(plan_states: dict, actual: np.ndarray, goal_obs: np.ndarray, stride: int, title: str = ""):
    """The chosen plan as the nearest dataset states of its latents (cube and effector, top view and
    cube height), beside the path the demonstrator actually took from the same start, ``actual (L, S)``."""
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
# 05: inverse dynamics and the closed loop
# ----------------------------------------------------------------------------------------------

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
