"""Plots and display helpers for the pad-mini notebooks (00-03).

Notebooks import these, call them and explain what they show; nothing here
trains a model. Every figure has labelled axes with units.

Units: OGBench stores positions in the 28-d observation as
``(p - [0.425, 0, 0]) * 10`` (``p`` in metres, robot base frame), so
``obs_xyz_to_m`` turns them back into metres for the axes.

Contents, by notebook (all: ``repo_path``, ``load_or_generate``, ``markdown_table``):
    00  ``layout_table``, ``action_table``, ``task_frames``, ``plot_task_gallery``,
        ``record_oracle_episode``, ``plot_success_trace``
    01  ``plot_coverage``, ``coverage_fraction``, ``motion_stats``, ``plot_motion_stats``,
        ``plot_action_histograms``, ``action_stats_table``, ``plot_episode_timeline``
    02  ``show_shapes``, ``plot_token_layout``, ``plot_lambda_embedding``, ``parameter_table``,
        ``config_diff_table``, ``plot_energies``
    03  ``plot_arccos``, ``window_indices``, ``plot_relabeled_window``, ``pca_basis``,
        ``plot_corruption_pca``, ``LiveTrainingPlot``, ``read_log``, ``plot_training_logs``,
        ``plot_projector_ablation``
"""
from __future__ import annotations

import json
import time
import warnings
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from .layout import ACTION_DIM, OBS_LAYOUT, SUCCESS_RADIUS_M, TASK_NAMES

# ----------------------------------------------------------------------------------------
# units and tables
# ----------------------------------------------------------------------------------------

OBS_OFFSET_M = np.array([0.425, 0.0, 0.0])  # OGBench: obs xyz = (p - offset) * 10
OBS_SCALE = 10.0
FIGSIZE = (11, 4)  # the default size of a one-row figure: readable in a notebook

# (meaning, unit) of every block of the 28-d state (OGBench ``cube_env.compute_observation``)
OBS_DESCRIPTIONS = {
    "joint_pos": ("UR5e joint angles (6 joints)", "rad"),
    "joint_vel": ("UR5e joint velocities", "rad/s"),
    "effector_xyz": ("end-effector position, (p - [0.425, 0, 0]) x 10", "0.1 m"),
    "effector_yaw_cos_sin": ("cos, sin of the effector yaw", "-"),
    "gripper_opening": ("gripper closure x 3 (0 open, 3 closed; OGBench calls it 'opening')", "-"),
    "gripper_contact": ("contact force on a finger pad / 50, clipped to [0, 1]", "-"),
    "cube_xyz": ("cube centre, same scaling as the effector", "0.1 m"),
    "cube_quat": ("cube orientation quaternion (w, x, y, z)", "-"),
    "cube_yaw_cos_sin": ("cos, sin of the cube yaw", "-"),
}

# the 5-d action (OGBench ``manipspace_env``): each component in [-1, 1], scaled by the env
ACTION_DESCRIPTIONS = [
    ("dx", "effector target = position + dx (x 0.05 m)", "x 0.05 m"),
    ("dy", "effector target = position + dy (x 0.05 m)", "x 0.05 m"),
    ("dz", "effector target = position + dz (x 0.05 m)", "x 0.05 m"),
    ("dyaw", "effector yaw target = yaw + dyaw (x 0.3 rad)", "x 0.3 rad"),
    ("grip", "gripper closure target = closure + grip (+1 closes, -1 opens)", "x 1.0"),
]
ACTION_NAMES = [a[0] for a in ACTION_DESCRIPTIONS]

# cube start and goal centres (m) of the five evaluation tasks (OGBench ``cube_env.set_tasks``)
TASK_XY_M = {
    1: ((0.425, 0.10), (0.425, -0.10)),
    2: ((0.35, 0.0), (0.50, 0.0)),
    3: ((0.50, 0.0), (0.35, 0.0)),
    4: ((0.35, -0.2), (0.50, 0.2)),
    5: ((0.35, 0.2), (0.50, -0.2)),
}
WORKSPACE_XY_M = ((0.2, 0.65), (-0.4, 0.4))  # plot range: OGBench's workspace (0.25-0.6, +-0.35) plus a margin

DATASET_COLORS = {"play": "tab:blue", "noisy": "tab:orange"}


def repo_path(*parts) -> Path:
    """A path inside the pad-mini checkout (notebooks run with ``notebooks/`` as working directory)."""
    return Path(__file__).resolve().parents[1].joinpath(*parts)


def load_or_generate(path, kind: str, episodes: int, rows: int, seed: int = 0, load: bool = True,
                     workdir=None):
    """The dataset at ``path`` if ``load`` and it exists, else ``episodes`` freshly generated ones.

    Generated episodes are saved (``pad_mini.data.save_atomic``) into ``workdir`` (a new
    temporary folder by default) and read back with the same loader as a full file,
    so both branches return the same thing. Returns ``(dataset, path_used, note)``;
    ``dataset`` is ``pad_mini.data.load``'s compact dict (with ``valids``).
    """
    import tempfile

    from . import data

    path = Path(path)
    if load and path.exists():
        return data.load(path), path, f"loaded {path.name}"
    arrays, stats = data.generate(kind, episodes, seed, rows=rows, progress=True)
    workdir = Path(workdir) if workdir is not None else Path(tempfile.mkdtemp(prefix="pad_mini_"))
    out = workdir / path.name
    data.save_atomic(out, arrays, force=True)
    s = data.summary(arrays, stats)
    why = "as asked (load=False)" if not load else f"because {path} is not there (yet)"
    note = (f"generated {s['episodes']} {kind} episodes of {rows} rows here {why}: {s['rows']:,} rows, "
            f"oracle success {s['oracle_success_rate']:.0%} over {s['oracle_subtasks']} subtasks; saved to {out}")
    if load:
        note += f"\n  the full file comes from: {data.generate_command(path)}"
    return data.load(out), out, note


