"""Plots, tables and notebook glue for notebooks 00-03 (the method never imports this).

Nothing here trains a model or runs at import; every path is an argument. Positions in the state
are OGBench's ``(p - [0.425, 0, 0]) * 10`` (``p`` in metres); ``obs_xyz_to_m`` undoes that.

    00  layout_table, action_table, task_frames, plot_task_gallery, record_oracle_episode, plot_success_trace
    01  plot_coverage, coverage_fraction, plot_motion_stats, plot_action_histograms,
        action_stats_table, plot_episode_timeline
    02  show_shapes, plot_token_layout, plot_lambda_embedding, parameter_table, config_diff_table, plot_energies
    03  plot_arccos, window_indices, plot_relabeled_window, plot_corruption_pca, read_log, smooth, plot_training_logs
"""
from __future__ import annotations

import json
import warnings
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from .layout import ACTION_DIM, OBS_LAYOUT, SUCCESS_RADIUS_M, TASK_NAMES

FPS = 20  # cube-single runs at 20 Hz (one step = 0.05 s)
OBS_OFFSET_M, OBS_SCALE = np.array([0.425, 0.0, 0.0]), 10.0  # OGBench: obs xyz = (p - offset) * 10
FIGSIZE = (11, 4)  # one row of panels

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
WORKSPACE_XY_M = ((0.2, 0.65), (-0.4, 0.4))  # OGBench's workspace (0.25-0.6, +-0.35) plus a margin
SAMPLING_BOX_XY_M = ((0.3, 0.55), (-0.3, 0.3))  # where OGBench draws cube starts and targets (manipspace_env)
DATASET_COLORS = {"play": "tab:blue", "noisy": "tab:orange"}


# ----------------------------------------------------------------------------------------
# units, tables, data
# ----------------------------------------------------------------------------------------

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

    cell = lambda x: f"{x:.3g}" if isinstance(x, float) else str(x)  # noqa: E731
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(cell(x) for x in r) + " |" for r in rows]
    return Markdown("\n".join(lines))


def layout_table(obs: np.ndarray | None = None):
    """The 28-d state as a table: indices, name, meaning, unit (and an example state's values)."""
    rows = []
    for name, sl in OBS_LAYOUT.items():
        idx = f"{sl.start}" if sl.stop - sl.start == 1 else f"{sl.start}:{sl.stop}"
        row = [idx, f"`{name}`", *OBS_DESCRIPTIONS[name]]
        if obs is not None:
            row.append(", ".join(f"{x:+.3f}" for x in np.asarray(obs)[sl]))
        rows.append(row)
    return markdown_table(["indices", "name", "meaning", "unit"] + (["example value"] if obs is not None else []), rows)


def action_table():
    """The 5-d action as a table."""
    return markdown_table(["index", "name", "meaning", "scale"],
                          [[i, f"`{n}`", m, s] for i, (n, m, s) in enumerate(ACTION_DESCRIPTIONS)])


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
    """Reset the evaluation env on each task: ``task_id, name, start_frame, goal_frame (size, size, 3),
    start_obs, goal_obs (28,)`` per task."""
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
    """Start (top row) and goal (bottom row) frames of the evaluation tasks (paper Fig. 4)."""
    n = len(items)
    fig, axes = plt.subplots(2, n, figsize=(2.6 * n, 5.6), squeeze=False)
    for j, it in enumerate(items):
        for i, (frame, ob, what) in enumerate([(it["start_frame"], it["start_obs"], f"{it['name']}\nstart"),
                                               (it["goal_frame"], it["goal_obs"], "goal")]):
            c = part_xyz_m(ob)
            axes[i, j].imshow(frame)
            axes[i, j].set_title(f"{what}: cube ({c[0]:.2f}, {c[1]:+.2f}) m", fontsize=9)
            axes[i, j].set_xticks([])
            axes[i, j].set_yticks([])
    axes[0, 0].set_ylabel("start (env.render())")
    axes[1, 0].set_ylabel("goal (info['goal_rendered'])")
    fig.tight_layout()
    return fig


