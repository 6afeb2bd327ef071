"""The README's figures as a command (``make figures``).

    python -m pad_mini.figures [--data data] [--out DATA/figures] [--no-rollout] [--task K]

redraws the README's PNGs from the shipped results, logs and checkpoints (file locations
are arguments, relative to the current directory):

    pad_loop.png             PaD's training and planning loops (reads no file)
    success_per_task.png     the shipped files' reads (``results.shipped_read``) against the paper (Tables 1, 2)
    success_against_time.png curve-set success against training time, PaD and the baselines (``LEARNING``)
    training_curves.png      checkpoints/pad_cpu_cube-single-{play,noisy}.log.jsonl
    episode_lengths.png      the same results (paper Fig. 5)
    rollout_strip.png        one closed-loop episode of the play checkpoint, rendered (about a minute)
    lambda_over_episode.png  the lambda chosen at each planning call of that episode (paper Fig. 3, left)

Each ``fig_*`` reads its files and draws with ``pad_mini.draw*`` (the rollout runs through
``pad_mini.lessons.record_episode``); the method never imports this module.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from .draw import KINDS, style
from .draw_planning import plot_lambda_over_episode
from .draw_results import (plot_episode_lengths, plot_success_against_time, plot_success_bars, plot_training_logs,
                           read_log)
from .layout import TASK_IDS

# Success against training time (README, notebooks 06, 07): method -> the stem of its curve files,
# data/results/STEM-seedN-curveset.json, all on the same 400-episode play split and machine.
LEARNING = {"PaD (lecture-play: 12K updates in bfloat16, 3,000 steps of g)": "lecture-play-12k-bf16",
            "PaD (the same in float32)": "lecture-play-12k-g3000",
            "PaD (9K updates, 6,000 steps of g)": "lecture-play-9k-g6000-raw",
            "PaD (12K updates, 1,000 steps of g; beside other work)": "lecture-play-g1000",
            "GCIQL": "gciql-400ep-play", "GCBC (near goals)": "gcbc-400ep-play",
            "GCBC (OGBench's goals)": "gcbc-ogbench-goals-400ep-play"}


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
    logs = {k: read_log(p) for k in KINDS if (p := data / "checkpoints" / f"pad_cpu_cube-single-{k}.log.jsonl").exists()}
    logs = {k: v for k, v in logs.items() if v}
    if not logs:
        return None, f"no training log in {data}/checkpoints/"
    return plot_training_logs(logs), f"logs of {', '.join(logs)}"


def fig_rollout(data: Path, task: int | None = None, seed: int = 0):
    """One filmed episode of the play checkpoint: a strip of frames, and the lambda of each planning call."""
    from .agent import load_batch_agent
    from .checkpoint import config_of, load_raw
    from .evaluate import episode_seed
    from .lessons import record_episode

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
