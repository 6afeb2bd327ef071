"""What notebooks 04-06 and ``pad_mini.figures`` compute and draw.

    latent probe      ridge regression  f(s) -> cube and effector xyz (reads plans out of latent space)
    refinement        every candidate from z^(0) ~ N(0, I) through Eq. (1), in PCA and probe space
    landscapes        final energy against lambda over all B candidates (paper Fig. 3, bottom)
    closed loop       inverse-dynamics check, lambda over an episode (Fig. 3, left), success bars
    the paper         its Tables 1-4 and Fig. 7 numbers as constants, beside ours read from data/results

Symbols as everywhere: ``E`` environments (or start states), ``B`` candidates, ``P`` past length,
``H`` horizon, ``D`` latent dim, ``S`` state dim, ``A`` action dim, ``T`` refinement steps,
``K`` top-k, ``s`` stride (environment steps between two latents), ``N`` planned transitions
executed before replanning.

Positions are plotted in metres in the world frame: OGBench stores ``(p - [0.425, 0, 0]) * 10``.
"""
from __future__ import annotations

import json
import math
import re
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import torch

from .layout import OBS_LAYOUT, SUCCESS_RADIUS_M, TASK_IDS

ROOT = Path(__file__).resolve().parents[1]
RESULTS_DIR = ROOT / "data" / "results"
CHECKPOINT_DIR = ROOT / "data" / "checkpoints"
DATASET_DIR = ROOT / "data" / "datasets"
KINDS = ("play", "noisy")
CUBE, EFF = OBS_LAYOUT["cube_xyz"], OBS_LAYOUT["effector_xyz"]
XYZ_OFFSET = np.array([0.425, 0.0, 0.0])  # observation xyz = (p - offset) * 10
ACTION_NAMES = ("dx", "dy", "dz", "dyaw", "gripper")
DATASET_COLORS = {"play": "tab:blue", "noisy": "tab:orange"}  # as in notebooks 00-03


# ----------------------------------------------------------------------------------------------
# Paths, states and models
# ----------------------------------------------------------------------------------------------
def repo_path(p) -> Path:
    """An absolute path as given; a relative one resolved against the repository root
    (notebooks run inside ``notebooks/``, the CLI from the root: both mean the same file)."""
    p = Path(p)
    return p if p.is_absolute() else ROOT / p


def dataset_name(kind: str) -> str:
    return f"cube-single-{kind}-v0"


def kind_of(name: str) -> str:
    """'play' or 'noisy' from a dataset, env or checkpoint name."""
    return "noisy" if "noisy" in str(name) else "play"


def checkpoint_path(kind: str) -> Path:
    """The shipped CPU checkpoint of a dataset kind."""
    return CHECKPOINT_DIR / f"pad_cpu_cube-single-{kind}.pt"


def to_metres(xyz_obs: np.ndarray) -> np.ndarray:
    """Observation xyz (..., 3) -> world metres (..., 3)."""
    return np.asarray(xyz_obs) / 10.0 + XYZ_OFFSET


@dataclass
class States:
    """Raw dataset rows of a few episodes: what probes, landscapes and the g-check read."""

    obs: np.ndarray      # (N, S)
    actions: np.ndarray  # (N, A)
    bounds: np.ndarray   # (E, 2) start/end row of each episode
    source: str          # where they came from, for the notebook to say


def _bounds(terminals: np.ndarray) -> np.ndarray:
    ends = np.flatnonzero(terminals) + 1
    return np.stack([np.concatenate([[0], ends[:-1]]), ends], axis=1)


def load_states(dataset: str, episodes: int, rows: int = 1001, seed: int = 0, progress: bool = True) -> States:
    """``episodes`` held-out episodes of ``dataset`` (e.g. ``cube-single-play-v0``).

    The validation split ``data/datasets/<dataset>-val.npz`` if it exists (never used for
    training); otherwise freshly generated episodes of ``rows`` rows with OGBench's oracle,
    from episode index 10,000 on, so they never coincide with a stand-in's training episodes.
    """
    from . import data as data_mod

    path = DATASET_DIR / f"{dataset}-val.npz"
    if path.exists():
        with np.load(path) as f:
            term = f["terminals"]
            bounds = _bounds(term)[:episodes]
            n = int(bounds[-1, 1])
            return States(f["observations"][:n].astype(np.float32), f["actions"][:n].astype(np.float32),
                          bounds, f"{len(bounds)} validation episodes of {path.relative_to(ROOT)}")
    arrays, _ = data_mod.generate(data_mod.KINDS[dataset], episodes, seed, first_episode=10_000, rows=rows,
                                  progress=progress)
    return States(arrays["observations"], arrays["actions"], _bounds(arrays["terminals"]),
                  f"{episodes} freshly generated {dataset} episodes of {rows} rows (no dataset file found)")


@dataclass
class ModelChoice:
    """Which checkpoint a notebook uses, and whether it is a stand-in."""

    path: Path
    standin: bool
    note: str


def standin_checkpoint(dataset: str, steps: int = 300, episodes: int = 4, rows: int = 300, seed: int = 0,
                       progress: bool = True) -> Path:
    """Train the ``tiny`` preset for ``steps`` updates on freshly generated episodes; return its path.

    A stand-in so that every cell runs without the shipped checkpoint (CI has none): it shows the
    mechanics, not the results. Written to a fresh temporary folder, never into the repository.
    """
    from . import data as data_mod
    from .config import preset
    from .train import train

    work = Path(tempfile.mkdtemp(prefix="pad_mini_standin_"))
    arrays, _ = data_mod.generate(data_mod.KINDS[dataset], episodes, seed, rows=rows, progress=progress)
    data_path = work / f"{dataset}.npz"
    data_mod.save_atomic(data_path, arrays)
    cfg = preset("tiny")
    cfg = replace(cfg, train=replace(cfg.train, steps=steps))
    out = work / f"standin_tiny_{kind_of(dataset)}.pt"
    train(cfg, data_path, out, seed=seed, progress=progress)
    return out


def get_checkpoint(checkpoint, dataset: str, load_pretrained: bool = True, standin_steps: int = 300,
                   standin_episodes: int = 4, standin_rows: int = 300, seed: int = 0,
                   progress: bool = True) -> ModelChoice:
    """The shipped checkpoint if ``load_pretrained`` and it exists, else a freshly trained stand-in."""
    path = repo_path(checkpoint)
    if load_pretrained and path.exists():
        from .checkpoint import load_raw

        ck = load_raw(path)
        note = (f"Using {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}: preset "
                f"{ck['config']['name']!r}, {ck.get('step')} updates, "
                f"{(ck.get('wall_time_s') or 0) / 60:.0f} min of training.")
        print(note)
        return ModelChoice(path, False, note)
    why = "LOAD_PRETRAINED is False" if not load_pretrained else f"{path} does not exist yet"
    print(f"{why}: training a STAND-IN model (preset 'tiny', {standin_steps} updates on "
          f"{standin_episodes} generated episodes of {standin_rows} rows).")
    out = standin_checkpoint(dataset, standin_steps, standin_episodes, standin_rows, seed, progress)
    note = (f"STAND-IN: the 'tiny' preset after {standin_steps} updates on {standin_episodes * standin_rows} "
            f"generated rows ({why}). Its plots show how the machinery works, not what PaD achieves.")
    print(note)
    return ModelChoice(out, True, note)


@torch.no_grad()
def encode(planner, obs: np.ndarray, batch: int = 8192) -> np.ndarray:
    """f(norm(s)) for raw states (N, S) -> latents (N, D)."""
    dev = planner.device
    out = [planner.model.encoder(planner.norm(torch.as_tensor(obs[i:i + batch], dtype=torch.float32).to(dev))).cpu()
           for i in range(0, len(obs), batch)]
    return torch.cat(out).numpy()


def past_window(obs: np.ndarray, t: int, stride: int, max_past: int, first_row: int = 0) -> np.ndarray:
    """The strided past window of row t: states t-(P-1)s ... t, P <= max_past real states -> (P, S)."""
    idx = [t - k * stride for k in range(max_past - 1, -1, -1) if t - k * stride >= first_row]
    return obs[idx]


# ----------------------------------------------------------------------------------------------
# A linear probe: latent -> cube xyz and effector xyz
# ----------------------------------------------------------------------------------------------
PROBE_TARGETS = ("cube x", "cube y", "cube z", "effector x", "effector y", "effector z")


@dataclass
class LatentProbe:
    """y = [z, 1] W: reads cube and effector positions (world metres) out of a latent."""

    weight: np.ndarray              # (D + 1, 6)
    r2: dict                        # held-out R^2 per target
    rmse_m: dict                    # held-out RMSE per target (m)
    n_fit: int = 0
    n_test: int = 0

    def __call__(self, z) -> np.ndarray:
        """(..., D) latents -> (..., 6): cube xyz then effector xyz in metres."""
        z = np.asarray(z, dtype=np.float64)
        return np.concatenate([z, np.ones((*z.shape[:-1], 1))], -1) @ self.weight

    def table(self) -> str:
        """Markdown: held-out R^2 and RMSE per target."""
        rows = "\n".join(f"| {k} | {self.r2[k]:.3f} | {100 * self.rmse_m[k]:.1f} |" for k in PROBE_TARGETS)
        return (f"| target | held-out R² | held-out RMSE (cm) |\n|---|---|---|\n{rows}\n\n"
                f"Fitted on {self.n_fit:,} states, tested on {self.n_test:,} states of other episodes.")


def probe_targets(obs: np.ndarray) -> np.ndarray:
    """Raw states (N, S) -> (N, 6) cube xyz and effector xyz in world metres."""
    return np.concatenate([to_metres(obs[..., CUBE]), to_metres(obs[..., EFF])], -1)


