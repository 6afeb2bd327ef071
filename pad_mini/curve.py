"""The learning-curve harness (issue "compute gap"): success against training time, with a
ladder of easier signals that move before success does.

    python -m pad_mini.curve --run data/checkpoints/pad_cpu_cube-single-play.pt \\
        --val data/datasets/cube-single-play-v0-val.npz --episodes 4 --out data/results/curve_play.json

For the run's snapshots (``snapshots/NAME.stepNNNNNN.pt``) and its final checkpoint:
- offline, on validation windows: plan error from pure noise (MSE of the refined
  future to the clean one, against copying the current latent), energy ranking of
  the true future against another window's, first-action error of the decoded plan
  (against decoding the clean latents);
- closed loop: reaching a subgoal the oracle reached k = 20, 40, 80 steps later from
  a validation scene (cube within 4 cm of the subgoal's cube at some step, for scenes
  where the cube had to move more than 4 cm), and the five evaluation tasks on a
  fixed small set (``--episodes`` per task, fixed seeds): success, lift rate, cube
  displacement toward the goal.
"""
from __future__ import annotations

import argparse
import json
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from . import data as data_mod
from .agent import BatchAgent, load_batch_agent
from .checkpoint import load_models
from .layout import CUBE_DIMS, OBS_LAYOUT
from .refine import refine
from .relabel import WindowSampler
from .train import encode_windows

CUBE = slice(CUBE_DIMS.start, CUBE_DIMS.start + 3)
EFF = OBS_LAYOUT["effector_xyz"]
REACH = 0.4  # 4 cm in observation units


def snapshots(run: Path) -> list[Path]:
    """The run's snapshots in step order, then the final checkpoint."""
    snaps = sorted((run.parent / "snapshots").glob(f"{run.stem}.step*.pt"))
    return snaps + ([run] if run.exists() else [])


@dataclass
class NoisePlans:
    """``n`` validation windows of a checkpoint and the plans it refines for them from pure noise."""

    model: object
    idm: object
    windows: object           # relabel.Windows
    z_past: torch.Tensor      # (n, P_max, D)
    z_clean: torch.Tensor     # (n, H, D) the encoded true future
    goal: torch.Tensor        # (n, S) normalised
    lam: torch.Tensor         # (n,)
    z_plan: torch.Tensor      # (n, H, D) after T refinement steps from z0 ~ N(0, I) (Alg. 2, lines 2-8)


@torch.no_grad()
def plans_from_noise(path, val, n: int = 512, seed: int = 0) -> NoisePlans:
    """The offline rungs' common start: windows of ``val`` (a dataset dict or path), planned from noise."""
    cfg, model, idm, norm, _ = load_models(path, "cpu")
    ds = val if isinstance(val, dict) else data_mod.load(val)
    sampler = WindowSampler(ds["observations"], ds["actions"], data_mod.episode_bounds(ds), cfg.model)
    gen = torch.Generator().manual_seed(seed)
    w = sampler.sample(n, gen)
    z_past, z_clean, goal, lam = encode_windows(model, norm, w, "cpu")
    z0 = torch.randn(z_clean.shape, generator=gen)                                 # plan from pure noise
    zT = refine(model, z0, z_past, goal, lam, cfg.train.refine_steps, create_graph=False).latents[-1]
    return NoisePlans(model, idm, w, z_past, z_clean, goal, lam, zT)


@torch.no_grad()
def offline_metrics(path, val, n: int = 512, seed: int = 0) -> dict:
    p = plans_from_noise(path, val, n, seed)
    model, idm, w, z_past, z_clean, goal, lam, zT = (p.model, p.idm, p.windows, p.z_past, p.z_clean,
                                                     p.goal, p.lam, p.z_plan)
    copy = z_past[:, -1:].expand_as(z_clean)
    e_true = model.energy(z_clean, z_past, goal, lam)
    e_wrong = model.energy(z_clean.roll(1, dims=0), z_past, goal, lam)
    a_true = w.actions[:, 0]                                                       # (B, s, A)
    return dict(plan_error=F.mse_loss(zT, z_clean).item(), copy_error=F.mse_loss(copy, z_clean).item(),
                rank_true_below_mismatched=(e_true < e_wrong).float().mean().item(),
                first_action_error_plan=F.mse_loss(idm(z_past[:, -1], zT[:, idm.gap - 1]), a_true).item(),
                first_action_error_clean=F.mse_loss(idm(z_past[:, -1], z_clean[:, idm.gap - 1]), a_true).item())


def pick_scenes(ds: dict, k: int, n: int, seed: int = 0):
    """Rows t (inside one episode) where the oracle moved the cube > 4 cm in the next k steps."""
    obs = ds["observations"]
    bounds = data_mod.episode_bounds(ds)
    cand = []
    for a, b in bounds:
        t = np.arange(a, b - k)
        moved = np.linalg.norm(obs[t + k, CUBE] - obs[t, CUBE], axis=1) > REACH
        cand.append(t[moved])
    cand = np.concatenate(cand)
    rng = np.random.default_rng(seed + k)
    return rng.choice(cand, size=min(n, len(cand)), replace=False)