def obs_xyz_to_m(xyz: np.ndarray) -> np.ndarray:
    """Observation-unit positions ``(..., 3)`` -> metres in the robot frame."""
    return np.asarray(xyz) / OBS_SCALE + OBS_OFFSET_M


def part_xyz_m(obs: np.ndarray, part: str = "cube") -> np.ndarray:
    """``(..., 28)`` states -> ``(..., 3)`` cube or effector position in metres."""
    key = {"cube": "cube_xyz", "effector": "effector_xyz"}[part]
    return obs_xyz_to_m(np.asarray(obs)[..., OBS_LAYOUT[key]])


def markdown_table(headers, rows):
    """A Markdown table (``IPython.display.Markdown``) from a header list and row lists."""
    from IPython.display import Markdown

    def cell(x):
        if isinstance(x, float):
            return f"{x:.3g}"
        return str(x)

    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(cell(x) for x in r) + " |" for r in rows]
    return Markdown("\n".join(lines))


def _fmt_values(v: np.ndarray) -> str:
    return ", ".join(f"{x:+.3f}" for x in np.atleast_1d(v))


def layout_table(obs: np.ndarray | None = None):
    """The 28-d state as a table: indices, name, meaning, unit (and an example state's values)."""
    headers = ["indices", "name", "meaning", "unit"] + (["example value"] if obs is not None else [])
    rows = []
    for name, sl in OBS_LAYOUT.items():
        meaning, unit = OBS_DESCRIPTIONS[name]
        idx = f"{sl.start}" if sl.stop - sl.start == 1 else f"{sl.start}:{sl.stop}"
        row = [idx, f"`{name}`", meaning, unit]
        if obs is not None:
            row.append(_fmt_values(np.asarray(obs)[sl]))
        rows.append(row)
    return markdown_table(headers, rows)


def action_table(action: np.ndarray | None = None):
    """The 5-d action as a table (and an example action's values)."""
    headers = ["index", "name", "meaning", "scale"] + (["example value"] if action is not None else [])
    rows = []
    for i, (name, meaning, scale) in enumerate(ACTION_DESCRIPTIONS):
        row = [i, f"`{name}`", meaning, scale]
        if action is not None:
            row.append(f"{float(action[i]):+.3f}")
        rows.append(row)
    return markdown_table(headers, rows)


def show_shapes(**tensors) -> None:
    """Print ``name: shape`` for each tensor/array, aligned: ``show_shapes(z_past=z_past)``."""
    width = max(len(k) for k in tensors)
    for k, v in tensors.items():
        print(f"  {k:<{width}} : {tuple(v.shape)}")


# ----------------------------------------------------------------------------------------
# 00: tasks, frames, the oracle
# ----------------------------------------------------------------------------------------

def task_frames(env_name: str = "cube-single-play-v0", tasks=(1, 2, 3, 4, 5), seed: int = 0,
                size: int = 200) -> list[dict]:
    """Reset the evaluation env on each task; return start/goal frames and states.

    Each item: ``task_id, name, start_frame, goal_frame (size, size, 3) uint8,
    start_obs, goal_obs (28,)``.
    """
    from .envs import make_eval_env

    with warnings.catch_warnings():  # gymnasium: "rgb_array not in the possible render_modes" (harmless)
        warnings.filterwarnings("ignore", message=".*render_modes.*")
        env = make_eval_env(env_name, render=True, size=size)
    out = []
    for k in tasks:
        ob, info = env.reset(seed=seed + k, options=dict(task_id=k, render_goal=True))
        out.append(dict(task_id=k, name=TASK_NAMES[k], start_frame=env.render(),
                        goal_frame=info["goal_rendered"], start_obs=ob, goal_obs=info["goal"]))
    env.close()
    return out


def plot_task_gallery(items: list[dict]):
    """Start (top row) and goal (bottom row) frames of the evaluation tasks."""
    n = len(items)
    fig, axes = plt.subplots(2, n, figsize=(2.6 * n, 5.6), squeeze=False)
    for j, it in enumerate(items):
        cs, cg = part_xyz_m(it["start_obs"]), part_xyz_m(it["goal_obs"])
        axes[0, j].imshow(it["start_frame"])
        axes[0, j].set_title(f"{it['name']}\nstart: cube ({cs[0]:.2f}, {cs[1]:+.2f}) m", fontsize=9)
        axes[1, j].imshow(it["goal_frame"])
        axes[1, j].set_title(f"goal: cube ({cg[0]:.2f}, {cg[1]:+.2f}) m", fontsize=9)
        for i in range(2):
            axes[i, j].set_xticks([])
            axes[i, j].set_yticks([])
    axes[0, 0].set_ylabel("start (env.render())")
    axes[1, 0].set_ylabel("goal (info['goal_rendered'])")
    fig.tight_layout()
    return fig