def fit_probe(planner, states: States, alpha: float = 1e-2, holdout: float = 0.25) -> LatentProbe:
    """Ridge regression W = (X^T X + alpha I)^-1 X^T Y on encoded states, X = [f(s), 1].

    The last ``holdout`` fraction of episodes is kept out of the fit and scores it.
    """
    z, y = encode(planner, states.obs).astype(np.float64), probe_targets(states.obs)  # (N, D), (N, 6)
    n_test_eps = max(1, int(round(holdout * len(states.bounds)))) if len(states.bounds) > 1 else 0
    cut = int(states.bounds[-n_test_eps, 0]) if n_test_eps else int(0.75 * len(z))
    X = np.concatenate([z, np.ones((len(z), 1))], 1)                                        # (N, D + 1)
    Xf, yf, Xt, yt = X[:cut], y[:cut], X[cut:], y[cut:]
    reg = alpha * len(Xf) * np.eye(X.shape[1])
    reg[-1, -1] = 0.0                                                                       # no penalty on the bias
    W = np.linalg.solve(Xf.T @ Xf + reg, Xf.T @ yf)                                        # (D + 1, 6)
    err = Xt @ W - yt
    r2 = 1 - (err ** 2).sum(0) / np.maximum(((yt - yt.mean(0)) ** 2).sum(0), 1e-12)
    rmse = np.sqrt((err ** 2).mean(0))
    return LatentProbe(W, dict(zip(PROBE_TARGETS, r2)), dict(zip(PROBE_TARGETS, rmse)), len(Xf), len(Xt))


# ----------------------------------------------------------------------------------------------
# Refinement: candidates from noise to plans
# ----------------------------------------------------------------------------------------------
class PCA2:
    """A 2-D PCA fitted on encoded dataset states (the manifold the projector should keep plans on)."""

    def __init__(self, z: np.ndarray):
        self.mean = z.mean(0)
        _, sv, vt = np.linalg.svd(z - self.mean, full_matrices=False)
        self.components = vt[:2]                                     # (2, D)
        self.explained = (sv[:2] ** 2) / (sv ** 2).sum()

    def __call__(self, z) -> np.ndarray:
        """(..., D) -> (..., 2)."""
        return (np.asarray(z) - self.mean) @ self.components.T


def manifold_distance(z: np.ndarray, z_data: np.ndarray, max_data: int = 4000, seed: int = 0) -> np.ndarray:
    """Distance from each latent (M, D) to its nearest encoded dataset state -> (M,)."""
    rng = np.random.default_rng(seed)
    if len(z_data) > max_data:
        z_data = z_data[rng.choice(len(z_data), max_data, replace=False)]
    ref = torch.as_tensor(z_data, dtype=torch.float32)
    q = torch.as_tensor(np.asarray(z).reshape(-1, ref.shape[1]), dtype=torch.float32)
    return torch.cat([torch.cdist(q[i:i + 2048], ref).min(1).values for i in range(0, len(q), 2048)]).numpy()


@torch.no_grad()
def refinement_energies(planner, plan, goal_obs) -> np.ndarray:
    """E(z^(t) | z_past, s_g, lambda) of every candidate before and after every step -> (T+1, E, B)."""
    E, B = plan.lam.shape
    _, _, H, D = plan.latents[0].shape
    dev = planner.device
    z_past = plan.z_past.to(dev).repeat_interleave(B, 0)                                   # (E*B, P_max, D)
    goal = planner.norm(torch.as_tensor(np.asarray(goal_obs), dtype=torch.float32).reshape(E, -1).to(dev))
    goal = goal.repeat_interleave(B, 0)                                                    # (E*B, S)
    lam = plan.lam.to(dev).reshape(-1)                                                     # (E*B,)
    return np.stack([planner.model.energy(z.to(dev).reshape(E * B, H, D), z_past, goal, lam).view(E, B).cpu().numpy()
                     for z in plan.latents])


def plan_from_states(planner, states: States, t: int, t_goal: int, episode: int | None = None):
    """One recorded plan (E = 1) from dataset row ``t`` towards the state at row ``t_goal``."""
    s, P = planner.model.cfg.stride, planner.model.cfg.max_past
    first = 0 if episode is None else int(states.bounds[episode, 0])
    past = torch.as_tensor(past_window(states.obs, t, s, P, first))[None]                  # (1, P, S)
    goal = torch.as_tensor(states.obs[t_goal])[None]                                       # (1, S)
    return planner.plan(past, goal, record=True)


def future_states(states: States, t: int, stride: int, horizon: int, episode: int) -> np.ndarray:
    """What the demonstrator did after row t: states t+s, ..., t+Hs inside the episode -> (H', S)."""
    idx = t + stride * np.arange(1, horizon + 1)
    return states.obs[idx[idx < states.bounds[episode, 1]]]


def lambda_to_steps(lam, cfg) -> np.ndarray:
    """lambda -> environment steps from the current state to the goal state in training (Sec. 4.3):
    G = G_lo + lambda (H - G_lo) latents (G_lo = P_max in the paper), s env steps each."""
    return cfg.stride * (cfg.goal_lo + np.asarray(lam) * (cfg.horizon - cfg.goal_lo))


def steps_to_lambda(steps, cfg) -> np.ndarray:
    """The inverse of ``lambda_to_steps`` (unclipped: < 0 or > 1 means outside the trained range)."""
    return (np.asarray(steps) / cfg.stride - cfg.goal_lo) / (cfg.horizon - cfg.goal_lo)


def find_moving_segment(states: States, span: int, stride: int, max_past: int, settle: int = 4) -> dict:
    """A dataset segment in which the demonstrator moved the cube: the fixed goal of the landscape sweep.

    Scans every episode for the row ``t_goal`` at which the cube comes to rest after moving, maximising
    its displacement over the ``span`` rows before; ``t_arrive`` is the first row the cube is within the success radius
    of where it ends. Returns ``episode, t_goal, t_arrive, t_first`` (earliest start with a full past).
    """
    best = None
    for e, (a, b) in enumerate(states.bounds):
        c = states.obs[a:b, CUBE]                                                          # (L, 3) obs units
        lo = (max_past - 1) * stride + span
        for tg in range(lo, len(c) - settle):
            rest = np.linalg.norm(c[tg + settle] - c[tg]) < 0.02                           # settled from here on
            arrived = np.linalg.norm(c[tg] - c[tg - 1]) > 0.01                             # ... and moving just before
            move = float(np.linalg.norm(c[tg] - c[tg - span]))
            if rest and arrived and (best is None or move > best[0]):
                best = (move, e, tg)
    if best is None:                                                                        # nothing settles: any row
        e, (a, b) = 0, states.bounds[0]
        best = (0.0, 0, min(int(b - a) - 1, (max_past - 1) * stride + span))
    move, e, tg = best
    a = int(states.bounds[e, 0])
    first = max(0, tg - span)
    c = states.obs[a:a + tg + 1, CUBE]
    near = np.flatnonzero(np.linalg.norm(c[first:] - c[tg], axis=1) < 10 * SUCCESS_RADIUS_M)  # obs units
    t_arrive = first + (int(near[0]) if len(near) else tg - first)
    return dict(episode=e, t_goal=a + tg, t_arrive=a + t_arrive, t_first=a + first, cube_move_m=move / 10.0)


def landscape_sweep(planner, states: States, segment: dict, n_starts: int = 5):
    """Plans from ``n_starts`` rows along the segment towards its fixed goal, in ONE batched call.

    Returns ``(plan (E = n_starts), starts (E,) rows, steps_to_arrival (E,))``.
    """
    s, P = planner.model.cfg.stride, planner.model.cfg.max_past
    t_first, t_arrive = segment["t_first"], segment["t_arrive"]
    last = max(t_first, t_arrive - s)
    starts = np.unique(np.round(np.linspace(t_first, last, n_starts)).astype(int))
    from .planner import pad_past

    first_row = int(states.bounds[segment["episode"], 0])
    pasts = torch.cat([pad_past(torch.as_tensor(past_window(states.obs, int(t), s, P, first_row))[None], P)
                       for t in starts])                                                    # (E, P_max, S)
    goal = torch.as_tensor(states.obs[segment["t_goal"]])[None].expand(len(starts), -1)    # (E, S)
    plan = planner.plan(pasts, goal, record=False)
    return plan, starts, t_arrive - starts


def lambda_trend(planner, states: States, span: int, n_starts: int = 6, max_segments: int = 30,
                 min_move_m: float = 0.1) -> dict:
    """``landscape_sweep`` on one segment per episode (where the cube moves >= ``min_move_m``): the
    mean top-K lambda and the lambda of the lowest energy against the steps left, pooled.

    Returns arrays ``steps``, ``topk_lam``, ``best_lam`` (one entry per start) and ``corr`` (one per
    segment: correlation of mean top-K lambda with steps left; > 0 means lambda shrinks near the goal).
    """
    mc = planner.model.cfg
    out = dict(steps=[], topk_lam=[], best_lam=[], corr=[], episodes=[])
    for e, (a, b) in enumerate(states.bounds):
        if len(out["corr"]) >= max_segments:
            break
        sub = States(states.obs[a:b], states.actions[a:b], np.array([[0, b - a]]), states.source)
        seg = find_moving_segment(sub, span, mc.stride, mc.max_past)
        if seg["cube_move_m"] < min_move_m:
            continue
        plan, _, d = landscape_sweep(planner, sub, seg, n_starts)
        lam = plan.lam.numpy()
        tk = np.take_along_axis(lam, plan.top_k.numpy(), 1).mean(1)                        # (E,)
        out["steps"] += list(d)
        out["topk_lam"] += list(tk)
        out["best_lam"] += list(lam[np.arange(len(d)), plan.energy.numpy().argmin(1)])
        out["corr"].append(float(np.corrcoef(d, tk)[0, 1]) if len(d) > 2 else np.nan)
        out["episodes"].append(e)
    return {k: np.asarray(v) for k, v in out.items()}


