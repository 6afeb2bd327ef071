"""The README's figures, as PNGs, from the shipped results, logs and checkpoints.

    python -m pad_mini.figures [--out data/figures] [--no-rollout]      (or: make figures)

Writes, each only when what it needs is there (otherwise it prints why it skipped it):

    training_curves.png      data/checkpoints/pad_cpu_cube-single-{play,noisy}.log.jsonl
    success_per_task.png     data/results/pad_cpu_cube-single-{play,noisy}.json against the paper
    success_vs_training_time.png  every full-protocol data/results/pad_cpu_cube-single-*.json
    episode_lengths.png      the same results (paper Fig. 6)
    replanning_interval.png  data/results/ablation_N*_{play,noisy}.json (paper Fig. 7)
    rollout_strip.png        one closed-loop episode of the shipped play checkpoint, rendered (~1 min)
    lambda_over_episode.png  the lambda chosen at each replanning of that episode (paper Fig. 3, left)
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import analysis as an


def fig_training_curves():
    logs = {k: an.load_log(an.CHECKPOINT_DIR / f"pad_cpu_cube-single-{k}.log.jsonl") for k in an.KINDS}
    logs = {k: v for k, v in logs.items() if any(r.get("phase") == "pad" for r in v)}
    if not logs:
        return None, "no training log in data/checkpoints/"
    return an.plot_training_logs(logs), f"logs of {', '.join(logs)}"


def _main_results() -> dict:
    out = {}
    for k in an.KINDS:
        res = an.load_result(an.main_name(k))
        if res is not None:
            out[f"ours, {k} ({res['episodes_per_task']} ep/task)"] = res
    return out


def fig_success():
    import matplotlib.pyplot as plt

    results = _main_results()
    if not results:
        return None, "no data/results/pad_cpu_cube-single-*.json yet"
    fig, ax = plt.subplots(figsize=(11, 4.2))
    an.plot_success_bars(results, ax=ax)
    fig.tight_layout()
    return fig, ", ".join(results)


def fig_success_vs_time():
    import matplotlib.pyplot as plt

    n = sum(len(an.protocol_runs(k)) for k in an.KINDS)
    if not n:
        return None, "no full-protocol data/results/pad_cpu_cube-single-*.json yet"
    fig, ax = plt.subplots(figsize=(10.5, 4.5))
    an.plot_success_vs_training_time(ax=ax)
    fig.tight_layout()
    return fig, f"{n} full-protocol result(s)"


def fig_lengths():
    import matplotlib.pyplot as plt

    play, noisy = (an.load_result(an.main_name(k)) for k in an.KINDS)
    if play is None and noisy is None:
        return None, "no data/results/pad_cpu_cube-single-*.json yet"
    fig, ax = plt.subplots(figsize=(7, 4))
    an.plot_episode_lengths(play, noisy, ax=ax)
    fig.tight_layout()
    return fig, "successful episode lengths"


def fig_replan():
    files = [p for k in an.KINDS for p in an.RESULTS_DIR.glob(f"ablation_N*_{k}.json")]
    if not files:
        return None, "no data/results/ablation_N*_{play,noisy}.json yet"
    return an.plot_replan_sweep(), f"{len(files)} ablation file(s)"


def fig_rollout(task: int | None = None, seed: int = 0):
    """One episode of the play checkpoint (noisy if play is missing), frames every 20 env steps."""
    from .agent import Agent
    from .evaluate import episode_seed

    kind = next((k for k in an.KINDS if an.checkpoint_path(k).exists()), None)
    if kind is None:
        return None, "no shipped checkpoint in data/checkpoints/"
    res = an.load_result(an.main_name(kind))
    if task is None:  # the task with the best measured success (task 1 when nothing is measured), said so below
        task = max(res["per_task"], key=lambda k: res["per_task"][k]["success_rate"]) if res else 1
    task = int(task)
    from .checkpoint import load_raw

    step = load_raw(an.checkpoint_path(kind)).get("step")
    settings = {k: v for k, v in (res or {}).get("planner", {}).items()
                if k in ("num_candidates", "top_k", "refine_steps", "replan_every")}  # as the result was measured
    agent = Agent.from_checkpoint(an.checkpoint_path(kind), seed=seed, **settings)
    tr = an.trace_episode(agent, an.dataset_name(kind), task, episode_seed(seed, task, 0), render_every=20)
    why = "best measured task" if res else "no result yet to choose a task by"
    title = (f"PaD-{kind} (CPU preset, {step} updates, B = {agent.planner.cfg.num_candidates}), task {task} ({why}): one episode, "
             f"{'success' if tr.success else 'failure'} after {tr.length} steps")
    strip = an.image_strip(tr, n=6, title=title)
    lam = an.plot_lambda_trace(tr, agent.planner.model.cfg).figure
    return {"rollout_strip.png": strip, "lambda_over_episode.png": lam}, title


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pad_mini.figures", description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=an.ROOT / "data" / "figures")
    ap.add_argument("--no-rollout", action="store_true", help="skip the rendered rollout strip")
    ap.add_argument("--task", type=int, default=None, help="task of the rollout strip (default: best measured)")
    args = ap.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    an.style()
    makers = [("training_curves.png", fig_training_curves), ("success_per_task.png", fig_success),
              ("success_vs_training_time.png", fig_success_vs_time),
              ("episode_lengths.png", fig_lengths), ("replanning_interval.png", fig_replan)]
    if not args.no_rollout:
        makers.append(("rollout_strip.png", lambda: fig_rollout(args.task)))
    args.out.mkdir(parents=True, exist_ok=True)
    written = 0
    for name, make in makers:
        figs, note = make()
        if figs is None:
            print(f"skipped {name}: {note}")
            continue
        for fname, fig in (figs.items() if isinstance(figs, dict) else [(name, figs)]):
            path = args.out / fname
            fig.savefig(path, dpi=110, bbox_inches="tight")
            plt.close(fig)
            written += 1
            print(f"wrote {path} ({note})")
    print(f"{written} figure(s) written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