def record_oracle_episode(task_id: int = 1, seed: int = 0, size: int = 200, every: int = 1,
                          max_steps: int = 300, noise: float = 0.1) -> dict:
    """Let OGBench's plan oracle (the one that made the play data) solve one evaluation task.

    The oracle reads privileged state, which only the ``data_collection`` env gives, so
    we build that env with rendering, then move the cube to the task's start (with the
    same +-1 cm jitter as the evaluation env) and the target to the task's goal.
    Rolls out until the oracle's plan is done (or ``max_steps``).

    Returns ``frames (T', size, size, 3)`` (every ``every``-th step), ``dist_m (T,)``
    cube-target distance, ``success (T,)`` ``info['success']``, ``obs (T+1, 28)``,
    ``actions (T, 5)`` and ``fps`` of the frames.
    """
    import gymnasium
    import mujoco
    from ogbench.manipspace.oracles.plan.cube_plan import CubePlanOracle

    from . import envs  # noqa: F401  (headless GL, registers cube-single-v0)

    (x0, y0), (xg, yg) = TASK_XY_M[task_id]
    with warnings.catch_warnings():  # gymnasium: "rgb_array not in the possible render_modes" (harmless)
        warnings.filterwarnings("ignore", message=".*render_modes.*")
        env = gymnasium.make("cube-single-v0", terminate_at_goal=False, mode="data_collection",
                             max_episode_steps=max_steps + 1, render_mode="rgb_array", width=size, height=size)
    np.random.seed(seed)  # the oracle draws from numpy's global RNG
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    u = env.unwrapped
    u._data.joint("object_joint_0").qpos[:3] = (x0 + rng.uniform(-0.01, 0.01), y0 + rng.uniform(-0.01, 0.01), 0.02)
    u._data.mocap_pos[u._cube_target_mocap_ids[0]] = (xg, yg, 0.02)
    u._data.mocap_quat[u._cube_target_mocap_ids[0]] = (1.0, 0.0, 0.0, 0.0)
    mujoco.mj_forward(u._model, u._data)
    ob, info = u.compute_observation(), u.get_reset_info()

    oracle = CubePlanOracle(env=env, noise=noise, noise_smoothing=0.5)
    oracle.reset(ob, info)
    frames, dist, success, obs, actions = [env.render()], [], [], [ob], []
    for t in range(max_steps):
        a = np.clip(np.asarray(oracle.select_action(ob, info), dtype=np.float64), -1.0, 1.0)
        ob, _, _, _, info = env.step(a)
        obs.append(ob)
        actions.append(a)
        dist.append(float(np.linalg.norm(info["privileged/block_0_pos"] - info["privileged/target_block_pos"])))
        success.append(bool(info["success"]))
        if (t + 1) % every == 0:
            frames.append(env.render())
        if oracle.done:
            break
    env.close()
    from .video import FPS

    return dict(frames=np.stack(frames), dist_m=np.array(dist), success=np.array(success),
                obs=np.stack(obs), actions=np.stack(actions), fps=max(1, round(FPS / every)), task_id=task_id)


def plot_success_trace(ep: dict):
    """Cube-target distance over an episode, the 4 cm success radius, and ``info['success']``."""
    from .video import FPS

    t = np.arange(1, len(ep["dist_m"]) + 1) / FPS
    cube_z = part_xyz_m(ep["obs"][1:])[:, 2]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=FIGSIZE)
    a1.plot(t, ep["dist_m"] * 100, label="cube - target distance")
    a1.axhline(SUCCESS_RADIUS_M * 100, color="k", ls="--", label=f"success radius {SUCCESS_RADIUS_M * 100:.0f} cm")
    a1.fill_between(t, 0, ep["dist_m"].max() * 100, where=ep["success"], color="tab:green", alpha=0.2,
                    label="info['success'] is True")
    a1.set_xlabel("time (s)")
    a1.set_ylabel("distance (cm)")
    a1.set_title(f"task {ep['task_id']}: is the cube at the target?")
    a1.legend()
    a2.plot(t, cube_z * 100, color="tab:red")
    a2.set_xlabel("time (s)")
    a2.set_ylabel("cube height z (cm)")
    a2.set_title("cube height: pick, carry, place")
    fig.tight_layout()
    return fig


# ----------------------------------------------------------------------------------------
# 01: datasets
# ----------------------------------------------------------------------------------------

def _color(name: str, i: int):
    for k, c in DATASET_COLORS.items():
        if k in name:
            return c
    return f"C{i}"


def coverage_fraction(obs: np.ndarray, part: str = "cube", bins: int = 40) -> float:
    """Fraction of the workspace's ``bins x bins`` xy cells that ``part`` visits at least once."""
    xy = part_xyz_m(obs, part)[:, :2]
    h, _, _ = np.histogram2d(xy[:, 0], xy[:, 1], bins=bins, range=WORKSPACE_XY_M)
    return float((h > 0).mean())