def plot_lambda_trend(trend: dict, cfg):
    """Pooled over segments: mean top-K lambda against the steps left, and the per-segment correlations."""
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4), gridspec_kw=dict(width_ratios=[2, 1]))
    d, tk = trend["steps"], trend["topk_lam"]
    ax.plot(d, tk, "o", c="tab:orange", alpha=0.5, label="mean top-K λ (one start of one segment)")
    ax.plot(d, trend["best_lam"], "x", c="k", alpha=0.4, label="λ of the lowest energy")
    edges = np.linspace(0, d.max() + 1, 7)
    mids = [(0.5 * (a + b), tk[(d >= a) & (d < b)].mean()) for a, b in zip(edges[:-1], edges[1:]) if ((d >= a) & (d < b)).any()]
    ax.plot(*np.array(mids).T, "-", c="tab:red", lw=2.5, label="mean top-K λ, binned")
    dd = np.linspace(0, d.max(), 100)
    ax.plot(dd, np.clip(steps_to_lambda(dd, cfg), 0, 1), "--", c="k", label="λ matching the steps left")
    ax.set_xlabel("env steps the demonstrator still needed")
    ax.set_ylabel("λ")
    ax.set_ylim(-0.05, 1.05)
    ax.set_title(f"{len(trend['corr'])} segments of held-out episodes")
    ax.legend(fontsize=8)
    c = trend["corr"][np.isfinite(trend["corr"])]
    ax2.hist(c, bins=np.linspace(-1, 1, 11), color="tab:orange", alpha=0.7)
    ax2.axvline(0, c="k", lw=1)
    ax2.axvline(c.mean() if len(c) else 0, c="tab:red", lw=2, label=f"mean {c.mean() if len(c) else float('nan'):+.2f}")
    ax2.set_xlabel("correlation of top-K λ with steps left, per segment")
    ax2.set_ylabel("segments")
    ax2.set_title("> 0: λ shrinks as the goal nears")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    return fig


# ----------------------------------------------------------------------------------------------
# Plots of refinement and landscapes
# ----------------------------------------------------------------------------------------------
def style() -> None:
    """Readable defaults for every figure of the notebooks."""
    import matplotlib.pyplot as plt

    plt.rcParams.update({"figure.dpi": 100, "font.size": 11, "axes.grid": True, "grid.alpha": 0.3,
                         "axes.titlesize": 11, "legend.fontsize": 9, "figure.autolayout": False})


def plot_refinement_pca(plan, pca: PCA2, z_data: np.ndarray, z_goal=None, max_points: int = 4000, seed: int = 0):
    """One panel per refinement step: all candidates' latents (B*H points), the top-K and the chosen
    plan as paths, over the encoded dataset states, in the dataset's first two principal components."""
    import matplotlib.pyplot as plt

    rng = np.random.default_rng(seed)
    T1 = len(plan.latents)
    fig, axes = plt.subplots(1, T1, figsize=(4.6 * T1, 4.4), sharex=True, sharey=True)
    axes = np.atleast_1d(axes)
    d2 = pca(z_data[rng.choice(len(z_data), min(len(z_data), max_points), replace=False)])
    past2 = pca(plan.z_past[0].numpy())
    chosen, top = int(plan.chosen[0]), plan.top_k[0].numpy()
    for t, (ax, z) in enumerate(zip(axes, plan.latents)):
        z = z[0].numpy()                                                                    # (B, H, D)
        flat = z.reshape(-1, z.shape[-1])
        dist = manifold_distance(flat, z_data).mean()
        pts = pca(flat[rng.choice(len(flat), min(len(flat), max_points), replace=False)])
        ax.scatter(*d2.T, s=3, c="0.75", label="encoded dataset states f(s)", rasterized=True)
        ax.scatter(*pts.T, s=3, c="tab:blue", alpha=0.25, label="all candidates' latents", rasterized=True)
        for j, k in enumerate(top):
            if k != chosen:
                ax.plot(*pca(z[k]).T, c="tab:orange", lw=1, alpha=0.8, label="top-K paths" if j == 0 else None)
        ax.plot(*pca(z[chosen]).T, "-o", c="tab:red", ms=3, lw=1.8, label="chosen plan")
        ax.plot(*past2.T, "s", c="k", ms=6, label="z_past")
        if z_goal is not None:
            ax.plot(*pca(np.asarray(z_goal)).T, "*", c="gold", mec="k", ms=16, label="f(s_g)")
        name = "z$^{(0)}$ ~ N(0, I)" if t == 0 else f"z$^{{({t})}}$ after step {t} of Eq. (1)"
        ax.set_title(f"{name}\nmean distance to nearest data latent: {dist:.2f}")
        ax.set_xlabel(f"PC 1 ({100 * pca.explained[0]:.0f}% of data variance; latent units)")
    axes[0].set_ylabel(f"PC 2 ({100 * pca.explained[1]:.0f}%; latent units)")
    h, l = axes[-1].get_legend_handles_labels()
    fig.legend(h, l, loc="lower center", ncol=len(l), markerscale=2, bbox_to_anchor=(0.5, 0.0))
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


def plot_probe_paths(plan, probe: LatentProbe, stride: int, start_obs, goal_obs, true_future=None):
    """The chosen candidate read out by the probe at every refinement step (top-down, metres), and
    its planned heights over time against what the demonstrator did (``true_future`` (H', S))."""
    import matplotlib.pyplot as plt

    T1 = len(plan.latents)
    chosen, top = int(plan.chosen[0]), plan.top_k[0].numpy()
    fig, axes = plt.subplots(1, T1 + 1, figsize=(4.2 * (T1 + 1), 4.4))
    start_c, start_e = to_metres(start_obs[CUBE]), to_metres(start_obs[EFF])
    goal_c = to_metres(goal_obs[CUBE])
    truth = probe_targets(true_future) if true_future is not None else None
    paths = [probe(z[0, chosen].numpy()) for z in plan.latents]                             # T+1 x (H, 6)
    # one square window for every panel, fitted to the refined plans (noise read-outs may fall outside)
    allxy = np.concatenate([p[:, [0, 1]] for p in paths[1:]] + [p[:, [3, 4]] for p in paths[1:]]
                           + [np.stack([start_c[:2], start_e[:2], goal_c[:2]])]
                           + ([truth[:, [0, 1]]] if truth is not None else []))
    mid = (allxy.min(0) + allxy.max(0)) / 2
    half = max(0.12, (allxy.max(0) - allxy.min(0)).max() / 2 + 0.04)
    lo, hi = mid - half, mid + half
    for t, (ax, p) in enumerate(zip(axes, paths)):
        if t == T1 - 1:
            for j, k in enumerate(top):
                if k != chosen:
                    q = probe(plan.latents[-1][0, k].numpy())
                    ax.plot(q[:, 0], q[:, 1], c="tab:orange", lw=1, alpha=0.6, label="top-K cube paths" if j == 0 else None)
        ax.plot(p[:, 3], p[:, 4], "-", c="tab:green", lw=1.5, label="planned effector")
        ax.plot(p[:, 0], p[:, 1], "-o", c="tab:red", ms=3, lw=1.5, label="planned cube")
        if truth is not None:
            ax.plot(truth[:, 0], truth[:, 1], "--", c="k", lw=1.2, label="demonstrator's cube")
        ax.plot(*start_c[:2], "s", c="tab:red", mec="k", ms=9, label="cube now")
        ax.plot(*start_e[:2], "^", c="tab:green", mec="k", ms=9, label="effector now")
        ax.add_patch(plt.Circle(goal_c[:2], SUCCESS_RADIUS_M, color="gold", alpha=0.5, label="goal (4 cm radius)"))
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_title("noise z$^{(0)}$" if t == 0 else f"after refinement step {t}")
    axes[0].set_ylabel("y (m)")
    h, l = axes[T1 - 1].get_legend_handles_labels()
    fig.legend(h, l, loc="lower center", ncol=len(l), fontsize=9, bbox_to_anchor=(0.5, 0.0))
    ax = axes[-1]
    steps = stride * np.arange(1, paths[-1].shape[0] + 1)
    ax.plot(steps, paths[-1][:, 2], "-", c="tab:red", label="planned cube z")
    ax.plot(steps, paths[-1][:, 5], "-", c="tab:green", label="planned effector z")
    if truth is not None:
        ts = stride * np.arange(1, len(truth) + 1)
        ax.plot(ts, truth[:, 2], "--", c="tab:red", label="demonstrator cube z")
        ax.plot(ts, truth[:, 5], "--", c="tab:green", label="demonstrator effector z")
    ax.set_xlabel("environment steps ahead")
    ax.set_ylabel("height z (m)")
    ax.set_title("final plan: heights over the horizon")
    ax.legend(fontsize=8)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


def plot_energy_descent(energies: np.ndarray, plan, ax=None):
    """Energy of every candidate before and after each refinement step (T+1, E, B), env 0."""
    import matplotlib.pyplot as plt

    ax = ax or plt.subplots(figsize=(5, 4))[1]
    T1 = energies.shape[0]
    e = energies[:, 0]                                                                      # (T+1, B)
    ax.plot(np.arange(T1), e, c="tab:blue", alpha=0.08, lw=1)
    ax.plot(np.arange(T1), np.median(e, 1), "-o", c="k", lw=2, label="median over candidates")
    ax.plot(np.arange(T1), e[:, int(plan.chosen[0])], "-o", c="tab:red", lw=2, label="chosen plan")
    ax.set_xticks(range(T1))
    ax.set_xlabel("refinement step t")
    ax.set_ylabel("energy E(z$^{(t)}$) (a.u.)")
    ax.set_title("does descent lower the energy?")
    ax.legend()
    return ax


def plot_landscape(plan, cfg, env: int = 0, ax=None, title: str | None = None, lam_true=None, legend=True):
    """Paper Fig. 3 (bottom): final energy against lambda for all B candidates of one environment;
    the K lowest in orange, the chosen plan as a star; top axis: lambda in environment steps."""
    import matplotlib.pyplot as plt

    ax = ax or plt.subplots(figsize=(5.5, 4))[1]
    lam, en = plan.lam[env].numpy(), plan.energy[env].numpy()
    top, ch = plan.top_k[env].numpy(), int(plan.chosen[env])
    ax.scatter(lam, en, s=10, c="tab:blue", alpha=0.45, label=f"all {len(lam)} candidates")
    edges = np.linspace(0, 1, 11)
    lows = [(0.5 * (a + b), en[(lam >= a) & (lam < b)].min()) for a, b in zip(edges[:-1], edges[1:])
            if ((lam >= a) & (lam < b)).any()]
    ax.plot(*np.array(lows).T, "-", c="k", lw=1, alpha=0.7, label="lowest energy per 0.1 of λ")
    lo_e, q98 = en.min(), np.quantile(en, 0.98)
    if en.max() > q98 + 0.5 * (q98 - lo_e):                    # a few far outliers: keep the low end readable
        ax.set_ylim(lo_e - 0.05 * (q98 - lo_e), q98 + 0.15 * (q98 - lo_e))
        ax.annotate(f"{int((en > q98 + 0.15 * (q98 - lo_e)).sum())} above, up to {en.max():.0f}", (0.98, 0.97),
                    xycoords="axes fraction", ha="right", va="top", fontsize=8, color="0.3")
    ax.scatter(lam[top], en[top], s=40, facecolor="none", edgecolor="tab:orange", lw=1.8, label=f"top-{len(top)}")
    ax.scatter(lam[ch], en[ch], s=200, marker="*", c="tab:red", edgecolor="k", zorder=5, label="chosen")
    if lam_true is not None:
        ax.axvline(float(np.clip(lam_true, 0, 1)), ls="--", c="k", lw=1,
                   label="λ of the true time to goal" + (" (clipped)" if not 0 <= lam_true <= 1 else ""))
    ax.set_xlim(-0.02, 1.02)
    ax.set_xlabel("λ (normalised time-to-reach)")
    ax.set_ylabel("final energy E (a.u.)")
    sec = ax.secondary_xaxis("top", functions=(lambda l: lambda_to_steps(l, cfg), lambda st: steps_to_lambda(st, cfg)))
    sec.set_xlabel("goal index in training (env steps ahead)")
    if title:
        ax.set_title(title)
    if legend:
        ax.legend(fontsize=8)
    return ax


