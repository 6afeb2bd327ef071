"""What the notebooks set up and run before they draw: stand-in models, encoded states, strided pasts,
planning sweeps, the oracle and closed-loop episodes, inverse-dynamics checks, filmed cases, and the
data behind the lambda figures. The figures themselves are in ``draw*``; the method never imports this.

    00  task_frames, record_oracle_episode
    04  checkpoint_or_standin, encode, past_window, find_moving_segment, plan_to_states, landscape_sweep
    05  idm_check, filmed_cases
    06  lambda_vs_steps_left (lambda over all protocol episodes)
    make figures  record_episode (one filmed episode with its lambda trace)

The held-out episodes they read come from ``pad_mini.heldout`` (``heldout.states``).
"""
from __future__ import annotations

import json
import tempfile
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from .draw import KINDS, TASK_XY_M, kind_of
from .heldout import States
from .layout import CUBE_XYZ, FPS, SUCCESS_RADIUS_M, TASK_NAMES
from .planner import pad_past, past_rows


# ----------------------------------------------------------------------------------------------
# models, encoded states, strided pasts (04)
# ----------------------------------------------------------------------------------------------

def checkpoint_or_standin(path, dataset: str, load_pretrained: bool = True, steps: int = 300,
                          episodes: int = 4, rows: int = 300, seed: int = 0) -> tuple[Path, bool]:
    """The checkpoint at ``path`` if ``load_pretrained`` and it exists, else a freshly trained stand-in.

    The stand-in (preset ``tiny``, ``steps`` updates on freshly generated episodes, written to a
    temporary folder) makes every cell run without the shipped file: it shows the mechanics, not
    what PaD achieves. Returns ``(path, is_standin)`` and prints which one it is.
    """
    from . import data
    from .checkpoint import load_raw
    from .config import one_phase, preset
    from .train import train

    path = Path(path)
    if load_pretrained and path.exists():
        ck = load_raw(path)
        print(f"using {path}: preset {ck['config']['name']!r}, {ck['step']:,} updates, "
              f"{ck['wall_time_s'] / 3600:.1f} h of training, {ck['num_parameters']:,} parameters")
        return path, False
    why = "LOAD_PRETRAINED is False" if not load_pretrained else f"{path} does not exist"
    print(f"{why}: training a STAND-IN (preset 'tiny', {steps} updates on {episodes} generated episodes); "
          "its plots show the mechanics, not PaD's quality")
    work = Path(tempfile.mkdtemp(prefix="pad_mini_standin_"))
    arrays, _ = data.generate(data.KINDS[dataset], episodes, seed, rows=rows)
    data.save_npz(work / f"{dataset}.npz", arrays)
    cfg = preset("tiny")
    cfg = replace(cfg, train=one_phase(cfg.train, steps=steps))
    out = work / f"standin_{kind_of(dataset)}.pt"
    train(cfg, work / f"{dataset}.npz", out, seed=seed)
    return out, True


@torch.no_grad()
def encode(planner, obs: np.ndarray, batch: int = 8192) -> np.ndarray:
    """f(norm(s)) for raw states (N, S) -> latents (N, D)."""
    out = [planner.model.encoder(planner.norm(torch.as_tensor(obs[i:i + batch]).float().to(planner.device))).cpu()
           for i in range(0, len(obs), batch)]
    return torch.cat(out).numpy()


def past_window(obs: np.ndarray, t: int, stride: int, max_past: int, first_row: int = 0) -> np.ndarray:
    """The strided past of row t: states t-(P-1)s, ..., t-s, t inside its episode -> (P, S)."""
    return obs[past_rows(t, stride, max_past, first_row)]