def record_oracle_episode(task_id: int = 1, seed: int = 0, size: int = 200, every: int = 1,
                          max_steps: int = 300, noise: float = 0.1) -> dict:
    """Let OGBench's plan oracle (the one that made the play data) solve one evaluation task.

    The oracle reads privileged state, which only the ``data_collection`` env gives, so we
    build that env with rendering, put the cube at the task's start (+-1 cm jitter, as the
    evaluation env does) and the target at its goal, and roll out until the oracle is done.
    Returns ``frames (T', size, size, 3)`` (every ``every``-th step), ``dist_m (T,)`` cube-target
    distance, ``success (T,)``, ``obs (T+1, 28)``, ``actions (T, 5)``, ``fps``, ``task_id``.
    """
    from .rendering import setup_headless_gl

    setup_headless_gl()  # MUJOCO_GL must be chosen before mujoco is imported
    import gymnasium
    import mujoco
    import ogbench.manipspace  # noqa: F401  (registers cube-single-v0)
    from ogbench.manipspace.oracles.plan.cube_plan import CubePlanOracle

    (x0, y0), (xg, yg) = TASK_XY_M[task_id]
    with warnings.catch_warnings():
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
    return dict(frames=np.stack(frames), dist_m=np.array(dist), success=np.array(success), obs=np.stack(obs),
                actions=np.stack(actions), fps=max(1, round(FPS / every)), task_id=task_id)


def plot_success_trace(ep: dict):
    """Cube-target distance over an episode, the 4 cm success radius, ``info['success']``, cube height."""
    t = np.arange(1, len(ep["dist_m"]) + 1) / FPS
    fig, (a1, a2) = plt.subplots(1, 2, figsize=FIGSIZE)
    a1.plot(t, ep["dist_m"] * 100, label="cube - target distance")
    a1.axhline(SUCCESS_RADIUS_M * 100, color="k", ls="--", label=f"success radius {SUCCESS_RADIUS_M * 100:.0f} cm")
    a1.fill_between(t, 0, ep["dist_m"].max() * 100, where=ep["success"], color="tab:green", alpha=0.2,
                    label="info['success'] is True")
    a1.set_ylabel("distance (cm)")
    a1.set_title(f"task {ep['task_id']}: is the cube at the target?")
    a1.legend()
    a2.plot(t, part_xyz_m(ep["obs"][1:])[:, 2] * 100, color="tab:red")
    a2.set_ylabel("cube height z (cm)")
    a2.set_title("cube height: pick, carry, place")
    for ax in (a1, a2):
        ax.set_xlabel("time (s)")
    fig.tight_layout()
    return fig


# ----------------------------------------------------------------------------------------
# 01: datasets
# ----------------------------------------------------------------------------------------

def _color(name: str, i: int):
    return next((c for k, c in DATASET_COLORS.items() if k in name), f"C{i}")


def coverage_fraction(obs: np.ndarray, part: str = "cube", bins: int = 40, box=WORKSPACE_XY_M) -> float:
    """Fraction of the ``bins x bins`` xy cells of ``box`` (m; default the drawn workspace) that ``part``
    visits at least once. ``box=SAMPLING_BOX_XY_M``: the region the cube's targets are drawn from."""
    xy = part_xyz_m(obs, part)[:, :2]
    h, _, _ = np.histogram2d(xy[:, 0], xy[:, 1], bins=bins, range=box)
    return float((h > 0).mean())


def outside_fraction(obs: np.ndarray, part: str = "cube", box=SAMPLING_BOX_XY_M) -> float:
    """Fraction of rows whose ``part`` xy lies outside ``box`` (m)."""
    xy = part_xyz_m(obs, part)[:, :2]
    (x0, x1), (y0, y1) = box
    return float(np.mean((xy[:, 0] < x0) | (xy[:, 0] > x1) | (xy[:, 1] < y0) | (xy[:, 1] > y1)))