def plot_landscape_sweep(plan, cfg, starts, steps_to_goal):
    """One landscape per start along a trajectory with a fixed goal, then the chosen and top-K lambda
    against the steps the demonstrator still needed, with the lambda those steps would mean in training."""
    import matplotlib.pyplot as plt

    E = len(starts)
    fig, axes = plt.subplots(1, E + 1, figsize=(3.9 * (E + 1), 4.2))
    for i, ax in enumerate(axes[:-1]):
        plot_landscape(plan, cfg, env=i, ax=ax, lam_true=float(steps_to_lambda(steps_to_goal[i], cfg)),
                       title=f"{steps_to_goal[i]} env steps to the goal", legend=(i == 0))
        if i:
            ax.set_ylabel("")
    ax = axes[-1]
    top_lam = np.take_along_axis(plan.lam.numpy(), plan.top_k.numpy(), 1)                  # (E, K)
    ch_lam = plan.lam.numpy()[np.arange(E), plan.chosen.numpy()]
    d = np.asarray(steps_to_goal)
    for i in range(E):
        ax.plot([d[i]] * top_lam.shape[1], top_lam[i], "o", mfc="none", c="tab:orange", label="top-K λ" if i == 0 else None)
    best_lam = plan.lam.numpy()[np.arange(E), plan.energy.numpy().argmin(1)]
    ax.plot(d, best_lam, "x", c="k", ms=9, mew=2, label="λ of the lowest energy")
    ax.plot(d, ch_lam, "*-", c="tab:red", ms=13, mec="k", label="chosen λ")
    dd = np.linspace(0, max(d.max(), 1), 100)
    ax.plot(dd, np.clip(steps_to_lambda(dd, cfg), 0, 1), "--", c="k", label="λ matching the steps left")
    ax.set_xlabel("env steps the demonstrator still needed")
    ax.set_ylabel("λ")
    ax.set_ylim(-0.05, 1.05)
    ax.set_title("λ as the goal comes nearer")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


# ----------------------------------------------------------------------------------------------
# Closed loop: inverse dynamics, one traced episode, evaluation with videos
# ----------------------------------------------------------------------------------------------
@torch.no_grad()
def idm_check(planner, states: States) -> dict:
    """g(z_t, z_{t+k s}) on encoded dataset pairs against the s actions the dataset took after s_t
    (k = g's ``gap``, 1 in the paper: the actions between the two states).

    Returns per-dimension R^2 and MSE, the MSE of always predicting the mean action, and
    ``pred``/``true`` (M, s, A) for plotting.
    """
    s = planner.model.cfg.stride
    ahead = s * planner.idm.gap                                                             # env steps to g's 2nd input
    z = torch.as_tensor(encode(planner, states.obs))                                        # (N, D)
    rows = np.concatenate([np.arange(a, b - ahead) for a, b in states.bounds])              # t with t+ks in episode
    pred = planner.idm(z[rows].to(planner.device), z[rows + ahead].to(planner.device)).cpu().numpy()  # (M, s, A)
    true = states.actions[rows[:, None] + np.arange(s)[None]]                              # (M, s, A)
    pred = np.clip(pred, -1, 1)
    mse = ((pred - true) ** 2).reshape(-1, true.shape[-1]).mean(0)
    var = true.reshape(-1, true.shape[-1]).var(0)
    return dict(rows=rows, pred=pred, true=true, mse=mse, mse_mean_action=var,
                r2=1 - mse / np.maximum(var, 1e-12), stride=s)


def plot_idm(check: dict, start: int = 0, length: int = 120):
    """Dataset actions against g's decoding over ``length`` env steps of the first episode."""
    import matplotlib.pyplot as plt

    s, rows = check["stride"], check["rows"]
    a = rows[0] + start
    k = np.flatnonzero((rows >= a) & (rows < a + length) & ((rows - a) % s == 0))        # back-to-back pairs
    t = (rows[k][:, None] + np.arange(s)[None]).reshape(-1)                                # (M * s,)
    pred, true = check["pred"][k].reshape(-1, 5), check["true"][k].reshape(-1, 5)
    fig, axes = plt.subplots(5, 1, figsize=(10, 8), sharex=True)
    for i, ax in enumerate(axes):
        ax.plot(t, true[:, i], c="k", lw=1.2, label="dataset action")
        ax.plot(t, pred[:, i], c="tab:red", lw=1.2, alpha=0.8, label="g(z$_t$, z$_{t+s}$)")
        ax.set_ylabel(f"{ACTION_NAMES[i]}\n(R² {check['r2'][i]:.2f})")
        ax.set_ylim(-1.1, 1.1)
    axes[0].legend(loc="upper right", ncol=2)
    axes[0].set_title("inverse dynamics on held-out dataset transitions (actions in [-1, 1])")
    axes[-1].set_xlabel("dataset row (env step)")
    fig.tight_layout()
    return fig


def plot_decoded_plan(actions: np.ndarray, executed: int, stride: int, ax=None):
    """The actions g decodes along a whole plan (H*s, A); only the first ``executed`` are ever run."""
    import matplotlib.pyplot as plt

    ax = ax or plt.subplots(figsize=(10, 3.6))[1]
    t = np.arange(len(actions))
    for i, name in enumerate(ACTION_NAMES):
        ax.plot(t, actions[:, i], lw=1.4, label=name)
    ax.axvspan(-0.5, executed - 0.5, color="gold", alpha=0.35, label=f"executed before replanning (N·s = {executed})")
    for k in range(0, len(actions) + 1, stride):
        ax.axvline(k - 0.5, c="0.85", lw=0.6, zorder=0)
    ax.set_xlim(-0.5, len(actions) - 0.5)
    ax.set_ylim(-1.05, 1.05)
    ax.set_xlabel("env step of the plan (thin lines: one planned latent every s steps)")
    ax.set_ylabel("action (normalised, [-1, 1])")
    ax.legend(ncol=3, fontsize=8, loc="lower right")
    ax.set_title("g decodes every planned transition; the agent runs only the first N of them")
    return ax


@dataclass
class EpisodeTrace:
    """One closed-loop episode, step by step (what paper Fig. 3 plots)."""

    task: int
    seed: int
    plan_steps: list = field(default_factory=list)     # env step of each replanning
    lam_chosen: list = field(default_factory=list)     # lambda of the chosen candidate at each replanning
    lam_topk: list = field(default_factory=list)       # (K,) lambdas of the top-K at each replanning
    energy_chosen: list = field(default_factory=list)  # its final energy
    cube_goal_m: list = field(default_factory=list)    # cube-goal distance (m) after every env step
    frames: dict = field(default_factory=dict)         # env step -> rendered frame (if rendering)
    plans: dict = field(default_factory=dict)          # env step -> the plan in force then
    goal_frame: np.ndarray | None = None
    success: bool = False
    length: int = 0


def trace_episode(agent, env_name: str, task: int, seed: int, render_every: int | None = None,
                  max_steps: int | None = None) -> EpisodeTrace:
    """Run one episode with an ``Agent`` and record lambda, energy and distance at each replanning.

    ``render_every``: also keep a frame (and the plan in force) every so many env steps, and at the end.
    """
    from .envs import make_eval_env

    render = render_every is not None
    env = make_eval_env(env_name, render=render)
    ob, info = env.reset(seed=seed, options=dict(task_id=task, render_goal=render))
    goal = info["goal"]
    agent.reset(goal)
    tr = EpisodeTrace(task, seed, goal_frame=info.get("goal_rendered"))
    last, t = None, 0
    while True:
        action = agent.act(ob)
        plan = agent.last_plan
        if plan is not last:                                           # a new plan was made at this step
            last, i = plan, int(plan.chosen[0])
            tr.plan_steps.append(t)
            tr.lam_chosen.append(float(plan.lam[0, i]))
            tr.lam_topk.append(plan.lam[0, plan.top_k[0]].numpy())
            tr.energy_chosen.append(float(plan.energy[0, i]))
        if render and t % render_every == 0:
            tr.frames[t], tr.plans[t] = env.render(), last
        ob, _, terminated, truncated, info = env.step(action)
        t += 1
        tr.cube_goal_m.append(float(np.linalg.norm(ob[CUBE] - goal[CUBE]) / 10))
        if terminated or truncated or (max_steps is not None and t >= max_steps):
            break
    if render:
        tr.frames[t], tr.plans[t] = env.render(), last
    env.close()
    tr.success, tr.length = bool(info["success"]), t
    return tr