def plot_coverage(datasets: dict, bins: int = 60, show_tasks: bool = True):
    """Where the cube and the effector go: log-density of xy positions (m), one row per dataset."""
    from matplotlib.colors import LogNorm

    names = list(datasets)
    fig, axes = plt.subplots(len(names), 2, figsize=(10, 4.4 * len(names)), squeeze=False)
    for i, name in enumerate(names):
        obs = datasets[name]
        for j, part in enumerate(("cube", "effector")):
            ax = axes[i, j]
            xy = part_xyz_m(obs, part)[:, :2]
            h, xe, ye = np.histogram2d(xy[:, 0], xy[:, 1], bins=bins, range=WORKSPACE_XY_M)
            frac = h / max(h.sum(), 1)
            im = ax.pcolormesh(xe, ye, np.where(h > 0, frac, np.nan).T, norm=LogNorm(), cmap="viridis",
                               shading="flat")
            fig.colorbar(im, ax=ax, label="fraction of rows")
            if show_tasks:
                for k, (s, g) in TASK_XY_M.items():
                    ax.annotate("", xy=g, xytext=s, arrowprops=dict(arrowstyle="->", color="crimson", lw=1.4))
                    ax.plot(*s, "o", color="crimson", ms=4)
            ax.set_xlim(*WORKSPACE_XY_M[0])
            ax.set_ylim(*WORKSPACE_XY_M[1])
            ax.set_aspect("equal")
            ax.set_facecolor("0.93")  # unvisited cells
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
            ax.set_title(f"{name}: {part} xy, {coverage_fraction(obs, part):.0%} of cells visited")
    if show_tasks:
        fig.text(0.5, 0.005, "red arrows: the five evaluation tasks (cube start -> goal)", ha="center")
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    return fig


def motion_stats(dataset: dict) -> dict:
    """Per-step motion inside episodes of a compact dataset (with ``valids``).

    Returns ``effector_speed`` (m/s), ``effector_accel`` (m/s^2, from second differences)
    and ``joint_speed`` (norm of the 6 joint velocities, rad/s); no difference crosses an
    episode boundary.
    """
    from .video import FPS

    obs, valid = np.asarray(dataset["observations"]), np.asarray(dataset["valids"]) > 0
    e = part_xyz_m(obs, "effector")                                    # (N, 3)
    v = np.diff(e, axis=0) * FPS                                       # (N-1, 3) m/s, row t -> t+1
    ok1 = valid[:-1]                                                   # t+1 is in t's episode
    a = np.diff(v, axis=0) * FPS                                       # (N-2, 3) m/s^2
    ok2 = valid[:-2] & valid[1:-1]
    return dict(effector_speed=np.linalg.norm(v, axis=1)[ok1], effector_accel=np.linalg.norm(a, axis=1)[ok2],
                joint_speed=np.linalg.norm(obs[:, OBS_LAYOUT["joint_vel"]], axis=1))


def plot_motion_stats(datasets: dict):
    """How states follow each other: effector speed and acceleration, joint speed (log density)."""
    panels = [("effector_speed", "effector speed (m/s)", 1.2), ("effector_accel", "effector acceleration (m/s$^2$)", 30),
              ("joint_speed", "joint speed |dq/dt| (rad/s)", 6)]
    fig, axes = plt.subplots(1, 3, figsize=(15, 3.8))
    for i, (name, d) in enumerate(datasets.items()):
        st = motion_stats(d)
        for ax, (key, label, hi) in zip(axes, panels):
            x = st[key]
            ax.hist(x, bins=80, range=(0, hi), density=True, histtype="step", lw=1.6, color=_color(name, i),
                    label=f"{name} (90th pct {np.percentile(x, 90):.2f})")
    for ax, (_, label, _) in zip(axes, panels):
        ax.set_yscale("log")
        ax.set_xlabel(label)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("density (log scale)")
    fig.tight_layout()
    return fig


def plot_action_histograms(datasets: dict, bins: int = 51):
    """Histogram of every action dimension, datasets overlaid (log counts show the tails)."""
    fig, axes = plt.subplots(1, ACTION_DIM, figsize=(3.0 * ACTION_DIM, 3.6), sharey=True)
    edges = np.linspace(-1, 1, bins + 1)
    for i, name in enumerate(datasets):
        a = np.asarray(datasets[name])
        for d in range(ACTION_DIM):
            axes[d].hist(a[:, d], bins=edges, density=True, histtype="step", lw=1.6, color=_color(name, i),
                         label=name)
    for d, (nm, _, scale) in enumerate(ACTION_DESCRIPTIONS):
        axes[d].set_yscale("log")
        axes[d].set_xlabel(f"{nm} (action units, {scale})")
        axes[d].set_title(nm)
    axes[0].set_ylabel("density (log scale)")
    axes[-1].legend(fontsize=8)
    fig.tight_layout()
    return fig


def action_stats_table(datasets: dict):
    """Per-dimension mean, std and the fraction of clipped (|a| = 1) actions of each dataset."""
    rows = []
    for name, a in datasets.items():
        a = np.asarray(a)
        for d, nm in enumerate(ACTION_NAMES):
            rows.append([name, nm, float(a[:, d].mean()), float(a[:, d].std()),
                         f"{(np.abs(a[:, d]) >= 0.999).mean():.1%}"])
    return markdown_table(["dataset", "action", "mean", "std", "at +-1 (clipped)"], rows)


def plot_episode_timeline(datasets: dict, steps: int = 300):
    """The first ``steps`` rows of one episode of each dataset: cube height and gripper opening."""
    from .video import FPS

    fig, axes = plt.subplots(1, 2, figsize=FIGSIZE)
    for i, (name, obs) in enumerate(datasets.items()):
        obs = np.asarray(obs)[:steps]
        t = np.arange(len(obs)) / FPS
        c = _color(name, i)
        axes[0].plot(t, part_xyz_m(obs)[:, 2] * 100, color=c, label=name)
        axes[1].plot(t, obs[:, OBS_LAYOUT["gripper_opening"]][:, 0], color=c, label=name)
    axes[0].set_ylabel("cube height z (cm)")
    axes[1].set_ylabel("gripper opening (x 3, obs. units)")
    for ax in axes:
        ax.set_xlabel("time in the episode (s)")
        ax.legend()
    axes[0].set_title("every bump is one pick-and-place")
    axes[1].set_title("gripper: open / closed")
    fig.tight_layout()
    return fig