def plot_coverage(datasets: dict, bins: int = 60):
    """Where the cube and the effector go: log-density of xy positions (m), one row per dataset,
    with the five evaluation tasks as arrows."""
    from matplotlib.colors import LogNorm

    fig, axes = plt.subplots(len(datasets), 2, figsize=(10, 4.4 * len(datasets)), squeeze=False)
    for i, (name, obs) in enumerate(datasets.items()):
        for j, part in enumerate(("cube", "effector")):
            ax = axes[i, j]
            xy = part_xyz_m(obs, part)[:, :2]
            h, xe, ye = np.histogram2d(xy[:, 0], xy[:, 1], bins=bins, range=WORKSPACE_XY_M)
            im = ax.pcolormesh(xe, ye, np.where(h > 0, h / max(h.sum(), 1), np.nan).T, norm=LogNorm())
            fig.colorbar(im, ax=ax, label="fraction of rows")
            (bx0, bx1), (by0, by1) = SAMPLING_BOX_XY_M
            ax.plot([bx0, bx1, bx1, bx0, bx0], [by0, by0, by1, by1, by0], "k--", lw=1,
                    label="where starts and targets are drawn" if i == j == 0 else None)
            for s, g in TASK_XY_M.values():
                ax.annotate("", xy=g, xytext=s, arrowprops=dict(arrowstyle="->", color="crimson", lw=1.4))
                ax.plot(*s, "o", color="crimson", ms=4)
            ax.set(xlim=WORKSPACE_XY_M[0], ylim=WORKSPACE_XY_M[1], aspect="equal", facecolor="0.93",
                   xlabel="x (m)", ylabel="y (m)",
                   title=f"{name}: {part} xy; cells visited: {coverage_fraction(obs, part):.0%} of the "
                         f"panel's 40x40,\n{coverage_fraction(obs, part, 20, SAMPLING_BOX_XY_M):.0%} of the "
                         "dashed box's 20x20")
    fig.text(0.5, 0.005, "red arrows: the five evaluation tasks (cube start -> goal); dashed: the box OGBench draws "
             "cube starts and targets from", ha="center")
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    return fig


def plot_motion_stats(datasets: dict):
    """How states follow each other inside episodes: effector speed (m/s), effector acceleration
    (m/s^2, second differences) and joint speed (rad/s), log density. No difference crosses an
    episode end (``valids``)."""
    panels = [("effector speed (m/s)", 1.2), ("effector acceleration (m/s$^2$)", 30),
              ("joint speed |dq/dt| (rad/s)", 6)]
    fig, axes = plt.subplots(1, 3, figsize=(15, 3.8))
    for i, (name, d) in enumerate(datasets.items()):
        obs, valid = np.asarray(d["observations"]), np.asarray(d["valids"]) > 0
        v = np.diff(part_xyz_m(obs, "effector"), axis=0) * FPS             # (N-1, 3): row t -> t+1
        a = np.diff(v, axis=0) * FPS                                        # (N-2, 3)
        stats = [np.linalg.norm(v, axis=1)[valid[:-1]], np.linalg.norm(a, axis=1)[valid[:-2] & valid[1:-1]],
                 np.linalg.norm(obs[:, OBS_LAYOUT["joint_vel"]], axis=1)]
        for ax, x, (label, hi) in zip(axes, stats, panels):
            ax.hist(x, bins=80, range=(0, hi), density=True, histtype="step", lw=1.6, color=_color(name, i),
                    label=f"{name} (90th pct {np.percentile(x, 90):.2f})")
            ax.set(yscale="log", xlabel=label)
            ax.legend(fontsize=8)
    axes[0].set_ylabel("density (log scale)")
    fig.tight_layout()
    return fig


