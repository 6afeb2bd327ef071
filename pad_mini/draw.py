"""Figures and tables as pure matplotlib on arrays: the env and the datasets (notebooks 00-01), and what
every figure shares (style, colours, units, tables, a 2-D PCA). The method never imports this module.

Nothing here makes an env, trains or loads a checkpoint (``pad_mini.lessons`` does that); every input
is an argument. Positions in the state are OGBench's ``(p - [0.425, 0, 0]) * 10`` (``p`` in metres);
``obs_xyz_to_m`` undoes that. The other figures, by concern:

    draw_model     the energy network and its training windows (notebooks 02-03)
    draw_planning  refinement, landscapes, inverse dynamics, lambda in closed loop (notebooks 04-05)
    draw_results   training logs and curves, success per task, episode lengths (notebooks 03, 05-07, README)

    00  layout_table, action_table, plot_task_gallery, plot_success_trace
    01  plot_coverage, coverage_fraction, outside_fraction, plot_motion_stats, plot_action_histograms,
        action_stats_table, plot_episode_timeline
    02  show_shapes, parameter_table, config_diff_table
    all markdown_table, part_xyz_m, style, COLORS, PCA2
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .layout import ACTION_DIM, FPS, OBS_LAYOUT, SUCCESS_RADIUS_M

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
ACTION_NAMES = tuple(a[0] for a in ACTION_DESCRIPTIONS)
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
COLORS = {"play": "tab:blue", "noisy": "tab:orange"}  # one colour per dataset, in every notebook
KINDS = tuple(COLORS)


def style() -> None:
    """Readable defaults for every figure."""
    plt.rcParams.update({"figure.dpi": 100, "font.size": 11, "axes.grid": True, "grid.alpha": 0.3,
                         "axes.titlesize": 11, "legend.fontsize": 9})


def kind_of(name: str) -> str:
    """'play' or 'noisy' from a dataset, env or checkpoint name."""
    return "noisy" if "noisy" in str(name) else "play"


def _color(name: str, i: int):
    """The colour of the dataset ``name`` names (``COLORS``), else matplotlib's ``C{i}``."""
    return next((c for k, c in COLORS.items() if k in name), f"C{i}")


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


class PCA2:
    """The plane of the top two principal components of latents ``z (N, D)`` (numpy's SVD), fitted in
    their dtype: encoded dataset states (notebook 04, the manifold the projector should keep plans on)
    or clean training latents (notebook 03). ``explained``: the share of the variance each carries."""

    def __init__(self, z: np.ndarray):
        self.mean = z.mean(0)
        _, sv, vt = np.linalg.svd(z - self.mean, full_matrices=False)
        self.components, self.explained = vt[:2], sv[:2] ** 2 / (sv ** 2).sum()   # (2, D), (2,)

    def __call__(self, z) -> np.ndarray:
        """(..., D) -> (..., 2)."""
        return (np.asarray(z) - self.mean) @ self.components.T


# ----------------------------------------------------------------------------------------------
# 00: the tasks, an episode
# ----------------------------------------------------------------------------------------------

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


# ----------------------------------------------------------------------------------------------
# 01: datasets
# ----------------------------------------------------------------------------------------------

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


# ----------------------------------------------------------------------------------------------
# 02: the model's size and settings
# ----------------------------------------------------------------------------------------------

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
