"""Figures of the energy network and its training windows (notebooks 02-03), pure matplotlib on
arrays and configs: nothing here trains or loads a model. The method never imports this module.

    02  plot_token_layout, plot_lambda_embedding, plot_energies
    03  plot_arccos, past_length_probabilities, window_indices, plot_relabeled_window, plot_corruption_pca
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .draw import FIGSIZE, PCA2, part_xyz_m
from .layout import FPS


# ----------------------------------------------------------------------------------------------
# 02: the energy network
# ----------------------------------------------------------------------------------------------

def plot_token_layout(cfg):
    """The energy network's input sequence for a ``ModelConfig``, and its causal mask.

    Left: P_max past and H future latents, the L_tok trajectory tokens the 1-D convolution
    makes of them (time reduced by the conv strides), then the goal and lambda tokens; E is
    read at the last position. Right: the causal attention mask.
    """
    from matplotlib.patches import Rectangle

    P, H = cfg.max_past, cfg.horizon
    n_tok = P + H
    for s in cfg.conv_strides:
        n_tok = (n_tok - 1) // s + 1  # kernel 3, padding 1
    L = n_tok + 2
    fig, (ax, axm) = plt.subplots(1, 2, figsize=(14, 4.2), gridspec_kw=dict(width_ratios=[2.6, 1]))

    def row(n, y, colors, text):
        w = 1.0 / n
        for k in range(n):
            ax.add_patch(Rectangle((k * w, y), w * 0.95, 0.12, color=colors(k), ec="k", lw=0.3))
        ax.text(0, y + 0.14, text, fontsize=9, va="bottom")

    row(P + H, 0.72, lambda k: "tab:blue" if k < P else "tab:orange",
        f"{P} past latents (blue) + {H} future latents (orange, the plan being refined), each {cfg.latent_dim}-d")
    row(L, 0.30, lambda k: "0.6" if k < n_tok else ("tab:green" if k == n_tok else "tab:purple"),
        f"conv1d x2 (kernel 3, channels {cfg.latent_dim}->{cfg.conv_channels[0]}->{cfg.conv_channels[1]}, strides "
        f"{tuple(cfg.conv_strides)})\n-> {n_tok} trajectory tokens (grey), goal token (green), lambda token (purple)")
    goal = "cube part of s_g (9-d)" if cfg.goal_dims == "cube" else "s_g (28-d)"
    ax.text(0, 0.12, f"goal token = MLP({goal}); lambda token = MLP(sinusoid(lambda)); + learned positions\n"
                     f"-> causal Transformer ({cfg.n_blocks} blocks, {cfg.n_heads} heads, width {cfg.width})"
                     f" -> linear head on the last token = E", fontsize=9, va="top")
    ax.set(xlim=(-0.01, 1.01), ylim=(-0.05, 1.05), title=f"energy input: (B, L_tok + 2, W) = (B, {L}, {cfg.width})")
    ax.axis("off")
    axm.imshow(np.tril(np.ones((L, L))), cmap="Greys", vmin=0, vmax=1.4)
    axm.set(xlabel="key (token attended to)", ylabel="query (token attending)",
            title="causal mask: dark = may attend\n(last row: the lambda token, where E is read)")
    return fig


def plot_lambda_embedding(n_freqs: int, zoom: tuple[float, float] = (0.5, 0.51), samples: int = 4000):
    """The fixed sinusoidal embedding of lambda, sin/cos(pi lambda w_k), w_k log-spaced 1 ... 1000.

    Left: lambda in [0, 1]; rows whose period 2 / w_k spans fewer than 80 samples (about 10 screen
    pixels) are greyed, since drawing them would alias. Right: the same rows on a 1 %-wide
    ``zoom`` of lambda, where even the fastest (period 0.002) shows its waves.
    """
    import torch

    from .model import sinusoidal

    freqs = np.logspace(0, 3, n_freqs)                                       # (F,) as in model.sinusoidal
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6), sharey=True, layout="constrained",
                             gridspec_kw=dict(width_ratios=[1.3, 1]))
    for ax, (lo, hi) in zip(axes, ((0.0, 1.0), zoom)):
        lam = torch.linspace(lo, hi, samples, dtype=torch.float64)
        emb = sinusoidal(lam, n_freqs).numpy().T                             # (2F, samples)
        period_samples = 2.0 / freqs / ((hi - lo) / samples)                 # (F,) samples per period
        emb[np.tile(period_samples < 80, 2)] = np.nan                        # too fine to draw here
        cmap = plt.get_cmap("RdBu").copy()
        cmap.set_bad("0.85")
        im = ax.imshow(emb, aspect="auto", cmap=cmap, vmin=-1, vmax=1, interpolation="nearest",
                       extent=(lo, hi, 2 * n_freqs - 0.5, -0.5))
        ax.axhline(n_freqs - 0.5, color="k", lw=0.8)
        ax.set(xlabel="lambda", title=f"lambda in [{lo:g}, {hi:g}]" + ("" if lo == 0 and hi == 1 else " (zoom)"))
    axes[0].set_ylabel(f"dim (0-{n_freqs - 1}: sin, {n_freqs}-{2 * n_freqs - 1}: cos)\nfrequency grows downwards")
    n_grey = int((2.0 / freqs < 80 / samples).sum())
    axes[0].text(0.5, 0.02, f"grey: the {n_grey} fastest frequencies, too fine for this width (see the zoom)",
                 transform=axes[0].transAxes, ha="center", va="bottom", fontsize=8)
    fig.suptitle(r"$\sin/\cos(\pi \lambda \omega_k)$, $\omega_k$ log-spaced in [1, 1000]")
    fig.colorbar(im, ax=axes, label="value")
    return fig


def plot_energies(energies: dict, betas=None, e_beta=None, e_beta_std=None):
    """Left: histograms of E for several kinds of trajectory. Right (optional): mean E against
    the corruption level beta (1 clean, 0 pure noise)."""
    ncols = 2 if betas is not None else 1
    fig, axes = plt.subplots(1, ncols, figsize=(6.5 * ncols, 4), squeeze=False)
    ax = axes[0, 0]
    edges = np.linspace(min(np.min(v) for v in energies.values()), max(np.max(v) for v in energies.values()), 40)
    for i, (k, v) in enumerate(energies.items()):
        ax.hist(np.asarray(v), bins=edges, histtype="step", lw=1.8, color=f"C{i}", label=f"{k} (mean {np.mean(v):.2f})")
    ax.set(xlabel="energy E (arbitrary units)", ylabel="windows", title="energy of each kind of trajectory")
    ax.legend(fontsize=8)
    if betas is not None:
        ax = axes[0, 1]
        betas, e_beta = np.asarray(betas), np.asarray(e_beta)
        ax.plot(betas, e_beta, "o-", color="C1", label="corrupted future")
        if e_beta_std is not None:
            ax.fill_between(betas, e_beta - e_beta_std, e_beta + e_beta_std, color="C1", alpha=0.2,
                            label="+- 1 std over windows")
        for i, (k, v) in enumerate(energies.items()):
            if "corrupt" not in k:
                ax.axhline(np.mean(v), color=f"C{i}", ls="--", label=f"{k} (mean)")
        ax.set(xlabel="beta (1 = clean, 0 = pure noise)", ylabel="mean energy E",
               title=r"$z^0 = \sqrt{\beta}\,z + \sqrt{1-\beta}\,\epsilon$")
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


# ----------------------------------------------------------------------------------------------
# 03: training as inference
# ----------------------------------------------------------------------------------------------

def past_length_probabilities(max_past: int) -> np.ndarray:
    """P(P = k), k = 1..P_max, for P = 1 + round(r (P_max - 1)), r ~ p(r): CDF F(r) = 2/pi arcsin r."""
    if max_past == 1:
        return np.ones(1)
    k = np.arange(1, max_past + 1)
    F = lambda r: 2 / np.pi * np.arcsin(np.clip(r, 0, 1))  # noqa: E731
    return F((k - 0.5) / (max_past - 1)) - F((k - 1.5) / (max_past - 1))


def plot_arccos(r, P, max_past: int):
    """Left: samples r against the density p(r) (Sec. 4.3). Right: the past lengths P they map to."""
    r, P = np.asarray(r), np.asarray(P)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=FIGSIZE)
    a1.hist(r, bins=50, range=(0, 1), density=True, alpha=0.6, label=f"arccos_sample ({len(r):,} draws)")
    x = np.linspace(0, 0.999, 400)
    a1.plot(x, 2.0 / np.pi / np.sqrt(1.0 - x ** 2), "k", lw=2, label=r"$p(r)=\frac{2}{\pi}(1-r^2)^{-1/2}$")
    a1.set(ylim=(0, 6), xlabel="r", ylabel="density", title="arccos distribution")
    a1.legend()
    k = np.arange(1, max_past + 1)
    a2.bar(k, np.bincount(P, minlength=max_past + 1)[1:] / len(P), alpha=0.6, label="past_lengths")
    a2.plot(k, past_length_probabilities(max_past), "ko", label="expected from p(r)")
    a2.set(xticks=k, xlabel="past length P (latents)", ylabel="probability",
           title=f"P = 1 + round(r (P_max - 1)), P_max = {max_past}")
    a2.legend()
    fig.tight_layout()
    return fig


def window_indices(w, i: int, cfg) -> dict:
    """Absolute rows of window ``i`` of a ``Windows`` batch: current ``t``, ``past``, ``future``, ``goal``, ``G``."""
    s, P_max, H = cfg.stride, cfg.max_past, cfg.horizon
    t, P = int(w.index[i]), int(w.past_len[i])
    past = t - np.minimum(np.arange(P_max - 1, -1, -1), P - 1) * s
    G = int(w.G[i])                                                  # drawn by the sampler (relabel.goal_index)
    return dict(t=t, P=P, past=past, future=t + np.arange(1, H + 1) * s, G=G, goal=t + G * s, lam=float(w.lam[i]))


def plot_relabeled_window(obs: np.ndarray, bounds: np.ndarray, w, i: int, cfg):
    """One relabeled training window drawn on its real trajectory.

    Left: lambda -> goal index G. Middle: cube (solid) and effector (dotted) xy paths (m) of the
    episode with the past, the future and the goal s_g marked. Right: cube height over time.
    """
    import torch

    from .relabel import goal_index, goal_lo

    ix = window_indices(w, i, cfg)
    a, b = bounds[int(np.searchsorted(bounds[:, 1], ix["t"], side="right"))]
    ep = np.asarray(obs[a:b])
    cube, eff = part_xyz_m(ep), part_xyz_m(ep, "effector")
    now, past, fut, g = ix["t"] - a, ix["past"] - a, ix["future"] - a, ix["goal"] - a  # episode-relative rows
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.6), gridspec_kw=dict(width_ratios=[0.8, 1.2, 1.3]))

    lam, lo = torch.linspace(0, 1, 201), goal_lo(cfg)                 # the sampler's default range, [P_max, H]
    axes[0].plot(lam.numpy(), goal_index(lam, lo, cfg.horizon).numpy(), "k")
    axes[0].plot(ix["lam"], ix["G"], "r*", ms=14, label=f"this window: lambda={ix['lam']:.2f}, G={ix['G']}")
    axes[0].set(xlabel="lambda (time-to-reach)", ylabel="goal index G (future latents ahead)",
                title=f"G = round({lo} + lambda (H - {lo}))")
    axes[0].legend(fontsize=8, loc="upper left")

    ax = axes[1]
    ax.plot(cube[:, 0], cube[:, 1], color="0.75", lw=1, label="cube, whole episode")
    ax.plot(eff[:, 0], eff[:, 1], color="0.75", lw=1, ls=":", label="effector, whole episode")
    ax.plot(eff[fut, 0], eff[fut, 1], ".", color="tab:orange", label=f"effector, H={cfg.horizon} future states")
    ax.plot(eff[past, 0], eff[past, 1], "o", color="tab:blue", mfc="none", label=f"effector, past (P={ix['P']})")
    ax.plot(cube[fut, 0], cube[fut, 1], "-", color="tab:orange", lw=2, label="cube, future")
    ax.plot(cube[g, 0], cube[g, 1], "r*", ms=16, label="goal s_g (its cube)")
    ax.plot(cube[now, 0], cube[now, 1], "ks", ms=7, label="cube now (row t)")
    ax.set(xlabel="x (m)", ylabel="y (m)", title="the window on its trajectory")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7)

    ax = axes[2]
    tt = np.arange(len(ep)) / FPS
    ax.plot(tt, cube[:, 2] * 100, color="0.6", lw=1, label="cube height")
    ax.axvspan(tt[past[0]], tt[now], color="tab:blue", alpha=0.2, label="past")
    ax.axvspan(tt[now], tt[fut[-1]], color="tab:orange", alpha=0.15, label="future (planned)")
    ax.axvline(tt[g], color="r", lw=2, label=f"goal row t + G s = t + {ix['G']} x {cfg.stride}")
    ax.set(xlim=(max(0.0, tt[past[0]] - 3.0), min(tt[-1], tt[fut[-1]] + 3.0)),  # the window, +- 3 s
           xlabel="time in the episode (s)", ylabel="cube height z (cm)", title="the same window in time")
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return fig


def plot_corruption_pca(z_cloud, z_traj, corrupted: dict):
    """Latents in the 2-D PCA plane of clean latents, one panel per corruption level beta.

    ``z_cloud (N, D)``: many clean latents (grey); ``z_traj (H, D)``: one clean future;
    ``corrupted {beta: (H, D)}``: the same future corrupted.
    """
    proj = PCA2(np.asarray(z_cloud, dtype=np.float64))                  # fitted in float64
    cloud, traj = proj(z_cloud), proj(z_traj)
    fig, axes = plt.subplots(1, len(corrupted), figsize=(3.6 * len(corrupted), 3.8), sharex=True, sharey=True,
                             squeeze=False)
    lim = np.quantile(np.abs(np.concatenate([cloud] + [proj(z) for z in corrupted.values()])), 0.995, axis=0) * 1.1
    for ax, (beta, z0) in zip(axes[0], corrupted.items()):
        p0 = proj(z0)
        ax.scatter(cloud[:, 0], cloud[:, 1], s=2, color="0.8", label="clean latents (many windows)")
        ax.plot(traj[:, 0], traj[:, 1], "-o", color="tab:blue", ms=3, lw=1.2, label="one clean future")
        ax.plot(p0[:, 0], p0[:, 1], "x", color="tab:red", ms=5, label="the same, corrupted")
        ax.set(title=f"beta = {beta:g}", xlabel="PC 1 (latent units)", xlim=(-lim[0], lim[0]), ylim=(-lim[1], lim[1]))
    axes[0, 0].set_ylabel("PC 2 (latent units)")
    axes[0, 0].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return fig