def find_moving_segment(states: States, span: int, stride: int, max_past: int, settle: int = 4) -> dict:
    """A held-out segment in which the demonstrator moved the cube by the most, over ``span`` rows.

    ``t_goal``: the row where the cube comes to rest (the goal state); ``t_first``: ``span`` rows
    earlier (the first start); ``t_arrive``: the first row the cube is within the success radius of
    where it ends. Returns ``episode, t_first, t_goal, t_arrive, cube_move_m`` (rows are global).
    """
    best = None
    for e, (a, b) in enumerate(states.bounds):
        c = states.obs[a:b, CUBE_XYZ]                                                      # (L, 3) obs units
        for tg in range((max_past - 1) * stride + span, len(c) - settle):
            rests = np.linalg.norm(c[tg + settle] - c[tg]) < 0.02 and np.linalg.norm(c[tg] - c[tg - 1]) > 0.01
            move = float(np.linalg.norm(c[tg] - c[tg - span]))
            if rests and (best is None or move > best[0]):
                best = (move, e, tg)
    if best is None:                                                                        # nothing settles
        best = (0.0, 0, min(int(states.bounds[0, 1] - states.bounds[0, 0]) - 1, (max_past - 1) * stride + span))
    move, e, tg = best
    a = int(states.bounds[e, 0])
    first = max(0, tg - span)
    c = states.obs[a:a + tg + 1, CUBE_XYZ]
    near = np.flatnonzero(np.linalg.norm(c[first:] - c[tg], axis=1) < 10 * SUCCESS_RADIUS_M)  # 4 cm, obs units
    arrive = first + (int(near[0]) if len(near) else tg - first)
    return dict(episode=e, t_first=a + first, t_goal=a + tg, t_arrive=a + arrive, cube_move_m=move / 10)


def plan_to_states(z_plan: np.ndarray, z_data: np.ndarray, obs_data: np.ndarray, exclude=None) -> dict:
    """A plan's latents made physical by their nearest encoded dataset state (no decoder is trained).

    ``z_plan (H, D)``, ``z_data (N, D) = f(norm(obs_data))``, ``obs_data (N, S)`` raw states;
    ``exclude (first, end)``: rows never matched (the episode the start and goal come from, so that
    the mapping cannot copy the demonstrator's own path). Returns ``index (H,)`` rows of ``obs_data``,
    ``obs (H, S)`` those states and ``dist (H,)`` the latent distance to them (compare it with the true
    future's, mapped the same way: a plan latent much farther than that has no close real state).
    """
    zp, zd = torch.as_tensor(np.asarray(z_plan, np.float32)), torch.as_tensor(np.asarray(z_data, np.float32))
    d = torch.cdist(zp, zd)                                                                 # (H, N)
    if exclude is not None:
        d[:, int(exclude[0]):int(exclude[1])] = float("inf")
    dist, index = d.min(1)                                                                  # (H,), (H,)
    return dict(index=index.numpy(), obs=np.asarray(obs_data)[index.numpy()], dist=dist.numpy())


def landscape_sweep(planner, states: States, segment: dict, n_starts: int = 5):
    """Plans from ``n_starts`` rows along ``segment`` towards its fixed goal, in ONE batched call (E = starts).

    Returns ``(plan, starts (E,) rows, steps_left (E,))`` (steps the demonstrator still needed).
    """
    s, P = planner.model.cfg.stride, planner.model.cfg.max_past
    starts = np.unique(np.round(np.linspace(segment["t_first"], max(segment["t_first"], segment["t_arrive"] - s),
                                            n_starts)).astype(int))
    first = int(states.bounds[segment["episode"], 0])
    pasts = torch.cat([pad_past(torch.as_tensor(past_window(states.obs, int(t), s, P, first))[None], P)
                       for t in starts])                                                   # (E, P_max, S)
    goal = torch.as_tensor(states.obs[segment["t_goal"]])[None].expand(len(starts), -1)   # (E, S)
    return planner.plan(pasts, goal, record=False), starts, segment["t_arrive"] - starts


# ----------------------------------------------------------------------------------------------
# 00: the tasks and the oracle
# ----------------------------------------------------------------------------------------------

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


# ----------------------------------------------------------------------------------------------
# 05-06: inverse dynamics, closed-loop episodes, lambda
# ----------------------------------------------------------------------------------------------

@torch.no_grad()
def idm_check(planner, states: States) -> dict:
    """a = g(z_t, z_{t+s}) on encoded held-out pairs against the s actions the dataset took after s_t (Sec. 4.5).

    Returns per-dimension ``mse``, ``var`` (the MSE of always predicting the mean action), ``r2``,
    and ``rows``, ``pred``, ``true`` (M, s, A) for plotting.
    """
    s = planner.model.cfg.stride
    z = torch.as_tensor(encode(planner, states.obs)).to(planner.device)                   # (N, D)
    rows = np.concatenate([np.arange(a, b - s) for a, b in states.bounds])                 # t and t+s in one episode
    pred = planner.idm(z[rows], z[rows + s]).clamp(-1, 1).cpu().numpy()                   # (M, s, A)
    true = states.actions[rows[:, None] + np.arange(s)[None]]                             # (M, s, A)
    mse = ((pred - true) ** 2).reshape(-1, true.shape[-1]).mean(0)
    var = true.reshape(-1, true.shape[-1]).var(0)
    return dict(rows=rows, pred=pred, true=true, mse=mse, var=var, r2=1 - mse / np.maximum(var, 1e-12), stride=s)