def plot_lambda_trace(trace: EpisodeTrace, cfg, ax=None):
    """Paper Fig. 3 (left): the chosen lambda at each replanning, and the cube-goal distance."""
    import matplotlib.pyplot as plt

    ax = ax or plt.subplots(figsize=(9, 4))[1]
    ps = np.asarray(trace.plan_steps)
    topk = np.stack(trace.lam_topk)
    ax.plot(np.repeat(ps, topk.shape[1]), topk.reshape(-1), ".", c="tab:orange", alpha=0.5, ms=4, label="top-K λ")
    ax.plot(ps, trace.lam_chosen, "-", c="tab:red", lw=1.5, label="chosen λ")
    ax.set_xlabel("environment step")
    ax.set_ylabel("λ at each replanning")
    ax.set_ylim(-0.03, 1.03)
    ax2 = ax.twinx()
    ax2.plot(np.arange(1, len(trace.cube_goal_m) + 1), trace.cube_goal_m, c="tab:blue", lw=1.5, label="cube-goal distance")
    ax2.axhline(SUCCESS_RADIUS_M, ls=":", c="tab:blue", label="success radius (4 cm)")
    ax2.set_ylabel("cube-goal distance (m)", color="tab:blue")
    ax2.set_ylim(bottom=0)
    ax2.grid(False)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper right", fontsize=8)
    every = int(np.median(np.diff(ps))) if len(ps) > 1 else cfg.stride
    ax.set_title(f"task {trace.task}: {'success' if trace.success else 'failure'} after {trace.length} steps "
                 f"(a new plan every {every} env steps)")
    return ax


def pick_snapshots(trace: EpisodeTrace, n: int) -> list:
    """``n`` evenly spaced recorded steps, first and last included."""
    steps = sorted(trace.frames)
    idx = np.unique(np.round(np.linspace(0, len(steps) - 1, min(n, len(steps)))).astype(int))
    return [steps[i] for i in idx]


def plot_trace_snapshots(trace: EpisodeTrace, cfg, n: int = 4):
    """Paper Fig. 3 (right): frames of the episode (top) and the landscape in force then (bottom)."""
    import matplotlib.pyplot as plt

    steps = pick_snapshots(trace, n)
    fig, axes = plt.subplots(2, len(steps) + 1, figsize=(3.6 * (len(steps) + 1), 7.2),
                             gridspec_kw=dict(height_ratios=[1, 1]))
    axes[0, 0].imshow(trace.goal_frame)
    axes[0, 0].set_title("goal")
    axes[1, 0].axis("off")
    axes[1, 0].text(0.0, 0.5, "bottom row: final energy\nagainst λ of the plan\nin force at that step\n"
                    "(orange: top-K,\nstar: chosen)", fontsize=10, va="center")
    for j, st in enumerate(steps, start=1):
        axes[0, j].imshow(trace.frames[st])
        axes[0, j].set_title(f"step {st}")
        plot_landscape(trace.plans[st], cfg, ax=axes[1, j], legend=False)
        if j > 1:
            axes[1, j].set_ylabel("")
    for ax in axes[0]:
        ax.set_xticks([])
        ax.set_yticks([])
        ax.grid(False)
    fig.tight_layout()
    return fig


def image_strip(trace: EpisodeTrace, n: int = 6, title: str | None = None):
    """Goal frame then ``n`` frames of a traced episode, one row."""
    import matplotlib.pyplot as plt

    steps = pick_snapshots(trace, n)
    fig, axes = plt.subplots(1, len(steps) + 1, figsize=(2.6 * (len(steps) + 1), 3.0))
    for ax, img, name in zip(axes, [trace.goal_frame] + [trace.frames[s] for s in steps],
                             ["goal"] + [f"step {s}" for s in steps]):
        ax.imshow(img)
        ax.set_title(name)
        ax.axis("off")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def merge_results(parts: list) -> dict:
    """Merge result dicts of ``evaluate`` on disjoint task lists into one (tasks are independent:
    each task reseeds the planner and its episodes, so the merge equals one call over all tasks)."""
    if len(parts) == 1:
        return parts[0]
    out = dict(parts[0])
    per_task = {}
    for p in parts:
        per_task.update(p["per_task"])
    tasks = sorted(int(k) for k in per_task)
    out["per_task"] = {str(k): per_task[str(k)] for k in tasks}
    out["tasks"] = tasks
    out["overall_success"] = float(np.mean([t["success_rate"] for t in out["per_task"].values()]))
    lens = [l for t in out["per_task"].values() for l in t["lengths_success"]]
    out["mean_length_success"] = float(np.mean(lens)) if lens else None
    calls = sum(p["plan_calls"] for p in parts)
    out["plan_calls"] = calls
    out["plan_call_ms"] = sum(p["plan_call_ms"] * p["plan_calls"] for p in parts) / max(calls, 1)
    for key in ("wall_time_s", "env_steps"):
        out[key] = sum(p[key] for p in parts)
    out["env_steps_per_s"] = out["env_steps"] / max(out["wall_time_s"], 1e-9)
    out["videos"] = {k: v for p in parts for k, v in p.get("videos", {}).items()}
    return out


def evaluate_with_videos(checkpoint, episodes: int, tasks=TASK_IDS, video_tasks=(), video_dir=None,
                         seed: int = 0, **kwargs) -> dict:
    """``pad_mini.evaluate.evaluate`` filming only ``video_tasks`` (rendering costs ~0.2 s a frame on a CPU)."""
    from .evaluate import evaluate

    film = [k for k in tasks if k in video_tasks and video_dir is not None]
    rest = [k for k in tasks if k not in film]
    parts = []
    if film:
        parts.append(evaluate(checkpoint, episodes, film, seed, video_dir, **kwargs))
    if rest:
        parts.append(evaluate(checkpoint, episodes, rest, seed, None, **kwargs))
    return merge_results(parts)


def wilson(k: int, n: int, z: float = 1.96) -> tuple:
    """Wilson 95% interval of a success rate k/n -> (low, high)."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, c - h), min(1.0, c + h))


def _task_counts(res: dict, task: str) -> tuple:
    eps = res["per_task"][task]["episodes"]
    return sum(e["success"] for e in eps), len(eps)


def plot_success_bars(results: dict, ax=None, paper: bool = True):
    """Per-task success of each labelled result with Wilson 95% intervals; the paper's PaD as diamonds."""
    import matplotlib.pyplot as plt

    ax = ax or plt.subplots(figsize=(10, 4.2))[1]
    labels = list(results)
    width = 0.8 / max(len(labels), 1)
    x = np.arange(6)
    colors = DATASET_COLORS
    for i, lab in enumerate(labels):
        res = results[lab]
        kind = kind_of(res["env"])
        tasks = [str(k) for k in TASK_IDS]
        rates, lo, hi = [], [], []
        for tk in tasks:
            if tk in res["per_task"]:
                k, n = _task_counts(res, tk)
                a, b = wilson(k, n)
                rates.append(k / n)
                lo.append(k / n - a)
                hi.append(b - k / n)
            else:
                rates.append(np.nan)
                lo.append(0)
                hi.append(0)
        k_all = sum(_task_counts(res, tk)[0] for tk in res["per_task"])                    # pooled interval
        n_all = sum(_task_counts(res, tk)[1] for tk in res["per_task"])
        a, b = wilson(k_all, n_all)
        rates.append(res["overall_success"])
        lo.append(max(0.0, res["overall_success"] - a))
        hi.append(max(0.0, b - res["overall_success"]))
        pos = x + (i - (len(labels) - 1) / 2) * width
        ax.bar(pos, 100 * np.array(rates), width, color=colors.get(kind), alpha=0.5 + 0.5 * (i % 2 == 0),
               yerr=100 * np.array([lo, hi]), capsize=3, label=lab)
        if paper:
            ax.plot(pos, PUBLISHED_SUCCESS[kind]["PaD"][:, 0], "D", c="k", ms=6,
                    label="PaD paper (8 seeds, published)" if i == 0 else None)
    ax.set_xticks(x)
    ax.set_xticklabels([f"task {k}" for k in TASK_IDS] + ["overall"])
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 105)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.set_title("closed-loop success per task (bars: ours with Wilson 95% intervals)")
    return ax


def results_summary_md(results: dict) -> str:
    """Markdown: per task successes k/n, overall, mean length of successes, lift rate, displacement."""
    head = ("| run | " + " | ".join(f"task {k}" for k in TASK_IDS)
            + " | overall | mean steps (successes) | lifted cube | mean cube displacement towards goal |\n"
            + "|---" * 10 + "|\n")
    rows = []
    for lab, res in results.items():
        cells, lifts, disp = [], [], []
        for k in TASK_IDS:
            t = res["per_task"].get(str(k))
            if t is None:
                cells.append("—")
                continue
            s, n = _task_counts(res, str(k))
            cells.append(f"{s}/{n}")
            lifts.append(t["lift_rate"])
            disp.append(t["mean_displacement"])
        ml = res.get("mean_length_success")
        rows.append(f"| {lab} | " + " | ".join(cells) + f" | {100 * res['overall_success']:.0f}% | "
                    + (f"{ml:.0f}" if ml else "—") + f" | {100 * np.mean(lifts):.0f}% of episodes | "
                    + f"{100 * np.mean(disp) / 10:.1f} cm |")
    return head + "\n".join(rows)


# ----------------------------------------------------------------------------------------------
# The paper's numbers (published) and ours (data/results/*.json)
# ----------------------------------------------------------------------------------------------
SOURCE_TABLES_1_2 = ("PaD paper, Tables 1 (play) and 2 (noisy); baselines (GCBC ... HIQL) are the official "
                     "OGBench numbers (Park et al., 2024, arXiv:2410.20092), 1M updates, 8 seeds, mean ± std")
SOURCE_TABLE_3 = "PaD paper, Table 3: mean env steps over successful episodes, 8 seeds, mean ± std"
SOURCE_FIG_7 = ("PaD paper, Sec. 5 RQ4: the Fig. 7 points its text states (the figure has no table), plus the "
                "N = 1 play success of Table 1 and N = 1 noisy steps of Table 3; the paper's N counts env steps "
                "(its stride is 1)")
SOURCE_TABLE_4 = "PaD paper, Table 4: cube-single-noisy-v0, 4 seeds, mean ± std"
SOURCE_TOPK = ("PaD paper, Sec. 5 RQ6: K in {1, 5, 25, 50, 100} with B = 768 has 'a negligible effect' on success, "
               "steps and compute (no numbers given)")
BASELINES = ("GCBC", "GCIVL", "GCIQL", "QRL", "CRL", "HIQL")

