"""Figures of what runs produced (notebooks 03, 05-07 and the README): training logs and curves,
success against training time, success per task against the paper, episode lengths, lambda against
the steps left. Pure matplotlib on logs and result dicts; the method never imports this module.

    03  read_log, smooth, plot_training_logs
    05, 06  wilson, plot_success_bars, plot_episode_lengths, PAPER_PAD, PAPER_STEPS, plot_lambda_vs_steps_left
    06, 07  plot_success_against_time
    make reproduce  plot_training_curve (one run's losses and learning rate, phases marked)
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.ticker import FuncFormatter
import numpy as np

from .draw import COLORS, kind_of
from .draw_planning import steps_to_lambda
from .layout import TASK_IDS

# Published PaD success (%, mean, std over 8 seeds), rows task 1..5 then overall: Tables 1 and 2.
PAPER_PAD = {"play": np.array([(94, 3), (95, 2), (98, 3), (93, 4), (95, 5), (95, 2)]),
             "noisy": np.array([(99, 2), (99, 2), (100, 0), (94, 5), (98, 4), (98, 2)])}
# Published mean env steps of successful episodes, rows task 1..5 then overall: Table 3.
PAPER_STEPS = {"play": np.array([(83, 10), (73, 7), (66, 5), (83, 11), (84, 7), (78, 7)]),
               "noisy": np.array([(69, 8), (59, 4), (53, 7), (67, 7), (69, 8), (63, 6)])}


# ----------------------------------------------------------------------------------------------
# training: logs and curves
# ----------------------------------------------------------------------------------------------

def read_log(path, phase: str = "pad") -> list[dict]:
    """The rows of a training log (``<out>.log.jsonl``) of one phase (``pad`` or ``idm``)."""
    rows = [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]
    return [r for r in rows if r.get("phase", "pad") == phase]


def smooth(y, window: int) -> np.ndarray:
    """Centred moving average of ``y`` over ``window`` points (fewer at the ends); NaNs are skipped."""
    y = np.asarray(y, dtype=float)
    if window <= 1 or len(y) < 3:
        return y
    ok = np.isfinite(y)
    kernel = np.ones(min(window, len(y)))
    num = np.convolve(np.where(ok, y, 0.0), kernel, mode="same")
    den = np.convolve(ok.astype(float), kernel, mode="same")
    return np.divide(num, den, out=np.full_like(y, np.nan), where=den > 0)


def plot_training_logs(runs: dict, smooth_frac: float = 0.05):
    """Per-step losses (log scale), the step size eta and the energy gap of one or more runs,
    ``{label: log rows}`` (the rows of ``read_log``, or those a ``train(callback=...)`` collected).

    Each curve is drawn raw (faint) and as a centred moving average over ``smooth_frac`` of its
    rows (solid); runs differ by colour, refinement steps by line style; panels share the x axis.
    """
    col = lambda rows, key: np.array([r.get(key, np.nan) for r in rows], dtype=float)  # noqa: E731
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.4), sharex=True)
    styles = ["-", "--", ":", "-."]
    for i, (label, rows) in enumerate(runs.items()):
        step, c = col(rows, "step"), f"C{i}"
        win = max(1, int(round(smooth_frac * len(rows))))
        curves = [(0, k, styles[j % 4], 1.6, 1.0, f"{label}: {k}")
                  for j, k in enumerate(sorted(k for k in rows[-1] if k.startswith("loss_step")))]
        if "loss_identity" in rows[-1]:
            curves.append((0, "loss_identity", "-", 3.5, 0.35, f"{label}: identity (z0 kept)"))
        curves += [(1, "eta", "-", 1.6, 1.0, label), (2, "energy_gap", "-", 1.6, 1.0, label)]
        for ax_i, key, ls, lw, alpha, name in curves:
            y = col(rows, key)
            axes[ax_i].plot(step, y, color=c, ls=ls, lw=0.7, alpha=0.2 * alpha)              # raw
            axes[ax_i].plot(step, smooth(y, win), color=c, ls=ls, lw=lw, alpha=alpha, label=name)  # smoothed
    axes[0].set(yscale="log", ylabel="smooth-L1 to z_clean", title="denoising loss after each refinement step")
    axes[1].set(ylabel="eta (step size)", title="learnable step size eta")
    axes[2].axhline(0, color="k", lw=0.8)
    axes[2].set(ylabel="E(z^T) - E(z_clean)", title="energy gap (> 0: clean is lower)")
    for ax in axes:
        ax.set_xlabel("gradient update")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.text(0.5, 0.005, f"faint: every log row; solid: moving average over {100 * smooth_frac:.0f} % of a run's rows",
             ha="center", fontsize=8)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    return fig


def plot_training_curve(log_path, train_cfg, title: str = ""):
    """One run's learning curve: the last refinement step's smooth-L1 (Alg. 1 line 12, on the logged
    batch, with the phase's loss weights) and the learning rate, with the recipe's phase boundaries."""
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
                sd = 100 * c["success"].std(0, ddof=1)                # as the results table (results.mean_std)
                ax.fill_between(x, mean - sd, mean + sd, color=color, alpha=0.2, lw=0)
                ax.errorbar(x, mean, yerr=sd, fmt="none", color=color, capsize=3, lw=1)   # a lone point too
    axes[0].set(xlabel="training wall time (min)", ylabel="success on the curve set (%)", ylim=(0, 100))
    axes[1].set(xlabel="gradient updates", xscale="log")
    every = FuncFormatter(lambda x, _: f"{x:,.0f}" if x > 0 and round(x / 10 ** math.floor(math.log10(x))) in (1, 2, 3, 5) else "")
    axes[1].xaxis.set_major_formatter(every)
    axes[1].xaxis.set_minor_formatter(every)          # 1, 2, 3, 5 per decade: labels that do not overlap
    handles, labels = axes[0].get_legend_handles_labels()
    axes[0].figure.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=2,
                          frameon=False)                  # beneath both panels: it hides no curve
    for ax in axes:
        ax.grid(alpha=0.3)
    return axes


# ----------------------------------------------------------------------------------------------
# results: success per task (Tables 1, 2), episode lengths (Table 3, Fig. 5), lambda (Fig. 3)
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