def record_episode(agent, env_name: str, task: int, seed: int, render_every: int = 20) -> dict:
    """One closed-loop episode of a ``BatchAgent`` (E = 1): ``frames`` (goal | scene, every ``render_every``
    steps and the last), and ``plan_steps``, ``lam`` (the chosen lambda) of every planning call."""
    from .envs import make_eval_env
    from .video import side_by_side

    env = make_eval_env(env_name, render=True)
    obs, info = env.reset(seed=seed, options=dict(task_id=task, render_goal=True))
    goal_frame, out = info["goal_rendered"], dict(frames={}, plan_steps=[], lam=[])
    agent.reset(info["goal"][None])
    t, done = 0, False
    while not done:
        if t % render_every == 0:
            out["frames"][t] = side_by_side(goal_frame, env.render())
        action = agent.act(obs[None])[0]
        if agent.replanned:                                                                # a new plan at this step
            plan = agent.last_plan
            out["plan_steps"].append(t)
            out["lam"].append(float(plan.lam[0, plan.chosen[0]]))
        obs, _, terminated, truncated, info = env.step(action)
        t, done = t + 1, terminated or truncated
    out["frames"][t] = side_by_side(goal_frame, env.render())
    env.close()
    return dict(out, length=t, success=bool(info["success"]))


def filmed_cases(data_dir) -> list[dict]:
    """A success and a failure of each shipped model among its filmed episodes (``videos/<kind>/task<k>.mp4``,
    the first protocol episode of each task, described by ``results/videos_<kind>.json``).

    Each case: ``kind, task, path, success, length, final_cm`` (cube-goal distance at the end) and, for a
    failure, ``end``: its end state as ``results.failures`` counts it (lifted the cube or not, holding it
    at the end or not); None for a success. A model with no filmed failure (or success) gives one case."""
    from .results import failures

    out = []
    for kind in KINDS:
        desc = Path(data_dir) / "results" / f"videos_{kind}.json"
        if not desc.exists():
            continue
        eps = [(int(t), v["episodes"][0]) for t, v in json.loads(desc.read_text())["per_task"].items()]
        for want in (True, False):
            task, ep = next(((t, e) for t, e in eps if bool(e["success"]) == want), (None, None))
            if ep is None:
                continue
            end = None
            if not want:
                f = failures({"per_task": {str(task): {"episodes": [ep]}}})
                end = (("lifted the cube" if f["lifted"] else "never lifted the cube") + ", "
                       + ("still holding it" if f["holding"] else "not holding it") + " at the end")
            out.append(dict(kind=kind, task=task, path=Path(data_dir) / "videos" / kind / f"task{task}.mp4",
                            success=want, length=int(ep["length"]), final_cm=10 * float(ep["final_dist"]), end=end))
    return out


def lambda_vs_steps_left(result: dict) -> dict:
    """Paper Fig. 3 (left) in closed loop, over every successful episode of a protocol read: the
    chosen lambda of each planning call against the env steps left until success. The paper's
    "lambda decreases as the goal nears" predicts a positive rank correlation.

    Returns the pooled Spearman rho (scipy) with its p-value and number of (lambda, steps) pairs,
    and the number of episodes (with 3 or more calls) whose own rho is positive."""
    from scipy.stats import spearmanr

    pairs, per_episode = [], []
    for task in result["per_task"].values():
        for ep in task["episodes"]:
            if not ep["success"] or "lambda_chosen" not in ep:
                continue
            left = [ep["length"] - t for t, _ in ep["lambda_chosen"]]
            lam = [l for _, l in ep["lambda_chosen"]]
            pairs += list(zip(left, lam))
            if len(lam) >= 3 and len(set(lam)) > 1:
                per_episode.append(spearmanr(left, lam).statistic)
    if len(pairs) < 3:
        raise ValueError("no lambda traces in this result: read it again with this version's evaluator")
    left, lam = np.array(pairs).T
    rho = spearmanr(left, lam)
    return dict(rho=float(rho.statistic), p=float(rho.pvalue), pairs=len(pairs), left=left, lam=lam,
                episodes=len(per_episode), episodes_positive=int(np.sum(np.array(per_episode) > 0)))