# (mean, std) in %, rows: task1..task5, overall.
PUBLISHED_SUCCESS = {
    "play": {
        "GCBC": np.array([(7, 3), (5, 2), (7, 3), (4, 2), (4, 2), (6, 2)]),
        "GCIVL": np.array([(57, 6), (51, 6), (55, 6), (50, 4), (52, 6), (53, 4)]),
        "GCIQL": np.array([(71, 9), (71, 6), (70, 6), (61, 8), (67, 7), (68, 6)]),
        "QRL": np.array([(6, 2), (5, 2), (4, 1), (4, 2), (4, 3), (5, 1)]),
        "CRL": np.array([(20, 6), (20, 4), (21, 6), (16, 3), (15, 3), (19, 2)]),
        "HIQL": np.array([(15, 5), (16, 5), (16, 3), (14, 5), (13, 4), (15, 3)]),
        "PaD": np.array([(94, 3), (95, 2), (98, 3), (93, 4), (95, 5), (95, 2)]),
    },
    "noisy": {
        "GCBC": np.array([(5, 3), (7, 5), (1, 1), (16, 5), (12, 5), (8, 3)]),
        "GCIVL": np.array([(71, 12), (70, 11), (67, 10), (76, 10), (70, 12), (71, 9)]),
        "GCIQL": np.array([(100, 1), (100, 0), (99, 1), (98, 2), (100, 0), (99, 1)]),
        "QRL": np.array([(17, 12), (23, 8), (4, 3), (47, 14), (37, 9), (25, 6)]),
        "CRL": np.array([(39, 4), (39, 7), (36, 7), (36, 4), (42, 5), (38, 2)]),
        "HIQL": np.array([(48, 6), (39, 7), (41, 7), (36, 6), (44, 9), (41, 6)]),
        "PaD": np.array([(99, 2), (99, 2), (100, 0), (94, 5), (98, 4), (98, 2)]),
    },
}
# Table 3, (mean, std) env steps, rows task1..task5, overall.
PUBLISHED_STEPS = {
    "play": np.array([(83, 10), (73, 7), (66, 5), (83, 11), (84, 7), (78, 7)]),
    "noisy": np.array([(69, 8), (59, 4), (53, 7), (67, 7), (69, 8), (63, 6)]),
}
# Sec. 5 RQ4: N (env steps) -> value; None where the paper gives no std.
PUBLISHED_REPLAN = {
    "success": {"noisy": {1: (98, 2), 4: (90, 2)}, "play": {1: (95, 2), 4: (64, None), 16: (10, None)}},
    "steps": {"play": {1: (83, 10), 16: (111, 6)}, "noisy": {1: (63, 6)}},
    "ms_per_step": {1: 100.0, 16: 10.0},  # "per-step time dropping from 100 ms at N=1 to 10 ms at N=16"
}
PUBLISHED_PROJECTOR = {"without projector": (50, 2), "with projector": (98, 2)}
PAPER_SETUP = dict(latent_dim=128, horizon=80, max_past=16, stride=1, params="~6.5M", train_steps=200_000,
                   batch_size=512, num_candidates=768, top_k=5, refine_steps=2, replan_every=1,
                   episodes_per_task=20, seeds=8, hardware="1x RTX 3090", train_time="~9 h")
EXPECTED_N = (1, 2, 4, 8)
EXPECTED_K = (1, 5, 25, 50, 100)


def result_path(name: str) -> Path:
    return RESULTS_DIR / f"{name}.json"


def load_result(name: str) -> dict | None:
    """``data/results/<name>.json`` or None when it is missing (or unreadable: then say so)."""
    path = result_path(name)
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        print(f"note: {path.relative_to(ROOT)} is not valid JSON ({e}); treated as not measured")
        return None


def main_name(kind: str) -> str:
    return f"pad_cpu_cube-single-{kind}"


def _ckpt_rel(kind: str, noproj: bool = False) -> str:
    return f"data/checkpoints/pad_cpu_{'noproj_' if noproj else ''}cube-single-{kind}.pt"


# How the main runs are evaluated when no result records its command yet (data/logs/eval_cpu.sh does this).
DEFAULT_EVAL_ARGS = "--episodes 20 --seed 0"


def _strip_flags(argv: list, flags: dict) -> list:
    """Drop ``--flag value`` pairs named in ``flags`` (flag -> takes a value) from a command's argv."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
            continue
        if a in flags:
            skip = flags[a]
            continue
        out.append(a)
    return out


def _eval_base(kind: str, checkpoint: str) -> str:
    """``python -m pad_mini.evaluate`` with a main run's own arguments (its recorded command without
    --out, --video-dir, --checkpoint and --env; this kind's run first, else the other's), so an ablation
    changes one thing only."""
    args = DEFAULT_EVAL_ARGS
    for k in (kind,) + tuple(x for x in KINDS if x != kind):
        main = load_result(main_name(k))
        if main is not None and main.get("command", "").startswith("python -m pad_mini.evaluate"):
            argv = main["command"].split()[3:]
            args = " ".join(_strip_flags(argv, {"--out": True, "--video-dir": True, "--checkpoint": True,
                                                "--env": True}))
            break
    return f"python -m pad_mini.evaluate --checkpoint {checkpoint} {args}"


def command_for(name: str) -> str:
    """The command that writes ``data/results/<name>.json``: ablations repeat the main run's command
    with one setting changed."""
    out = f"--out data/results/{name}.json"
    if name.startswith("pad_cpu_cube-single-"):
        kind = name.rsplit("-", 1)[-1]
        return f"{_eval_base(kind, _ckpt_rel(kind))} {out}"
    if name.startswith("ablation_"):
        what, kind = name[len("ablation_"):].rsplit("_", 1)
        if what == "noproj":
            return (f"python -m pad_mini.train --dataset data/datasets/{dataset_name(kind)}.npz --preset cpu "
                    f"--no-projector --threads 1 --out {_ckpt_rel(kind, True)} && "
                    f"{_eval_base(kind, _ckpt_rel(kind, True))} {out}")
        flag = {"N": "--replan-every", "K": "--top-k"}[what[0]]
        base = _eval_base(kind, _ckpt_rel(kind)).split()
        base = " ".join(_strip_flags(base, {flag: True}))
        return f"{base} {flag} {what[1:]} {out}"
    raise ValueError(f"no known command for result {name!r}")


def provenance_md(name: str) -> str:
    """'command that produced it' or 'not measured yet: command that would produce it'."""
    res = load_result(name)
    if res is None:
        return f"- `{name}`: **not measured yet**. Produce it with `{command_for(name)}`"
    if "per_task" not in res:
        return f"- `{name}`: `{res.get('command', '(no command recorded)')}` (not an evaluation result)"
    p = res.get("planner", {})
    return (f"- `{name}`: `{res.get('command', '(no command recorded)')}` — {res['episodes_per_task']} episodes "
            f"per task, B = {p.get('num_candidates')}, K = {p.get('top_k')}, N = {p.get('replan_every')}, "
            f"checkpoint at {res.get('train_step')} updates, commit `{str(res.get('git_commit'))[:8]}`")


def _is_eval_name(name: str) -> bool:
    return name.startswith("pad_cpu_") or name.startswith("ablation_")


def results_inventory_md() -> str:
    """Every evaluation result present (with its command), every expected one missing, other files."""
    present = sorted(RESULTS_DIR.glob("*.json")) if RESULTS_DIR.exists() else []
    stopped = [p.name for p in present if p.name.endswith(".partial.json")]  # evaluate.partial_path: not results
    present = [p for p in present if p.name not in stopped]
    names = [p.stem for p in present if _is_eval_name(p.stem)]
    others = [p.name for p in present if not _is_eval_name(p.stem)]
    expected = [main_name(k) for k in KINDS]
    expected += [f"ablation_N{n}_{k}" for k in KINDS for n in EXPECTED_N]
    expected += [f"ablation_K{v}_{k}" for k in KINDS for v in EXPECTED_K]
    expected += [f"ablation_noproj_{k}" for k in KINDS]
    lines = [f"**{len(names)} evaluation result(s) in `data/results/`.**", ""]
    lines += [provenance_md(n) for n in names]
    missing = [n for n in expected if n not in names]
    for kind in KINDS:  # the main run is the N = 1 / K = 5 point when its planner settings are those
        main = load_result(main_name(kind))
        if main is not None:
            missing = [n for n in missing if n not in (f"ablation_N{main['planner']['replan_every']}_{kind}",
                                                       f"ablation_K{main['planner']['top_k']}_{kind}")]
    if missing:
        lines += ["", f"Not measured yet ({len(missing)}):", ""] + [provenance_md(n) for n in missing]
    if stopped:
        lines += ["", "Stopped evaluations (their finished tasks only; rerunning the same command continues "
                  "them): " + ", ".join(f"`{o}`" for o in stopped)]
    if others:
        lines += ["", "Other files there (not read by the tables): " + ", ".join(f"`{o}`" for o in others)]
    return "\n".join(lines)


def headline_md() -> str:
    """One line per dataset: our overall success and steps against the paper's."""
    out = []
    for kind in KINDS:
        res = load_result(main_name(kind))
        pm, ps = PUBLISHED_SUCCESS[kind]["PaD"][-1]
        sm, ss = PUBLISHED_STEPS[kind][-1]
        if res is None:
            out.append(f"- **{kind}**: not measured yet (`{command_for(main_name(kind))}`); paper: {pm} ± {ps}% "
                       f"success, {sm} ± {ss} steps.")
            continue
        ml = res.get("mean_length_success")
        n = sum(len(t["episodes"]) for t in res["per_task"].values())
        out.append(f"- **{kind}**: ours {100 * res['overall_success']:.0f}% success over {n} episodes"
                   + (f", {ml:.0f} steps when successful" if ml else ", no successful episode")
                   + f" (checkpoint at {res.get('train_step')} updates); paper: {pm} ± {ps}% and {sm} ± {ss} steps "
                   f"({PAPER_SETUP['train_steps']:,} updates, 8 seeds).")
    return "\n".join(out)


def _pct(ms) -> str:
    m, s = ms
    return f"{m:.0f}" if s is None else f"{m:.0f} ± {s:.0f}"


def _ours_cell(res: dict | None, task: str | None) -> str:
    if res is None:
        return "not measured yet"
    if task is None:
        n = sum(len(t["episodes"]) for t in res["per_task"].values())
        k = sum(sum(e["success"] for e in t["episodes"]) for t in res["per_task"].values())
        return f"**{100 * res['overall_success']:.0f}** ({k}/{n})"
    if task not in res["per_task"]:
        return "—"
    k, n = _task_counts(res, task)
    return f"**{100 * k / n:.0f}** ({k}/{n})"


