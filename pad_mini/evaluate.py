"""Closed-loop evaluation with OGBench's protocol (paper Sec. 5, App. A).

    python -m pad_mini.evaluate --checkpoint data/checkpoints/pad_cpu_cube-single-play.pt \\
        --episodes 20 --out data/results/NAME.json [--tasks 1 2 3 4 5] [--seed 0] [--video-dir DIR]

An episode runs until ``terminated or truncated`` (200 steps, or the goal is
reached) and succeeds if ``info['success']`` at its last step. The episodes of
a task run side by side in ``--envs`` environments, planned for in one batched
call. Rendering a video episode changes nothing that is counted.

A task's outcome is its own (the planner is reseeded per task), so the CLI saves
each finished task to ``NAME.partial.json`` beside ``--out``: a run that is
stopped continues where it stopped when the same command is run again, and the
partial file is removed once ``--out`` is written.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from .agent import BatchAgent, load_batch_agent
from .analysis import kind_of
from .planner import Plan
from .layout import CUBE_DIMS, DATASETS, OBS_LAYOUT, TASK_IDS, TASK_NAMES

CUBE_XYZ = slice(CUBE_DIMS.start, CUBE_DIMS.start + 3)
EFFECTOR_XYZ = OBS_LAYOUT["effector_xyz"]
CONTACT = OBS_LAYOUT["gripper_contact"].start


def episode_seed(seed: int, task: int, episode: int) -> int:
    """Evaluation seeds: disjoint from the data seeds ``(seed, episode)`` by construction."""
    return int(np.random.SeedSequence([seed, 1_000_003, task, episode]).generate_state(1)[0])


def git_commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                              cwd=Path(__file__).parent).stdout.strip() or "unknown"
    except OSError:
        return "unknown"


def checkpoint_env(ckpt: dict) -> str:
    """The env a checkpoint is evaluated on: the one whose dataset it was trained on."""
    return f"cube-single-{kind_of(ckpt.get('dataset', ''))}-v0"


PROTOCOL_BATCH = 10  # episodes of a task run side by side (``--envs``): they share the planner's draws


def start_task(agent: BatchAgent, seed: int, task: int, episodes: int) -> list[int]:
    """Reseed the planner for one task (so a task's outcome is its own) -> its episodes' env seeds."""
    agent.planner.gen.manual_seed(episode_seed(seed, task, 10**9))
    return [episode_seed(seed, task, e) for e in range(episodes)]


@dataclass
class Step:
    """One env step of ``run_episodes``, handed to its ``on_step`` hook (diagnostics read plans here)."""

    env: int                 # the env's index in the batch (its episode seed is ``seeds[env]``)
    t: int                   # the step's index in the episode (0: the first action)
    obs: np.ndarray          # (S,) the state the action was chosen in
    action: np.ndarray       # (A,) the action executed
    next_obs: np.ndarray     # (S,) the state after it
    goal: np.ndarray         # (S,) the episode's goal
    plan: Plan               # (E=1) the plan whose decoded actions this step executes
    replanned: bool          # whether that plan was made at this step
    done: bool               # terminated or truncated: the episode's last step
    success: bool            # info['success'] after this step


def run_episodes(agent: BatchAgent, env_name: str, task: int, seeds: list[int], video: bool = False,
                 max_steps: int | None = None, progress_bar=None,
                 on_step: Callable[[Step], None] | None = None) -> tuple[list[dict], list]:
    """Roll out ``len(seeds)`` episodes of one task side by side; env 0 is filmed if ``video``.

    ``on_step(step)`` is called after every env step (a ``Step``): what a diagnostic needs to
    follow the plans in force without a copy of this loop. It changes nothing that is counted.
    Returns per-episode records and the video frames (empty when not filmed).
    """
    from .envs import make_eval_env
    from .video import side_by_side

    envs = [make_eval_env(env_name, render=(video and i == 0)) for i in range(len(seeds))]
    obs, goals, starts = [], [], []
    frames, goal_frame = [], None
    for i, (env, s) in enumerate(zip(envs, seeds)):
        ob, info = env.reset(seed=s, options=dict(task_id=task, render_goal=(video and i == 0)))
        obs.append(ob)
        goals.append(info["goal"])
        starts.append(ob[CUBE_XYZ].copy())
        if video and i == 0:
            goal_frame = info["goal_rendered"]
            frames.append(side_by_side(goal_frame, env.render()))
    obs, goals = np.array(obs), np.array(goals)
    agent.reset(goals)
    E = len(envs)
    active = np.ones(E, bool)
    steps = np.zeros(E, int)
    success = np.zeros(E, bool)
    max_lift = np.zeros(E)
    min_dist = np.linalg.norm(obs[:, CUBE_XYZ] - goals[:, CUBE_XYZ], axis=1)
    min_reach = np.linalg.norm(obs[:, EFFECTOR_XYZ] - obs[:, CUBE_XYZ], axis=1)  # effector to cube
    contact_steps = np.zeros(E, int)                                              # gripper touching
    t = 0
    while active.any() and (max_steps is None or t < max_steps):
        actions = agent.act(obs, active)
        for i in np.flatnonzero(active):
            before = obs[i].copy()
            ob, _, terminated, truncated, info = envs[i].step(actions[i])
            obs[i] = ob
            steps[i] += 1
            if on_step is not None:
                on_step(Step(int(i), int(steps[i]) - 1, before, actions[i], ob, goals[i], agent.in_force[i],
                             int(i) in agent.replanned, bool(terminated or truncated), bool(info["success"])))
            max_lift[i] = max(max_lift[i], ob[CUBE_XYZ][2] - starts[i][2])
            min_dist[i] = min(min_dist[i], np.linalg.norm(ob[CUBE_XYZ] - goals[i][CUBE_XYZ]))
            min_reach[i] = min(min_reach[i], np.linalg.norm(ob[EFFECTOR_XYZ] - ob[CUBE_XYZ]))
            contact_steps[i] += bool(ob[CONTACT] > 0.5)
            if video and i == 0:
                frames.append(side_by_side(goal_frame, envs[i].render()))
            if terminated or truncated:
                active[i] = False
                success[i] = bool(info["success"])
                if progress_bar is not None:
                    progress_bar.update(1)
        t += 1
    for env in envs:
        env.close()
    recs = []
    for i in range(E):
        final = float(np.linalg.norm(obs[i][CUBE_XYZ] - goals[i][CUBE_XYZ]))
        start = float(np.linalg.norm(starts[i] - goals[i][CUBE_XYZ]))
        recs.append(dict(seed=seeds[i], success=bool(success[i]), length=int(steps[i]),
                         # diagnostics (observation units; x10 of metres): lift = cube z gain,
                         # displacement = how much closer to the goal the cube ended up,
                         # min_reach = closest effector-cube distance, contact_steps = steps
                         # with the gripper touching something (obs[18]): reach, grasp, carry
                         max_lift=float(max_lift[i]), final_dist=final, start_dist=start,
                         min_dist=float(min_dist[i]), displacement=start - final,
                         min_reach=float(min_reach[i]), contact_steps=int(contact_steps[i]),
                         # where a near miss ended: the cube's distance to the goal in the table
                         # plane, its height above the goal, and whether the gripper still held it
                         final_xy_dist=float(np.linalg.norm(obs[i][CUBE_XYZ][:2] - goals[i][CUBE_XYZ][:2])),
                         final_height=float(obs[i][CUBE_XYZ][2] - goals[i][CUBE_XYZ][2]),
                         final_contact=bool(obs[i][CONTACT] > 0.5)))
    return recs, frames


def protocol_episodes(agent: BatchAgent, env_name: str, task: int, episodes: int = PROTOCOL_BATCH,
                      seed: int = 0, on_step: Callable[[Step], None] | None = None) -> list[dict]:
    """The first protocol batch of a task as ``evaluate`` runs it (same env seeds, same planner
    draws), so with ``episodes=10`` the outcomes are the protocol's; fewer run a smaller batch, whose
    draws differ. For diagnostics that pass ``on_step``."""
    if not 1 <= episodes <= PROTOCOL_BATCH:
        raise ValueError(f"episodes must be 1..{PROTOCOL_BATCH} (one protocol batch; more would change "
                         f"the planner draws), got {episodes}")
    return run_episodes(agent, env_name, task, start_task(agent, seed, task, episodes), on_step=on_step)[0]


def partial_path(out: Path) -> Path:
    """Where the CLI keeps the finished tasks of a run that writes ``out``."""
    return Path(out).with_suffix(".partial.json")


def run_key(checkpoint, env_name: str, episodes: int, seed: int, n_envs: int, planner_cfg) -> dict:
    """Everything that decides a task's episodes: a stopped run continues only under the same key."""
    import torch

    sha = hashlib.sha256(Path(checkpoint).read_bytes()).hexdigest()[:16]  # the weights, not the file name
    return json.loads(json.dumps(dict(  # json round trip: tuples become lists, as in the saved file
        checkpoint_sha256=sha, env=env_name, episodes_per_task=episodes, seed=seed, n_envs=n_envs,
        planner=dict(planner_cfg.__dict__), torch_threads=torch.get_num_threads())))


def load_partial(path: Path, key: dict) -> dict:
    """The finished tasks saved in ``path`` if its run had ``key``; a clear error if it differs."""
    try:
        saved = json.loads(Path(path).read_text())
        saved["key"], saved["per_task"], saved["cost"]
    except (ValueError, KeyError, TypeError) as e:
        raise ValueError(f"{path} is not the partial file of a stopped evaluation ({type(e).__name__}: {e}); "
                         f"move it away or delete it, then rerun") from None
    if saved["key"] != key:
        old, new = saved["key"], key
        diffs = [f"{k}: {old.get(k)!r} there, {new[k]!r} here" for k in new if k != "planner" and old.get(k) != new[k]]
        diffs += [f"planner {k}: {old['planner'].get(k)!r} there, {v!r} here"
                  for k, v in new["planner"].items() if old.get("planner", {}).get(k) != v]
        raise ValueError(f"{path} holds the finished tasks of an evaluation with other settings "
                         f"({'; '.join(diffs)}). To continue it, rerun its command (`{saved.get('command')}`); "
                         f"to start over, delete {path} or choose another --out")
    return saved


def evaluate(checkpoint, episodes: int = 20, tasks=TASK_IDS, seed: int = 0, video_dir=None,
             env_name: str | None = None, n_envs: int = PROTOCOL_BATCH, progress: bool = True, device=None,
             partial: Path | None = None, command: str | None = None, **planner_overrides) -> dict:
    """Evaluate a checkpoint on cube-single tasks; return the result dict (also what the CLI writes).

    With ``partial`` (a path), each finished task is saved there, and the tasks already saved there by
    a stopped run with the same settings are taken from it instead of being run again.
    """
    import torch
    from tqdm.auto import tqdm

    from .checkpoint import load_raw
    from .video import write_mp4

    commit = git_commit()  # the code this run loaded: HEAD when it starts, not when it ends
    ckpt = load_raw(checkpoint)
    if env_name is None:
        env_name = checkpoint_env(ckpt)
    if env_name not in DATASETS:
        raise ValueError(f"unknown env {env_name!r}; choose one of {DATASETS}")
    bad = [k for k in tasks if k not in TASK_IDS]
    if bad:
        raise ValueError(f"unknown task ids {bad}; cube-single has tasks {list(TASK_IDS)}")
    agent = load_batch_agent(checkpoint, device, seed, **planner_overrides)
    key = run_key(checkpoint, env_name, episodes, seed, n_envs, agent.planner.cfg)
    saved = load_partial(partial, key) if partial is not None and Path(partial).exists() else {}
    kept = dict(per_task=saved.get("per_task", {}), cost=saved.get("cost", {}), videos=saved.get("videos", {}))
    done = {k: v for k, v in kept["per_task"].items() if int(k) in tasks}
    cost = {k: v for k, v in kept["cost"].items() if k in done}  # per task: calls, plan s, wall s, commit
    videos = {k: v for k, v in kept["videos"].items() if k in done}
    commits = {c["git_commit"] for c in cost.values()} - {commit}
    if done:
        print(f"continuing {partial}: tasks {', '.join(done)} taken from it"
              + (f" (run at commit {', '.join(sorted(commits))}, this one at {commit})" if commits else ""),
              file=sys.stderr)
    per_task = {}
    for task in tasks:
        if str(task) in done:
            per_task[str(task)] = done[str(task)]
            continue
        t_task, calls, plan_s = time.time(), agent.plan_calls, agent.plan_time_s
        seeds = start_task(agent, seed, task, episodes)
        recs, bar = [], tqdm(total=episodes, desc=f"task {task} {TASK_NAMES[task]}", disable=not progress)
        for start in range(0, episodes, n_envs):
            film = video_dir is not None and start == 0
            r, frames = run_episodes(agent, env_name, task, seeds[start:start + n_envs], film, progress_bar=bar)
            recs += r
            if film:
                videos[str(task)] = str(write_mp4(Path(video_dir) / f"task{task}.mp4", frames))
        bar.close()
        lengths = [r["length"] for r in recs if r["success"]]
        per_task[str(task)] = dict(
            name=TASK_NAMES[task], success_rate=float(np.mean([r["success"] for r in recs])),
            mean_length_success=float(np.mean(lengths)) if lengths else None,
            lengths_success=lengths, lift_rate=float(np.mean([r["max_lift"] > 0.2 for r in recs])),
            mean_displacement=float(np.mean([r["displacement"] for r in recs])),
            contact_rate=float(np.mean([r["contact_steps"] > 0 for r in recs])), episodes=recs)
        cost[str(task)] = dict(plan_calls=agent.plan_calls - calls, plan_time_s=agent.plan_time_s - plan_s,
                               wall_time_s=time.time() - t_task, git_commit=commit)
        if partial is not None:  # atomic, as the result: a run killed mid-write keeps its finished tasks
            tmp = Path(partial).with_name(Path(partial).name + ".tmp")
            tmp.write_text(json.dumps(dict(key=key, command=command,  # saved tasks outside ``tasks`` kept
                                           **{k: {**kept[k], **new} for k, new in
                                              dict(per_task=per_task, cost=cost, videos=videos).items()})))
            tmp.replace(partial)
    wall = sum(c["wall_time_s"] for c in cost.values())
    plan_calls, plan_s = sum(c["plan_calls"] for c in cost.values()), sum(c["plan_time_s"] for c in cost.values())
    env_steps = sum(r["length"] for t in per_task.values() for r in t["episodes"])
    all_len = [l for t in per_task.values() for l in t["lengths_success"]]
    cfg = agent.planner.cfg
    return dict(
        checkpoint=str(checkpoint), env=env_name, episodes_per_task=episodes, tasks=list(tasks), seed=seed,
        overall_success=float(np.mean([t["success_rate"] for t in per_task.values()])),
        mean_length_success=float(np.mean(all_len)) if all_len else None,
        per_task=per_task, planner=dict(cfg.__dict__), plan_calls=plan_calls,
        plan_call_ms=1000 * plan_s / max(plan_calls, 1),
        wall_time_s=wall, env_steps=env_steps, env_steps_per_s=env_steps / wall, n_envs=n_envs,
        train_step=ckpt.get("step"), train_wall_time_s=ckpt.get("wall_time_s"), config=ckpt["config"],
        git_commit=commit, torch_threads=torch.get_num_threads(), videos=videos,
        resumed_tasks=[int(k) for k in done], checkpoint_sha256=key["checkpoint_sha256"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pad_mini.evaluate", description=__doc__.split("\n")[0])
    ap.add_argument("--checkpoint", required=True, type=Path)
    ap.add_argument("--episodes", type=int, default=20, help="episodes per task (paper: 20)")
    ap.add_argument("--tasks", type=int, nargs="+", default=list(TASK_IDS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--env", default=None, help="default: the checkpoint's dataset")
    ap.add_argument("--envs", type=int, default=PROTOCOL_BATCH, help="environments run side by side")
    ap.add_argument("--video-dir", type=Path, default=None)
    ap.add_argument("--num-candidates", type=int, default=None)
    ap.add_argument("--top-k", type=int, default=None)
    ap.add_argument("--refine-steps", type=int, default=None)
    ap.add_argument("--replan-every", type=int, default=None)
    ap.add_argument("--act-steps", type=int, default=None,
                    help="env actions executed per plan (default: all N*s decoded; 1: replan every env step)")
    ap.add_argument("--warm-start", type=int, default=None,
                    help="candidates started from the previous plan (default: the checkpoint's; paper: 0)")
    ap.add_argument("--lambda-scale", type=float, default=None,
                    help="selection logits = -scale * lambda over the top K (default: the checkpoint's; paper: 1)")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--out", required=True, type=Path)
    args = ap.parse_args(argv)
    import torch

    if args.threads:
        torch.set_num_threads(args.threads)
    command = "python -m pad_mini.evaluate " + " ".join(argv if argv is not None else sys.argv[1:])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    try:
        res = evaluate(args.checkpoint, args.episodes, args.tasks, args.seed, args.video_dir, args.env,
                       args.envs, partial=partial_path(args.out), command=command,
                       num_candidates=args.num_candidates, top_k=args.top_k,
                       refine_steps=args.refine_steps, replan_every=args.replan_every,
                       act_steps=args.act_steps, warm_start=args.warm_start, lambda_scale=args.lambda_scale)
    except (FileNotFoundError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    res["command"] = command
    tmp = args.out.with_name(args.out.name + ".tmp")
    tmp.write_text(json.dumps(res, indent=1))
    tmp.replace(args.out)  # atomic: a killed run never leaves a truncated result
    part = partial_path(args.out)
    if part.exists() and set(json.loads(part.read_text())["per_task"]) <= set(res["per_task"]):
        part.unlink()  # all its tasks are in the result now
    rates = " ".join(f"t{k}={v['success_rate']:.2f}" for k, v in res["per_task"].items())
    print(f"overall success {res['overall_success']:.3f} ({rates}); plan call {res['plan_call_ms']:.0f} ms; "
          f"{res['wall_time_s'] / 60:.1f} min; wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