def plot_action_histograms(datasets: dict, bins: int = 51):
    """Histogram of every action dimension, datasets overlaid (log density shows the tails)."""
    fig, axes = plt.subplots(1, ACTION_DIM, figsize=(3.0 * ACTION_DIM, 3.6), sharey=True)
    edges = np.linspace(-1, 1, bins + 1)
    for i, (name, a) in enumerate(datasets.items()):
        for d in range(ACTION_DIM):
            axes[d].hist(np.asarray(a)[:, d], bins=edges, density=True, histtype="step", lw=1.6,
                         color=_color(name, i), label=name)
    for d, (nm, _, scale) in enumerate(ACTION_DESCRIPTIONS):
        axes[d].set(yscale="log", xlabel=f"{nm} (action units, {scale})", title=nm)
    axes[0].set_ylabel("density (log scale)")
    axes[-1].legend(fontsize=8)
    fig.tight_layout()
    return fig


def action_stats_table(datasets: dict):
    """Per-dimension mean, std and the fraction of clipped (|a| = 1) actions of each dataset."""
    rows = [[name, nm, float(np.mean(a[:, d])), float(np.std(a[:, d])), f"{(np.abs(a[:, d]) >= 0.999).mean():.1%}"]
            for name, a in datasets.items() for d, nm in enumerate(ACTION_NAMES)]
    return markdown_table(["dataset", "action", "mean", "std", "at +-1 (clipped)"], rows)


def plot_episode_timeline(datasets: dict, steps: int = 300):
    """The first ``steps`` rows of one episode of each dataset: cube height and gripper closure."""
    fig, axes = plt.subplots(1, 2, figsize=FIGSIZE)
    for i, (name, obs) in enumerate(datasets.items()):
        obs = np.asarray(obs)[:steps]
        t = np.arange(len(obs)) / FPS
        axes[0].plot(t, part_xyz_m(obs)[:, 2] * 100, color=_color(name, i), label=name)
        axes[1].plot(t, obs[:, OBS_LAYOUT["gripper_opening"]][:, 0], color=_color(name, i), label=name)
    axes[0].set(ylabel="cube height z (cm)", title="every bump is one pick-and-place")
    axes[1].set(ylabel="gripper closure (x 3, obs. units)", title="gripper: open / closed")
    for ax in axes:
        ax.set_xlabel("time in the episode (s)")
        ax.legend()
    fig.tight_layout()
    return fig


# ----------------------------------------------------------------------------------------
# 02: the energy model
# ----------------------------------------------------------------------------------------

def parameter_table(models: dict):
    """Trainable parameters of f, E, p and in total, one row per preset: ``{name: PaD}``."""
    rows = [[name, *(f"{v:,}" for v in m.count_by_part().values()), f"{m.num_parameters():,}",
             f"{m.num_parameters() / 1e6:.2f}M"] for name, m in models.items()]
    parts = next(iter(models.values())).count_by_part()
    return markdown_table(["preset", *parts, "total (with eta)", "millions"], rows)


def config_diff_table(a, b, names=("paper", "cpu")):
    """The fields where two ``ModelConfig`` differ, plus the env steps a plan and its past span."""
    from dataclasses import fields

    rows = [[f"`{f.name}`", getattr(a, f.name), getattr(b, f.name)] for f in fields(a)
            if getattr(a, f.name) != getattr(b, f.name)]
    rows.append(["env steps a plan spans (H x stride)", a.horizon * a.stride, b.horizon * b.stride])
    rows.append(["env steps of past context ((P_max - 1) x stride + 1)", (a.max_past - 1) * a.stride + 1,
                 (b.max_past - 1) * b.stride + 1])
    return markdown_table(["ModelConfig field", *names], rows)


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


# ----------------------------------------------------------------------------------------
# 03: training as inference
# ----------------------------------------------------------------------------------------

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
    z_cloud = np.asarray(z_cloud, dtype=np.float64)
    mu = z_cloud.mean(0)
    V = np.linalg.svd(z_cloud - mu, full_matrices=False)[2][:2].T        # (D, 2) top principal directions
    proj = lambda z: (np.asarray(z, dtype=np.float64) - mu) @ V  # noqa: E731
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