# ----------------------------------------------------------------------------------------
# 02: the energy model
# ----------------------------------------------------------------------------------------

def parameter_table(models: dict):
    """Trainable parameters of f, E, p and in total, one row per preset: ``{name: PaD}``."""
    rows = []
    for name, m in models.items():
        parts = m.count_by_part()
        rows.append([name, *(f"{v:,}" for v in parts.values()), f"{m.num_parameters():,}",
                     f"{m.num_parameters() / 1e6:.2f}M"])
    first = next(iter(models.values()))
    return markdown_table(["preset", *first.count_by_part().keys(), "total (with eta)", "millions"], rows)


def config_diff_table(a, b, names=("paper", "cpu")):
    """The fields where two ``ModelConfig`` differ, plus the env steps each plan spans (H x stride)."""
    from dataclasses import fields

    rows = [[f"`{f.name}`", getattr(a, f.name), getattr(b, f.name)] for f in fields(a)
            if getattr(a, f.name) != getattr(b, f.name)]
    rows.append(["env steps a plan spans (H x stride)", a.horizon * a.stride, b.horizon * b.stride])
    rows.append(["env steps of past context ((P_max - 1) x stride + 1)", (a.max_past - 1) * a.stride + 1,
                 (b.max_past - 1) * b.stride + 1])
    return markdown_table(["ModelConfig field", *names], rows)


def plot_lambda_embedding(n_freqs: int):
    """The fixed sinusoidal embedding of lambda (log-spaced frequencies 1 ... 1000), as an image."""
    import torch

    from .model import sinusoidal

    lam = torch.linspace(0, 1, 400)
    emb = sinusoidal(lam, n_freqs).numpy()  # (400, 2F)
    fig, ax = plt.subplots(figsize=(9, 3.2))
    im = ax.imshow(emb.T, aspect="auto", cmap="RdBu", extent=(0, 1, 2 * n_freqs - 0.5, -0.5))
    ax.axhline(n_freqs - 0.5, color="k", lw=0.8)
    ax.set_xlabel("lambda")
    ax.set_ylabel(f"embedding dim (0-{n_freqs - 1}: sin, {n_freqs}-{2 * n_freqs - 1}: cos)")
    ax.set_title(r"sinusoid($\lambda$): $\sin/\cos(\pi \lambda \omega_k)$, $\omega_k$ log-spaced in [1, 1000]")
    fig.colorbar(im, ax=ax, label="value")
    fig.tight_layout()
    return fig


def plot_token_layout(cfg):
    """The energy network's input sequence for a ``ModelConfig``, and its causal mask.

    Left: P_max past latents and H future latents go through the 1-D convolution
    (time reduced by the conv strides) into L_tok trajectory tokens; the goal token
    and the lambda token follow; the energy is read at the last position.
    Right: the causal attention mask (which token may look at which).
    """
    from matplotlib.patches import FancyArrowPatch, Rectangle

    P, H = cfg.max_past, cfg.horizon
    n_lat = P + H
    n_tok = n_lat
    for s in cfg.conv_strides:
        n_tok = (n_tok + 2 - 3) // s + 1
    L = n_tok + 2
    fig = plt.figure(figsize=(14, 4.6))
    ax = fig.add_axes([0.01, 0.02, 0.60, 0.88])   # explicit placement: the drawing's texts overhang its boxes
    axm = fig.add_axes([0.69, 0.16, 0.22, 0.70])
    W = 1.0
    wl = W / n_lat * 0.98               # width of one latent box
    wt = W / L * 0.98                   # width of one token box

    def boxes(x0, n, w, y, color, label=None):
        for k in range(n):
            ax.add_patch(Rectangle((x0 + k * w / 0.98, y), w, 0.12, color=color, ec="k", lw=0.3))
        if label:
            ax.text(x0 + n * w / 0.98 / 2, y + 0.17, label, ha="center", fontsize=9)

    boxes(0, P, wl, 0.75, "tab:blue", None)
    boxes(P * wl / 0.98, H, wl, 0.75, "tab:orange", None)
    ax.text(0, 1.02, f"past latents z_past (P_max={P}, each {cfg.latent_dim}-d)", color="tab:blue", fontsize=9)
    ax.text(1, 0.91, f"future latents z_future (H={H}): the plan being refined", color="tab:orange",
            fontsize=9, ha="right")
    ax.add_patch(FancyArrowPatch((0.5, 0.72), (0.5, 0.5), arrowstyle="-|>", mutation_scale=14))
    ax.text(0.52, 0.6, f"conv1d x2, kernel 3, channels {cfg.latent_dim}->{cfg.conv_channels[0]}->"
                       f"{cfg.conv_channels[1]}, strides {tuple(cfg.conv_strides)}"
                       + ("" if cfg.conv_channels[1] == cfg.width else f", linear -> {cfg.width}"), fontsize=9)
    boxes(0, n_tok, wt, 0.33, "0.6", None)
    ax.text(n_tok * wt / 0.98 / 2, 0.22, f"{n_tok} trajectory tokens (L_tok)", ha="center", fontsize=9)
    boxes(n_tok * wt / 0.98, 1, wt, 0.33, "tab:green", None)
    boxes((n_tok + 1) * wt / 0.98, 1, wt, 0.33, "tab:purple", None)
    goal = "cube part of s_g (9-d)" if cfg.goal_dims == "cube" else "s_g (28-d)"
    ax.text(1.02, 0.42, f"goal token: MLP({goal})", color="tab:green", fontsize=9)
    ax.text(1.02, 0.33, "lambda token: MLP(sinusoid(lambda))", color="tab:purple", fontsize=9)
    ax.add_patch(FancyArrowPatch((1 - wt / 2, 0.31), (1 - wt / 2, 0.08), arrowstyle="-|>", mutation_scale=14))
    ax.text(1 - wt / 2, -0.01, f"+ learned positions -> causal Transformer ({cfg.n_blocks} blocks, {cfg.n_heads} heads,"
                               f" width {cfg.width})\n-> linear head on the last token (the only one that sees all {L}) = E",
            ha="center", va="top", fontsize=9)
    ax.set_xlim(-0.02, 1.6)
    ax.set_ylim(-0.16, 1.1)
    ax.axis("off")
    ax.set_title(f"Energy input: (B, L_tok + 2, W) = (B, {L}, {cfg.width})")

    mask = np.triu(np.ones((L, L), bool), 1)
    axm.imshow(~mask, cmap="Greys", vmin=0, vmax=1.4)
    axm.set_xlabel("key position (token attended to)")
    axm.set_ylabel("query position (token attending)")
    axm.set_title("causal mask: dark = may attend")
    ticks = [0, n_tok - 1]
    axm.set_xticks(ticks, ["traj 0", f"traj {n_tok - 1}"], fontsize=8)
    axm.set_yticks(ticks, ["traj 0", f"traj {n_tok - 1}"], fontsize=8)
    axm.text(L + 0.3, n_tok - 0.6, "<- goal", va="center", fontsize=8, color="tab:green")
    axm.text(L + 0.3, n_tok + 1.6, "<- lambda\n    (E read here)", va="center", fontsize=8, color="tab:purple")
    return fig