def success_table_md(kind: str) -> str:
    """Table 1 (play) or 2 (noisy): published baselines and PaD beside our CPU run."""
    res = load_result(main_name(kind))
    pub = PUBLISHED_SUCCESS[kind]
    head = "| task | " + " | ".join(f"{m} (published)" for m in BASELINES) + " | PaD paper (published) | ours, CPU preset |\n"
    head += "|---" * (len(BASELINES) + 3) + "|\n"
    rows = []
    for i, lab in enumerate([f"task{k}" for k in TASK_IDS] + ["overall"]):
        task = str(i + 1) if i < 5 else None
        rows.append(f"| {lab} | " + " | ".join(_pct(pub[m][i]) for m in BASELINES) + f" | {_pct(pub['PaD'][i])} | "
                    + _ours_cell(res, task) + " |")
    note = (f"\n\nSuccess rate (%). Published: {SOURCE_TABLES_1_2}. Ours: one seed, one checkpoint; "
            "(k/n) successes over episodes.\n\n" + provenance_md(main_name(kind)))
    return head + "\n".join(rows) + note


def _steps_cells(res: dict | None) -> list:
    if res is None:
        return ["not measured yet"] * 6
    out = []
    for k in TASK_IDS:
        t = res["per_task"].get(str(k))
        ls = t["lengths_success"] if t else []
        out.append(f"{np.mean(ls):.0f} ± {np.std(ls):.0f} (n={len(ls)})" if ls else "— (no success)")
    ls = [l for t in res["per_task"].values() for l in t["lengths_success"]]
    out.append(f"{np.mean(ls):.0f} ± {np.std(ls):.0f} (n={len(ls)})" if ls else "— (no success)")
    return out


def steps_table_md() -> str:
    """Table 3: mean env steps to solve (successful episodes only)."""
    head = "| model-data | " + " | ".join(f"task{k}" for k in TASK_IDS) + " | overall |\n" + "|---" * 7 + "|\n"
    rows = [f"| PaD-{kind} (published) | " + " | ".join(_pct(v) for v in PUBLISHED_STEPS[kind]) + " |" for kind in KINDS]
    rows += [f"| ours, CPU {kind} | " + " | ".join(_steps_cells(load_result(main_name(kind)))) + " |" for kind in KINDS]
    return (head + "\n".join(rows) + f"\n\nPublished: {SOURCE_TABLE_3}. Ours: mean ± std over our successful "
            "episodes of one run (n of them; overall pools all tasks).\n\n"
            + "\n".join(provenance_md(main_name(k)) for k in KINDS))


def plot_episode_lengths(play: dict | None, noisy: dict | None, ax=None):
    """Paper Fig. 6: histogram of successful episode lengths, all tasks pooled, play against noisy."""
    import matplotlib.pyplot as plt

    ax = ax or plt.subplots(figsize=(7, 4))[1]
    bins = np.arange(0, 205, 10)
    anything = False
    for kind, res in (("play", play), ("noisy", noisy)):
        c = DATASET_COLORS[kind]
        ax.axvline(PUBLISHED_STEPS[kind][-1, 0], ls="--", c=c, lw=1.5, label=f"PaD-{kind} paper mean (published)")
        if res is None:
            continue
        ls = [l for t in res["per_task"].values() for l in t["lengths_success"]]
        if ls:
            anything = True
            ax.hist(ls, bins=bins, color=c, alpha=0.5, label=f"ours, {kind} (n={len(ls)} successes)")
    if not anything:
        ax.text(0.5, 0.5, "no successful episodes measured yet", transform=ax.transAxes, ha="center", va="center")
    from matplotlib.ticker import MaxNLocator

    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlim(0, 200)
    ax.set_xlabel("episode length (env steps, successful episodes)")
    ax.set_ylabel("episodes")
    ax.set_title("episode-length distributions (paper Fig. 6)")
    ax.legend(fontsize=8)
    return ax


def sweep(kind: str, param: str) -> list:
    """Rows ``(value, result | None, name)`` of the N or K sweep of one kind, from the files present,
    the expected values, and the main run where its planner settings are that point."""
    import re

    expected = EXPECTED_N if param == "N" else EXPECTED_K
    key = "replan_every" if param == "N" else "top_k"
    found = {int(m.group(1)) for p in RESULTS_DIR.glob(f"ablation_{param}*_{kind}.json")
             if (m := re.fullmatch(rf"ablation_{param}(\d+)_{kind}\.json", p.name))}
    main = load_result(main_name(kind))
    rows = []
    for v in sorted(found | set(expected)):
        name = f"ablation_{param}{v}_{kind}"
        res = load_result(name)
        if res is None and main is not None and main["planner"].get(key) == v:
            res, name = main, main_name(kind)
        rows.append((v, res, name))
    return rows


def _plan_ms_per_env_step(res: dict) -> float:
    s = res["config"]["model"]["stride"]
    return res["plan_call_ms"] / (res["planner"]["replan_every"] * s)


def sweep_table_md(param: str) -> str:
    """Our N (replanning interval) or K (top-K) sweep, measured points and missing ones."""
    head = {"N": "| data | N (planned transitions) | env steps between replans (N·s) |",
            "K": "| data | K | B |"}[param]
    head += " success (%) | mean steps (successes) | plan call (ms) | planning per env step (ms) | episodes/task | source |\n"
    head += "|---" * 9 + "|\n"
    rows = []
    for kind in KINDS:
        for v, res, name in sweep(kind, param):
            if res is None:
                from .config import preset

                cpu = preset("cpu")
                B = cpu.plan.num_candidates
                second = cpu.model.stride * v if param == "N" else f"{B}" + (" (K ≥ B: all)" if v >= B else "")
                rows.append(f"| {kind} | {v} | {second} | not measured yet | | | | | `{command_for(name)}` |")
                continue
            stride = res["config"]["model"]["stride"]
            B = res["planner"]["num_candidates"]
            second = stride * res["planner"]["replan_every"] if param == "N" else f"{B}" + (" (K ≥ B: all)" if v >= B else "")
            ml = res.get("mean_length_success")
            rows.append(f"| {kind} | {v} | {second} | {100 * res['overall_success']:.0f} | "
                        + (f"{ml:.0f}" if ml else "—") + f" | {res['plan_call_ms']:.0f} | {_plan_ms_per_env_step(res):.1f} | "
                        + f"{res['episodes_per_task']} | `{res.get('command', name)}` |")
    src = SOURCE_FIG_7 if param == "N" else SOURCE_TOPK
    return head + "\n".join(rows) + f"\n\nPaper: {src}."