def run_scenes(agent: BatchAgent, ds: dict, rows, k: int) -> dict:
    """Closed loop from dataset scenes (qpos/qvel restored) toward the state k steps later."""
    import mujoco

    from .envs import make_collection_env

    with np.load(ds["path"]) as f:
        qpos, qvel = f["qpos"][rows], f["qvel"][rows]
    goals = ds["observations"][rows + k]
    envs, obs = [], []
    for i, r in enumerate(rows):
        env = make_collection_env()
        env.reset(seed=int(r))
        u = env.unwrapped
        u._data.qpos[:], u._data.qvel[:] = qpos[i], qvel[i]
        mujoco.mj_forward(u._model, u._data)
        mujoco.mj_rnePostConstraint(u._model, u._data)  # contact forces: the gripper-contact entry
        envs.append(env)
        obs.append(u.compute_observation())
    obs = np.array(obs)
    agent.reset(goals)
    eff0 = np.linalg.norm(obs[:, EFF] - goals[:, EFF], axis=1)
    best = np.linalg.norm(obs[:, CUBE] - goals[:, CUBE], axis=1)
    for _ in range(min(2 * k, 200)):
        act = agent.act(obs)
        for i, env in enumerate(envs):
            obs[i] = env.step(act[i])[0]
        best = np.minimum(best, np.linalg.norm(obs[:, CUBE] - goals[:, CUBE], axis=1))
    eff = np.linalg.norm(obs[:, EFF] - goals[:, EFF], axis=1)
    for env in envs:
        env.close()
    return dict(reached=float(np.mean(best <= REACH)), effector_distance_ratio=float(np.mean(eff / eff0)))


def curve_point(path, val_ds, episodes: int, scenes: int, seed: int = 0, num_candidates=None) -> dict:
    from .evaluate import evaluate

    ck = torch.load(path, map_location="cpu", weights_only=False)
    row = dict(checkpoint=str(path), step=ck["step"], train_wall_time_s=ck["wall_time_s"])
    t0 = time.time()
    row.update(offline_metrics(path, val_ds, seed=seed))
    agent = load_batch_agent(path, "cpu", seed, num_candidates=num_candidates)
    for k in (20, 40, 80):
        rows = pick_scenes(val_ds, k, scenes, seed)
        row[f"subgoal_k{k}"] = run_scenes(agent, val_ds, rows, k)
    res = evaluate(path, episodes=episodes, seed=seed, progress=False, device="cpu", num_candidates=num_candidates)
    row.update(success=res["overall_success"],
               success_per_task={k: v["success_rate"] for k, v in res["per_task"].items()},
               lift_rate=float(np.mean([v["lift_rate"] for v in res["per_task"].values()])),
               displacement=float(np.mean([v["mean_displacement"] for v in res["per_task"].values()])))
    row["harness_time_s"] = time.time() - t0
    return row


def plot(rows: list[dict], out, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [r["train_wall_time_s"] / 60 for r in rows]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4))
    ax[0].plot(x, [100 * r["success"] for r in rows], "o-", label="5-task success")
    ax[0].plot(x, [100 * r["lift_rate"] for r in rows], "s--", label="cube lifted")
    for k in (20, 40, 80):
        ax[0].plot(x, [100 * r[f"subgoal_k{k}"]["reached"] for r in rows], ".:", label=f"subgoal k={k} reached")
    ax[0].axhline(68, color="gray", ls="--", lw=1, label="GCIQL (published, play)")
    ax[0].set(xlabel="training wall time (min, 1 CPU core)", ylabel="%", title="closed loop", ylim=(-3, 103))
    ax[0].legend(fontsize=7)
    ax[1].plot(x, [r["plan_error"] for r in rows], "o-", label="plan from noise")
    ax[1].plot(x, [r["copy_error"] for r in rows], "k--", label="copy current latent")
    ax[1].set(xlabel="training wall time (min)", ylabel="latent MSE", title="offline plan error")
    ax[1].legend(fontsize=8)
    ax[2].plot(x, [r["first_action_error_plan"] for r in rows], "o-", label="decoded from plan")
    ax[2].plot(x, [r["first_action_error_clean"] for r in rows], "k--", label="decoded from clean latents")
    ax2 = ax[2].twinx()
    ax2.plot(x, [100 * r["rank_true_below_mismatched"] for r in rows], "g^-", label="true < mismatched (%)")
    ax2.set_ylabel("energy ranking (%)", color="g")
    ax[2].set(xlabel="training wall time (min)", ylabel="first-action MSE", title="decoding and ranking")
    ax[2].legend(fontsize=8, loc="upper left")
    fig.suptitle(title)
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pad_mini.curve", description=__doc__.split("\n")[0])
    ap.add_argument("--run", required=True, type=Path, help="the run's final checkpoint path")
    ap.add_argument("--val", required=True, type=Path, help="validation dataset (<name>-val.npz)")
    ap.add_argument("--episodes", type=int, default=4, help="evaluation episodes per task")
    ap.add_argument("--scenes", type=int, default=6, help="subgoal scenes per k")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--num-candidates", type=int, default=None, help="planner B (default: the checkpoint's)")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--plot", type=Path, default=None)
    args = ap.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    paths = snapshots(args.run)
    if not paths:
        print(f"error: no checkpoint or snapshots for {args.run}", file=sys.stderr)
        return 2
    val = data_mod.load(args.val)
    val["path"] = str(args.val)
    done = {}
    if args.out.exists():  # resumable: points already measured are kept
        done = {r["checkpoint"]: r for r in json.loads(args.out.read_text())["points"]}
    rows = []
    for p in paths:
        key = str(p)
        if key not in done or p == args.run:
            done[key] = curve_point(p, val, args.episodes, args.scenes, args.seed, args.num_candidates)
            print(json.dumps({k: v for k, v in done[key].items() if k != "success_per_task"}), flush=True)
        rows.append(done[key])
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(dict(run=str(args.run), command="python -m pad_mini.curve " + " ".join(
            argv if argv is not None else sys.argv[1:]), points=rows), indent=1))
    if args.plot:
        plot(rows, args.plot, f"{args.run.stem}: learning curve")
    return 0


if __name__ == "__main__":
    sys.exit(main())