def plot_energies(energies: dict, betas=None, e_beta=None, e_beta_std=None):
    """Left: histograms of E for several kinds of trajectory. Right (optional): mean E
    against the corruption level beta (beta = 1 is clean, beta = 0 pure noise)."""
    ncols = 2 if betas is not None else 1
    fig, axes = plt.subplots(1, ncols, figsize=(6.5 * ncols, 4), squeeze=False)
    ax = axes[0, 0]
    allv = np.concatenate([np.asarray(v) for v in energies.values()])
    edges = np.linspace(allv.min(), allv.max(), 40)
    for i, (k, v) in enumerate(energies.items()):
        ax.hist(np.asarray(v), bins=edges, histtype="step", lw=1.8, color=f"C{i}",
                label=f"{k} (mean {np.mean(v):.2f})")
    ax.set_xlabel("energy E (arbitrary units)")
    ax.set_ylabel("windows")
    ax.set_title("energy of each kind of trajectory")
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
        ax.set_xlabel("beta (1 = clean, 0 = pure noise)")
        ax.set_ylabel("mean energy E")
        ax.set_title(r"$z^0 = \sqrt{\beta}\,z + \sqrt{1-\beta}\,\epsilon$")
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


# ----------------------------------------------------------------------------------------
# 03: training as inference
# ----------------------------------------------------------------------------------------

def arccos_density(r: np.ndarray) -> np.ndarray:
    """p(r) = 2/pi (1 - r^2)^(-1/2) on [0, 1) (Sec. 4.3)."""
    return 2.0 / np.pi / np.sqrt(1.0 - np.asarray(r) ** 2)


def past_length_probabilities(max_past: int) -> np.ndarray:
    """P(P = k), k = 1..P_max, for P = 1 + round(r (P_max - 1)) with r ~ p(r): CDF F(r) = 2/pi arcsin r."""
    if max_past == 1:
        return np.ones(1)
    k = np.arange(1, max_past + 1)
    lo = np.clip((k - 1.5) / (max_past - 1), 0, 1)
    hi = np.clip((k - 0.5) / (max_past - 1), 0, 1)
    F = lambda r: 2 / np.pi * np.arcsin(r)  # noqa: E731
    return F(hi) - F(lo)


def plot_arccos(r, P, max_past: int):
    """Left: samples r against the density p(r). Right: the past lengths P they map to."""
    r, P = np.asarray(r), np.asarray(P)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=FIGSIZE)
    a1.hist(r, bins=50, range=(0, 1), density=True, alpha=0.6, label=f"arccos_sample ({len(r):,} draws)")
    x = np.linspace(0, 0.999, 400)
    a1.plot(x, arccos_density(x), "k", lw=2, label=r"$p(r)=\frac{2}{\pi}(1-r^2)^{-1/2}$")
    a1.set_ylim(0, 6)
    a1.set_xlabel("r")
    a1.set_ylabel("density")
    a1.set_title("arccos distribution")
    a1.legend()
    k = np.arange(1, max_past + 1)
    a2.bar(k, np.bincount(P, minlength=max_past + 1)[1:] / len(P), alpha=0.6, label="past_lengths")
    a2.plot(k, past_length_probabilities(max_past), "ko", label="expected from p(r)")
    a2.set_xticks(k)
    a2.set_xlabel("past length P (latents)")
    a2.set_ylabel("probability")
    a2.set_title(f"P = 1 + round(r (P_max - 1)), P_max = {max_past}")
    a2.legend()
    fig.tight_layout()
    return fig