def plot_replan_sweep():
    """Paper Fig. 7: success, steps to solve and planning time against the env steps between replans."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    colors = DATASET_COLORS
    measured = False
    for kind in KINDS:
        c = colors[kind]
        pts = [(res["config"]["model"]["stride"] * res["planner"]["replan_every"], res) for _, res, _ in sweep(kind, "N")
               if res is not None]
        if pts:
            measured = True
            x = [p[0] for p in pts]
            axes[0].plot(x, [100 * r["overall_success"] for _, r in pts], "o-", c=c, label=f"ours, {kind}")
            axes[1].plot(x, [r["mean_length_success"] or np.nan for _, r in pts], "o-", c=c, label=f"ours, {kind}")
            axes[2].plot(x, [_plan_ms_per_env_step(r) for _, r in pts], "o-", c=c, label=f"ours, {kind}")
        for ax, key in ((axes[0], "success"), (axes[1], "steps")):
            pub = PUBLISHED_REPLAN[key].get(kind, {})
            if pub:
                n = sorted(pub)
                ax.errorbar(n, [pub[k][0] for k in n], yerr=[pub[k][1] or 0 for k in n], fmt="D", mfc="none", c=c,
                            capsize=3, label=f"PaD-{kind} paper (published)")
    n = sorted(PUBLISHED_REPLAN["ms_per_step"])
    axes[2].plot(n, [PUBLISHED_REPLAN["ms_per_step"][k] for k in n], "D", mfc="none", c="k", label="paper (published, GPU)")
    for ax, yl in zip(axes, ("success rate (%)", "mean steps to solve (successes)", "planning time per env step (ms)")):
        ax.set_xscale("log", base=2)
        ax.set_xlabel("env steps executed between replans")
        ax.set_ylabel(yl)
    axes[2].set_yscale("log")
    for ax in axes:
        ax.legend(fontsize=8, loc="best")
    axes[0].set_ylim(-3, 105)
    fig.suptitle("replanning interval (paper Fig. 7)" + ("" if measured else ": ours not measured yet"))
    fig.tight_layout()
    return fig


def projector_table_md() -> str:
    """Table 4: PaD with and without the projector p."""
    head = "| method | PaD paper, noisy (published) | ours, CPU noisy | ours, CPU play |\n|---|---|---|---|\n"
    rows = []
    for lab, key, name_fn in (("PaD w/o projector p", "without projector", lambda k: f"ablation_noproj_{k}"),
                              ("PaD w/ projector p", "with projector", main_name)):
        cells = [_ours_cell(load_result(name_fn(kind)), None) for kind in ("noisy", "play")]
        rows.append(f"| {lab} | {_pct(PUBLISHED_PROJECTOR[key])} | " + " | ".join(cells) + " |")
    prov = "\n".join(provenance_md(n) for k in ("noisy", "play") for n in (f"ablation_noproj_{k}", main_name(k)))
    return head + "\n".join(rows) + f"\n\nSuccess rate (%). Published: {SOURCE_TABLE_4}.\n\n" + prov


def budget_table_md() -> str:
    """What the paper trained and evaluated against our CPU preset and the runs behind our results."""
    from .config import PaDConfig, preset
    from .model import PaD

    cpu = preset("cpu")
    m, p = cpu.model, cpu.plan
    ress = {k: load_result(main_name(k)) for k in KINDS}
    n_par = PaD(cpu).num_parameters() / 1e6

    def runs(fn) -> str:
        cells = [f"{k}: {fn(r)}" if r is not None else f"{k}: not measured yet" for k, r in ress.items()]
        return "; ".join(cells)

    rows = [
        ("latent dim d", PAPER_SETUP["latent_dim"], m.latent_dim),
        ("horizon H (latents)", PAPER_SETUP["horizon"], m.horizon),
        ("past P_max (latents)", PAPER_SETUP["max_past"], m.max_past),
        ("stride s (env steps per latent)", PAPER_SETUP["stride"], m.stride),
        ("env steps one plan covers (H·s)", PAPER_SETUP["horizon"] * PAPER_SETUP["stride"], m.horizon * m.stride),
        ("parameters f + E + p", PAPER_SETUP["params"], f"{n_par:.2f}M"),
        ("training updates x batch", f"{PAPER_SETUP['train_steps']:,} x {PAPER_SETUP['batch_size']}",
         f"{cpu.train.steps:,} x {cpu.train.batch_size}"),
        ("preset's B / top-K / steps T / replan N", f"{PAPER_SETUP['num_candidates']} / {PAPER_SETUP['top_k']} / "
         f"{PAPER_SETUP['refine_steps']} / {PAPER_SETUP['replan_every']}",
         f"{p.num_candidates} / {p.top_k} / {p.refine_steps} / {p.replan_every} (= {p.replan_every * m.stride} env steps)"),
        ("hardware, training time", f"{PAPER_SETUP['hardware']}, {PAPER_SETUP['train_time']}", "2 CPU cores (1 thread per run)"),
        ("evaluated checkpoint", "200K updates", runs(lambda r: f"{r.get('train_step') or 0:,} updates, "
                                                   f"{(r.get('train_wall_time_s') or 0) / 3600:.1f} h")),
        ("evaluated with B / K / N", f"{PAPER_SETUP['num_candidates']} / {PAPER_SETUP['top_k']} / {PAPER_SETUP['replan_every']}",
         runs(lambda r: f"{r['planner']['num_candidates']} / {r['planner']['top_k']} / {r['planner']['replan_every']}")),
        ("episodes per task x seeds", f"{PAPER_SETUP['episodes_per_task']} x {PAPER_SETUP['seeds']}",
         runs(lambda r: f"{r['episodes_per_task']} x 1")),
    ]
    for kind, r in ress.items():
        rcfg = PaDConfig.from_dict(r["config"]) if r is not None else None
        if rcfg is not None and rcfg.model != m:
            rows.append((f"note ({kind})", "", f"its checkpoint's model config differs from the cpu preset: "
                         f"{r['config']['name']!r}, {PaD(rcfg).num_parameters() / 1e6:.2f}M parameters f + E + p"))
    return "| | paper | ours (cpu preset) |\n|---|---|---|\n" + "\n".join(f"| {a} | {b} | {c} |" for a, b, c in rows)


# ----------------------------------------------------------------------------------------------
# Training logs
# ----------------------------------------------------------------------------------------------
def load_log(path) -> list:
    """Rows of a training log (``NAME.log.jsonl``); [] when missing."""
    path = repo_path(path)
    if not path.exists():
        return []
    rows = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue  # a line being written
    return rows


def plot_training_logs(logs: dict):
    """Loss per refinement step against returning z^(0) unchanged, energy gap, eta, g's loss; per label."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(17, 3.8))
    for i, (lab, rows) in enumerate(logs.items()):
        c = DATASET_COLORS.get(lab, ["tab:purple", "tab:brown", "tab:green"][i % 3])
        pad = [r for r in rows if r.get("phase") == "pad"]
        if not pad:
            continue
        st = np.array([r["step"] for r in pad])

        def col(k):
            return np.array([r.get(k, np.nan) for r in pad], dtype=float)

        axes[0].plot(st, col("loss_step2"), c=c, label=f"{lab}: after step T=2")
        axes[0].plot(st, col("loss_step1"), c=c, ls=":", label=f"{lab}: after step 1")
        axes[0].plot(st, col("loss_identity"), c=c, ls="--", alpha=0.6, label=f"{lab}: z$^{{(0)}}$ unchanged")
        axes[1].plot(st, col("energy_gap"), c=c, label=lab)
        axes[2].plot(st, col("eta"), c=c, label=lab)
        axes[3].plot(st, col("idm_loss"), c=c, label=lab)
    axes[0].set_yscale("log")
    axes[0].set_ylabel("smooth-L1 to clean latents")
    axes[1].axhline(0, c="k", lw=0.8)
    axes[1].set_ylabel("E(z$^{(T)}$) − E(z$_{clean}$) (a.u.)")
    axes[2].set_ylabel("step size η")
    axes[3].set_ylabel("inverse dynamics MSE")
    axes[3].set_yscale("log")
    for ax, t in zip(axes, ("refinement loss (Alg. 1)", "energy gap (> 0: clean is lower)", "learned step size",
                            "g loss (actions in [-1, 1])")):
        ax.set_xlabel("update")
        ax.set_title(t)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------------------------------
# Success against training time (issue: compute gap): the full-protocol results of every cpu run
# ---------------------------------------------------------------------------------------------
def protocol_runs(kind: str) -> list[dict]:
    """Every ``data/results/pad_cpu_cube-single-<kind>-<run>.json`` measured with the full protocol
    (5 tasks x 20 episodes, seed 0), sorted by training time; each gets ``name`` and ``idm``.
    The shipped result (no ``-<run>`` suffix) is a copy of one of them and is not counted twice."""
    runs = []
    for path in sorted(RESULTS_DIR.glob(f"{main_name(kind)}-*.json")):
        res = load_result(path.stem)
        if not res or res.get("episodes_per_task") != 20 or res.get("seed") != 0 or len(res.get("tasks", [])) != 5:
            continue
        if res.get("train_wall_time_s") is None:
            continue
        res = dict(res, name=path.stem, idm=res["config"]["train"].get("idm_latents", "encoded"))
        runs.append(res)
    return sorted(runs, key=lambda r: (r["train_wall_time_s"], r["idm"]))


def is_cycle_run(name: str) -> bool:
    """``...-<N>k`` or ``...-<N>k-idmref``: a cycle of the main line, not a lever branch."""
    return re.fullmatch(r".*-\d+k(-idmref)?", name) is not None


def branch_of(name: str) -> str:
    """The lever branch a run belongs to: its tag without a trailing one-digit cycle number
    (``-32k-lowlr``, ``-40k-lowlr2`` -> 'lowlr'; a replicate ``-32k-lowlr-seed1`` -> 'lowlr-seed';
    numbers of two digits name a branch: ``-24k-lowlr16``, ``-32k-lowlr16-2`` -> 'lowlr16')."""
    tag = re.fullmatch(r".*-\d+k-(.+)", name)
    return re.sub(r"(-\d|(?<!\d)\d)$", "", tag.group(1)) if tag else name


def inference_refine_steps(res: dict) -> int:
    """The T a result was planned with (its ``planner`` field; the training T when not recorded)."""
    return res.get("planner", {}).get("refine_steps", res["config"]["train"].get("refine_steps", 2))


def plot_success_vs_training_time(ax=None):
    """Full-protocol success of the cpu runs against training wall time, beside the published numbers."""
    import matplotlib.pyplot as plt

    ax = ax or plt.subplots(figsize=(7.5, 4.2))[1]
    colors = {"play": "C0", "noisy": "C1"}
    for kind in KINDS:
        runs = protocol_runs(kind)
        # warm-started candidates (`--warm-start`, measured harmful): points of their own, never on a line
        warm = [r for r in runs if r.get("planner", {}).get("warm_start", 0)]
        runs = [r for r in runs if r not in warm]
        if warm:
            ax.plot([r["train_wall_time_s"] / 60 for r in warm], [100 * r["overall_success"] for r in warm],
                    marker="x", ls="none", c=colors[kind], ms=9, mew=2,
                    label=f"ours, {kind}, warm starts (W={warm[0]['planner']['warm_start']})")
        # a checkpoint planned with another number of refinement steps than it was trained with (a cpu-preset
        # inference lever, `--refine-steps`): points of their own, never a vertex of a training line
        other_t = [r for r in runs if inference_refine_steps(r) != r["config"]["train"].get("refine_steps", 2)]
        runs = [r for r in runs if r not in other_t]
        for t in sorted({inference_refine_steps(r) for r in other_t}):
            rr = [r for r in other_t if inference_refine_steps(r) == t]
            ax.plot([r["train_wall_time_s"] / 60 for r in rr], [100 * r["overall_success"] for r in rr],
                    marker={4: "P"}.get(t, "*"), ls="none", c=colors[kind], ms=11,
                    label=f"ours, {kind}, T={t} at inference")
        line = [r for r in runs if is_cycle_run(r["name"])]
        for idm, marker, ls in (("encoded", "o", "-"), ("refined", "s", "--")):
            rr = [r for r in line if r["idm"] == idm]
            if rr:
                ax.plot([r["train_wall_time_s"] / 60 for r in rr], [100 * r["overall_success"] for r in rr],
                        marker=marker, ls=ls, c=colors[kind], ms=7,
                        label=f"ours, {kind}, g on {idm} latents")
        branches: dict[str, list[dict]] = {}  # lever branches (logs/branch_cpu.sh), off the main line
        for r in runs:
            if not is_cycle_run(r["name"]):
                branches.setdefault(branch_of(r["name"]), []).append(r)
        for rr in branches.values():  # one branch's successive cycles joined (runs sorted by time)
            tagged = re.fullmatch(r".*-\d+k-(.+)", rr[0]["name"])  # as its command named it
            first_tag = tagged.group(1) if tagged else rr[0]["name"].removeprefix(main_name(kind) + "-")
            ax.plot([r["train_wall_time_s"] / 60 for r in rr], [100 * r["overall_success"] for r in rr],
                    marker="D", ls=":", mfc="none", c=colors[kind], ms=8,
                    label=f"ours, {kind}, lever branch '{first_tag}'" + (" ..." if len(rr) > 1 else ""))
        ax.axhline(PUBLISHED_SUCCESS[kind]["PaD"][-1, 0], c=colors[kind], ls=":", lw=1.2,
                   label=f"PaD-{kind}, paper, 9 GPU-hours (published)")
    ax.axhline(PUBLISHED_SUCCESS["play"]["GCIQL"][-1, 0], c="k", ls="-.", lw=1, label="GCIQL on play (published)")
    ax.set(xlabel="training wall time on one CPU core (min)", ylabel="success, 5 tasks x 20 episodes (%)",
           ylim=(0, 100), title="cpu preset: success against training time")
    ax.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # outside: no point hidden
    return ax