def window_indices(w, i: int, cfg) -> dict:
    """Absolute rows of window ``i`` of a ``Windows`` batch: current ``t``, ``past``, ``future``, ``goal``, ``G``."""
    from .relabel import goal_index

    s, P_max, H = cfg.stride, cfg.max_past, cfg.horizon
    t, P = int(w.index[i]), int(w.past_len[i])
    k = np.arange(P_max - 1, -1, -1)
    past = t - np.minimum(k, P - 1) * s
    future = t + np.arange(1, H + 1) * s
    G = int(goal_index(w.lam[i:i + 1], P_max, H)[0])
    return dict(t=t, P=P, past=past, future=future, G=G, goal=t + G * s, lam=float(w.lam[i]))


def plot_relabeled_window(obs: np.ndarray, bounds: np.ndarray, w, i: int, cfg):
    """One relabeled training window drawn on its real trajectory.

    Left: lambda -> goal index G. Middle: cube (solid) and effector (dotted) xy paths (m)
    of the episode, with the past states, the planned future states and the goal
    s_g marked. Right: cube height over the episode with the same rows marked.
    """
    from .relabel import goal_index
    from .video import FPS

    ix = window_indices(w, i, cfg)
    e = int(np.searchsorted(bounds[:, 1], ix["t"], side="right"))
    a, b = bounds[e]
    ep = np.asarray(obs[a:b])
    cube, eff = part_xyz_m(ep), part_xyz_m(ep, "effector")
    rel = lambda rows: np.asarray(rows) - a  # noqa: E731  (episode-relative rows)
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.6), gridspec_kw=dict(width_ratios=[0.8, 1.2, 1.3]))

    lam = np.linspace(0, 1, 201)
    import torch

    axes[0].plot(lam, goal_index(torch.as_tensor(lam), cfg.max_past, cfg.horizon).numpy(), "k")
    axes[0].plot(ix["lam"], ix["G"], "r*", ms=14, label=f"this window: lambda={ix['lam']:.2f}, G={ix['G']}")
    axes[0].set_xlabel("lambda (time-to-reach)")
    axes[0].set_ylabel("goal index G (future latents ahead)")
    axes[0].set_title(f"G = round(P_max + lambda (H - P_max))")
    axes[0].legend(fontsize=8, loc="upper left")

    ax = axes[1]
    ax.plot(cube[:, 0], cube[:, 1], color="0.75", lw=1, label="cube, whole episode")
    ax.plot(eff[:, 0], eff[:, 1], color="0.75", lw=1, ls=":", label="effector, whole episode")
    fut, past = rel(ix["future"]), rel(ix["past"])
    ax.plot(eff[fut, 0], eff[fut, 1], ".", color="tab:orange", label=f"effector, H={cfg.horizon} future states")
    ax.plot(eff[past, 0], eff[past, 1], "o", color="tab:blue", mfc="none", label=f"effector, past (P={ix['P']})")
    ax.plot(cube[fut, 0], cube[fut, 1], "-", color="tab:orange", lw=2, label="cube, future")
    g = rel(ix["goal"])
    ax.plot(cube[g, 0], cube[g, 1], "r*", ms=16, label="goal s_g (its cube)")
    ax.plot(cube[rel(ix["t"]), 0], cube[rel(ix["t"]), 1], "ks", ms=7, label="cube now (row t)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("the window on its trajectory")
    ax.legend(fontsize=7, loc="best")

    ax = axes[2]
    tt = np.arange(len(ep)) / FPS
    ax.plot(tt, cube[:, 2] * 100, color="0.6", lw=1, label="cube height")
    ax.axvspan(tt[past[0]], tt[rel(ix["t"])], color="tab:blue", alpha=0.2, label="past")
    ax.axvspan(tt[rel(ix["t"])], tt[fut[-1]], color="tab:orange", alpha=0.15, label="future (planned)")
    ax.plot(tt[fut], cube[fut, 2] * 100, ".", color="tab:orange", ms=4)
    ax.axvline(tt[g], color="r", lw=2, label=f"goal row t + G s = t + {ix['G']} x {cfg.stride}")
    ax.set_xlim(max(0.0, tt[past[0]] - 3.0), min(tt[-1], tt[fut[-1]] + 3.0))  # the window, +- 3 s
    ax.set_xlabel("time in the episode (s)")
    ax.set_ylabel("cube height z (cm)")
    ax.set_title("the same window in time")
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return fig


def pca_basis(x, k: int = 2):
    """Mean and top-``k`` principal directions of ``x (N, D)``: returns ``(mean (D,), V (D, k))``."""
    x = np.asarray(x, dtype=np.float64)
    mu = x.mean(0)
    _, _, vt = np.linalg.svd(x - mu, full_matrices=False)
    return mu, vt[:k].T


def plot_corruption_pca(z_cloud, z_traj, corrupted: dict):
    """Latents in the 2-D PCA plane of clean latents, one panel per corruption level beta.

    ``z_cloud (N, D)``: many clean latents (the encoder's manifold, grey); ``z_traj (H, D)``:
    one clean future; ``corrupted {beta: (H, D)}``: the same future corrupted.
    """
    mu, V = pca_basis(z_cloud)
    proj = lambda z: (np.asarray(z, dtype=np.float64) - mu) @ V  # noqa: E731
    cloud, traj = proj(z_cloud), proj(z_traj)
    n = len(corrupted)
    fig, axes = plt.subplots(1, n, figsize=(3.6 * n, 3.8), sharex=True, sharey=True, squeeze=False)
    allp = np.concatenate([cloud] + [proj(z) for z in corrupted.values()])
    lim = np.quantile(np.abs(allp), 0.995, axis=0) * 1.1
    for ax, (beta, z0) in zip(axes[0], corrupted.items()):
        p0 = proj(z0)
        ax.scatter(cloud[:, 0], cloud[:, 1], s=2, color="0.8", label="clean latents (many windows)")
        ax.plot(traj[:, 0], traj[:, 1], "-o", color="tab:blue", ms=3, lw=1.2, label="one clean future")
        ax.plot(p0[:, 0], p0[:, 1], "x", color="tab:red", ms=5, label="the same, corrupted")
        ax.set_title(f"beta = {beta:g}")
        ax.set_xlabel("PC 1 (latent units)")
        ax.set_xlim(-lim[0], lim[0])
        ax.set_ylim(-lim[1], lim[1])
    axes[0, 0].set_ylabel("PC 2 (latent units)")
    axes[0, 0].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return fig


def read_log(path, phase: str = "pad") -> list[dict]:
    """The rows of a training log (``<out>.log.jsonl``) of one phase (``pad`` or ``idm``)."""
    rows = [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]
    return [r for r in rows if r.get("phase", "pad") == phase]


def _col(rows, key):
    return np.array([r.get(key, np.nan) for r in rows], dtype=float)


def _draw_training(axes, runs: dict) -> None:
    """Three panels: per-step losses (log), eta, energy gap; ``runs = {label: rows}``."""
    for ax in axes:
        ax.clear()
    for i, (label, rows) in enumerate(runs.items()):
        if not rows:
            continue
        step = _col(rows, "step")
        c = f"C{i}"
        pre = f"{label}: " if len(runs) > 1 else ""
        steps_keys = sorted(k for k in rows[-1] if k.startswith("loss_step"))
        for j, k in enumerate(steps_keys):
            axes[0].plot(step, _col(rows, k), color=c, ls=["-", "--", ":", "-."][j % 4], label=f"{pre}{k}")
        if "loss_identity" in rows[-1]:
            axes[0].plot(step, _col(rows, "loss_identity"), color=c, alpha=0.35, lw=3,
                         label=f"{pre}identity (z0 unchanged)")
        axes[1].plot(step, _col(rows, "eta"), color=c, label=label)
        axes[2].plot(step, _col(rows, "energy_gap"), color=c, label=label)
    axes[0].set_yscale("log")
    axes[0].set_ylabel("smooth-L1 to z_clean")
    axes[0].set_title("denoising loss after each refinement step")
    axes[1].set_ylabel("eta (step size)")
    axes[1].set_title("learnable step size eta")
    axes[2].axhline(0, color="k", lw=0.8)
    axes[2].set_ylabel("E(z^T) - E(z_clean)")
    axes[2].set_title("energy gap (> 0: clean is lower)")
    for ax in axes:
        ax.set_xlabel("gradient update")
    axes[0].legend(fontsize=7)
    if len(runs) > 1:
        axes[1].legend(fontsize=7)


def plot_training_logs(runs: dict):
    """Per-step losses, eta and energy gap of one or more finished runs: ``{label: rows}``."""
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.2))
    _draw_training(axes, runs)
    fig.tight_layout()
    return fig


class LiveTrainingPlot:
    """A training callback that redraws the loss/eta/energy-gap panels in place.

    ``live = LiveTrainingPlot(); train(..., callback=live)``; ``live.rows`` keeps the log rows.
    Redraws at most every ``min_interval_s`` seconds (and once more on ``close()``).
    """

    def __init__(self, label: str = "run", min_interval_s: float = 2.0):
        from IPython.display import display

        self.label, self.min_interval_s, self.rows = label, min_interval_s, []
        self.fig, self.axes = plt.subplots(1, 3, figsize=(16, 4.2))
        plt.close(self.fig)  # shown through the display handle only, not again at the cell's end
        self._handle = display(self.fig, display_id=True)
        self._last = 0.0

    def __call__(self, row: dict) -> None:
        self.rows.append(row)
        if time.time() - self._last >= self.min_interval_s:
            self._redraw()

    def _redraw(self) -> None:
        _draw_training(self.axes, {self.label: self.rows})
        self.fig.tight_layout()
        if self._handle is not None:
            self._handle.update(self.fig)
        self._last = time.time()

    def close(self) -> None:
        """Final redraw with every row."""
        self._redraw()


def plot_projector_ablation(runs: dict):
    """Paper Fig. 2: the training loss with and without the projector, ``{label: rows}``."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=FIGSIZE)
    for i, (label, rows) in enumerate(runs.items()):
        step = _col(rows, "step")
        a1.plot(step, _col(rows, "loss"), color=f"C{i}", label=label)
        a2.plot(step, _col(rows, "eta"), color=f"C{i}", label=label)
    a1.set_yscale("log")
    a1.set_ylabel("training loss (sum over T steps)")
    a1.set_title("training loss")
    a2.set_ylabel("eta (step size)")
    a2.set_title("learnable step size")
    for ax in (a1, a2):
        ax.set_xlabel("gradient update")
        ax.legend()
    fig.tight_layout()
    return fig
