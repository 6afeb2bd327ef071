"""Closed-loop evaluation with OGBench's protocol (paper Sec. 5, App. A).

    python -m pad_mini.evaluate --checkpoint data/checkpoints/pad_cpu_cube-single-play.pt \\
        --episodes 20 --seed 0 --workers 2 --out data/results/NAME.json [--tasks 1 2 3 4 5] [--video-dir DIR]

An episode runs until ``terminated or truncated`` (200 steps, or the goal is reached) and succeeds
if ``info['success']`` at its last step. The episodes of a task run in batches of ``--envs``
environments planned for in one batched call; each batch reseeds the planner from (seed, task,
batch), so a batch's outcome is its own and the result does not depend on ``--workers``, the
processes the batches are split across. Rendering a video episode changes nothing that is counted.
A baseline's checkpoint (``pad_mini.baselines``: GCBC, GCIQL) is evaluated the same way, with its
policy in place of the planner. A read that is killed resumes when the same command runs again: finished batches are
kept in ``OUT.partial.jsonl`` until the result is written (they count only for the same checkpoint,
episodes, tasks, seed and plan setting). An existing ``--out`` is replaced only with ``--overwrite``,
and stays as it was until the new result is complete.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from .checkpoint import file_sha256, weights_sha256
from .checks import check_out_dir, check_out_file, check_seed, warn_threads
from .cores import (check_device, default_workers, stop_workers_on_sigterm, torch_threads, usable_cores,
                    worker_devices)
from .layout import CONTACT, CUBE_XYZ, DATASETS, EFFECTOR_XYZ, TASK_IDS, TASK_NAMES
from .seeding import derive_seed

LIFTED = 0.2  # a lift of 2 cm (the state's positions are metres x 10) counts as lifted
PROTOCOL_BATCH = 10  # episodes of a task run side by side (``--envs``): they share the planner's draws


def episode_seed(seed: int, task: int, episode: int) -> int:
    """The env seed of one protocol episode; disjoint from the data seeds ``(seed, episode)``."""
    return derive_seed(seed, 1_000_003, task, episode)


def run_episodes(agent, env_name: str, task: int, seeds: list[int], video: bool = False,
                 max_steps: int | None = None, progress_bar=None) -> tuple[list[dict], list]:
    """Roll out ``len(seeds)`` episodes of one task side by side; env 0 is filmed if ``video``.

    Returns per-episode records and the video frames (empty when not filmed).
    """
    from .envs import make_eval_env
    from .video import side_by_side

    envs = [make_eval_env(env_name, render=(video and i == 0)) for i in range(len(seeds))]
    obs, goals, frames, goal_frame = [], [], [], None
    for i, (env, s) in enumerate(zip(envs, seeds)):
        ob, info = env.reset(seed=s, options=dict(task_id=task, render_goal=(video and i == 0)))
        obs.append(ob)
        goals.append(info["goal"])
        if video and i == 0:
            goal_frame = info["goal_rendered"]
            frames.append(side_by_side(goal_frame, env.render()))
    obs, goals = np.array(obs), np.array(goals)
    starts = obs[:, CUBE_XYZ].copy()
    agent.reset(goals)
    E = len(envs)
    active, steps, success = np.ones(E, bool), np.zeros(E, int), np.zeros(E, bool)
    max_lift, contact_steps = np.zeros(E), np.zeros(E, int)
    min_reach = np.linalg.norm(obs[:, EFFECTOR_XYZ] - obs[:, CUBE_XYZ], axis=1)  # effector to cube
    lam_trace = [[] for _ in range(E)]   # per env: [step, lambda of the chosen candidate] per plan call
    t = 0
    while active.any() and (max_steps is None or t < max_steps):
        actions = agent.act(obs, active)
        for i in getattr(agent, "replanned", ()):      # a planner (the baselines have none): Alg. 2, line 11's pick
            plan = agent.in_force[i]
            lam_trace[i].append([t, round(float(plan.lam[0, plan.chosen[0]]), 4)])
        for i in np.flatnonzero(active):
            ob, _, terminated, truncated, info = envs[i].step(actions[i])
            obs[i] = ob
            steps[i] += 1
            max_lift[i] = max(max_lift[i], ob[CUBE_XYZ][2] - starts[i][2])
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
        # observation units (x10 of metres): lift = cube z gain, displacement = how much closer to
        # the goal the cube ended, min_reach = closest effector-cube distance, contact = gripper touching
        recs.append(dict(seed=seeds[i], success=bool(success[i]), length=int(steps[i]),
                         max_lift=float(max_lift[i]), final_dist=final, start_dist=start,
                         displacement=start - final, min_reach=float(min_reach[i]),
                         contact_steps=int(contact_steps[i]), final_contact=bool(obs[i][CONTACT] > 0.5),
                         lambda_chosen=lam_trace[i]))
    return recs, frames


def git_commit() -> str:
    """The commit of the code that ran (``unknown`` outside a git checkout)."""
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                              cwd=Path(__file__).parent).stdout.strip() or "unknown"
    except OSError:
        return "unknown"


def checkpoint_env(ckpt: dict) -> str:
    """The env a checkpoint is evaluated on: the one whose dataset it was trained on."""
    name = Path(str(ckpt.get("dataset", ""))).stem
    if name not in DATASETS:
        raise ValueError(f"cannot tell the env from the checkpoint's dataset {ckpt.get('dataset')!r}: "
                         f"pass --env, one of {DATASETS}")
    return name


# -- one batch of episodes: the unit of work a worker process runs --------------------------
_AGENT: dict = {}  # this process's agent, built once per checkpoint and plan settings
_DEVICE: list = []  # this worker's own device, when ``worker_devices`` gave each its own


def _pin_device(devices: list, counter) -> None:
    """A pool worker's initializer: take the next device of ``devices``."""
    with counter.get_lock():
        i = counter.value
        counter.value += 1
    _DEVICE[:] = [devices[i % len(devices)]]


def _run_batch(job: dict) -> dict:
    from .agent import load_batch_agent
    from .video import write_mp4

    if _DEVICE:
        job = dict(job, device=_DEVICE[0])
    key = json.dumps([str(job["checkpoint"]), job["device"], job["bf16"], job["overrides"]])
    if key not in _AGENT:
        _AGENT.clear()
        if job["baseline"]:
            from .baselines import load_baseline_agent

            torch_threads(job["threads"])
            _AGENT[key] = load_baseline_agent(job["checkpoint"], job["baseline"])
        else:
            _AGENT[key] = load_batch_agent(job["checkpoint"], job["device"], threads=job["threads"],
                                           bf16=job["bf16"], **job["overrides"])
    agent = _AGENT[key]
    task, start, seed = job["task"], job["start"], job["seed"]
    if not job["baseline"]:
        agent.planner.gen.manual_seed(episode_seed(seed, task, 10**9 + start))   # this batch's own draws
    calls, plan_s, t0 = agent.plan_calls, agent.plan_time_s, time.time()
    seeds = [episode_seed(seed, task, e) for e in range(start, start + job["count"])]
    recs, frames = run_episodes(agent, job["env"], task, seeds, video=job["video_dir"] is not None)
    video = str(write_mp4(Path(job["video_dir"]) / f"task{task}.mp4", frames)) if frames else None
    return dict(task=task, start=start, episodes=recs, video=video, plan_calls=agent.plan_calls - calls,
                plan_time_s=agent.plan_time_s - plan_s, wall_time_s=time.time() - t0)


def evaluate(checkpoint, episodes: int = 20, tasks=TASK_IDS, seed: int = 0, video_dir=None,
             env_name: str | None = None, n_envs: int = PROTOCOL_BATCH, workers: int = 1,
             progress: bool = True, device=None, bf16: bool = False, threads: int = 1, partial=None,
             **overrides) -> dict:
    """Evaluate a checkpoint on cube-single tasks; return the result dict (what the CLI writes).

    ``workers`` processes (each with its own envs and one torch thread) share the batches; with one
    worker the batches run in this process with ``threads`` torch threads. ``device``: where the
    planner runs (None: CUDA when present); ``cuda`` with several GPUs visible spreads the workers
    over them (``worker_devices``). A GPU draws other noise than a CPU: its results are its own. ``overrides``: plan
    settings (num_candidates, top_k, refine_steps, replan_every). ``partial``: a JSON-lines file
    that records each finished batch; a call with the same checkpoint and settings skips the batches
    it holds (an interrupted protocol resumes with the same outcome, since each batch reseeds itself).
    ``workers`` is capped to the cores this process may use and to the batches left; the result
    records the number that ran.
    """
    from tqdm.auto import tqdm

    from .baselines import FORMATS as BASELINES
    from .checkpoint import READABLE, config_of, default_device, load_raw

    if min(episodes, n_envs, workers, threads) < 1:
        raise ValueError(f"episodes ({episodes}), envs ({n_envs}), workers ({workers}) and threads ({threads}) "
                         "must each be at least 1")
    tasks = list(tasks)
    bad = [k for k in tasks if k not in TASK_IDS]
    if bad or not tasks:
        raise ValueError(f"unknown task ids {bad or '(none given)'}; cube-single has tasks {list(TASK_IDS)}")
    twice = sorted({k for k in tasks if tasks.count(k) > 1})
    if twice:
        raise ValueError(f"tasks {twice} are given more than once: list each task once")
    seed = check_seed(seed)
    ckpt = load_raw(checkpoint, formats=READABLE + tuple(BASELINES))
    baseline = BASELINES.get(ckpt["format"])                  # 'gcbc', 'gciql': a policy, no planner
    env_name = env_name or checkpoint_env(ckpt)
    if env_name not in DATASETS:
        raise ValueError(f"unknown env {env_name!r}; choose one of {DATASETS}")
    overrides = {k: v for k, v in overrides.items() if v is not None}
    if baseline and (overrides or bf16):
        raise ValueError(f"{checkpoint} is a {baseline.upper()} policy: it has no plan settings to override")
    check_device(device)
    if bf16:
        from .planner import check_bf16

        check_bf16(default_device(device))                    # before any worker starts
    if baseline:
        planner = {baseline: True}
    else:
        from .planner import check_plan_fits

        cfg = config_of(ckpt)
        plan = replace(cfg.plan, **overrides)
        check_plan_fits(plan, cfg.model.horizon)              # before any worker starts
        planner = dict(plan.__dict__, bf16=bf16)
    commit, t_start = git_commit(), time.time()
    sha = file_sha256(checkpoint)
    dev_type = default_device(device).type
    key = dict(sha=sha, env=env_name, seed=seed, n_envs=n_envs, planner=planner, episodes=episodes, tasks=tasks)
    key = json.dumps(key if dev_type == "cpu" else dict(key, device=dev_type), sort_keys=True)  # a GPU's draws differ
    jobs = [dict(checkpoint=str(checkpoint), device=device, baseline=baseline, bf16=bf16, overrides=overrides,
                 env=env_name, seed=seed, task=task, start=start, count=min(n_envs, episodes - start),
                 video_dir=str(video_dir) if video_dir is not None and start == 0 else None)
            for task in tasks for start in range(0, episodes, n_envs)]
    done = list({(r["task"], r["start"]): r for r in _read_partial(partial, key)}.values())   # finished before
    resumed = len(done)
    jobs = [j for j in jobs if (j["task"], j["start"]) not in {(r["task"], r["start"]) for r in done}]
    workers = max(1, min(workers, usable_cores(), len(jobs)))  # the processes that run
    for j in jobs:
        j["threads"] = 1 if workers > 1 else threads
    bar = tqdm(total=episodes * len(tasks), initial=sum(len(r["episodes"]) for r in done),
               desc=f"evaluate {Path(checkpoint).stem}", disable=not progress)

    def record(res):
        done.append(res)
        bar.update(len(res["episodes"]))
        if partial is not None:
            path = Path(partial)
            path.parent.mkdir(parents=True, exist_ok=True)
            cut = path.exists() and path.read_bytes()[-1:] not in (b"", b"\n")   # a kill cut the last line
            with open(path, "a") as f:
                f.write(("\n" if cut else "") + json.dumps(dict(key=key, batch=res)) + "\n")

    if workers == 1:
        for job in jobs:
            record(_run_batch(job))
    else:
        ctx = mp.get_context("spawn")
        with ctx.Pool(workers, initializer=_pin_device, initargs=(worker_devices(device, workers), ctx.Value("i", 0))) as pool:
            for res in pool.imap_unordered(_run_batch, jobs):
                record(res)
    bar.close()
    per_task, videos = {}, {}
    for task in tasks:
        parts = sorted((r for r in done if r["task"] == task), key=lambda r: r["start"])
        recs = [e for r in parts for e in r["episodes"]]
        lengths = [r["length"] for r in recs if r["success"]]
        per_task[str(task)] = dict(
            name=TASK_NAMES[task], success_rate=float(np.mean([r["success"] for r in recs])),
            mean_length_success=float(np.mean(lengths)) if lengths else None, lengths_success=lengths,
            lift_rate=float(np.mean([r["max_lift"] > LIFTED for r in recs])),
            mean_displacement=float(np.mean([r["displacement"] for r in recs])),
            contact_rate=float(np.mean([r["contact_steps"] > 0 for r in recs])), episodes=recs)
        videos.update({str(task): r["video"] for r in parts if r["video"]})
    wall = time.time() - t_start
    plan_calls, plan_s = sum(r["plan_calls"] for r in done), sum(r["plan_time_s"] for r in done)
    env_steps = sum(r["length"] for t in per_task.values() for r in t["episodes"])
    all_len = [l for t in per_task.values() for l in t["lengths_success"]]
    return dict(
        checkpoint=str(checkpoint), env=env_name, episodes_per_task=episodes, tasks=list(tasks), seed=seed,
        overall_success=float(np.mean([t["success_rate"] for t in per_task.values()])),
        mean_length_success=float(np.mean(all_len)) if all_len else None,
        per_task=per_task, planner=planner, plan_calls=plan_calls,
        plan_call_ms=1000 * plan_s / max(plan_calls, 1), wall_time_s=wall, env_steps=env_steps,
        env_steps_per_s=env_steps / wall, n_envs=n_envs, workers=workers,
        train_step=ckpt.get("step"), train_wall_time_s=ckpt.get("wall_time_s"), config=ckpt["config"],
        dataset_fingerprint=ckpt.get("dataset_fingerprint"),   # the split it trained on (None: not stored)
        git_commit=commit, torch_threads=1 if workers > 1 else threads, videos=videos, device=dev_type,
        checkpoint_sha256=sha, weights_sha256=weights_sha256(ckpt), resumed_batches=resumed)


def write_result(res: dict, out: Path, partial=None) -> None:
    """Write ``res`` to ``out`` atomically (a killed run never leaves a truncated file), then drop
    the ``partial`` file of finished batches it no longer needs."""
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(json.dumps(res, indent=1))
    tmp.replace(out)
    if partial is not None:
        Path(partial).unlink(missing_ok=True)


def _read_partial(path, key: str) -> list[dict]:
    """The batches a ``partial`` file holds for these settings (none if it is absent; a line that
    says so when it holds only other settings' batches); a last line cut short by a kill is read again."""
    if path is None or not Path(path).exists():
        return []
    rows = []
    for line in Path(path).read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    mine = [r["batch"] for r in rows if r.get("key") == key]
    if rows and not mine:
        print(f"note: {path} holds batches of another checkpoint or setting (episodes, tasks, seed, plan): "
              "starting over", file=sys.stderr)
    return mine


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pad_mini.evaluate", description=__doc__.split("\n")[0])
    ap.add_argument("--checkpoint", required=True, type=Path)
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--episodes", type=int, default=20, help="episodes per task (paper: 20)")
    ap.add_argument("--tasks", type=int, nargs="+", default=list(TASK_IDS))
    ap.add_argument("--seed", type=int, default=0, help="evaluation seed (0: the reported numbers)")
    ap.add_argument("--env", default=None, help="default: the checkpoint's dataset")
    ap.add_argument("--envs", type=int, default=PROTOCOL_BATCH, help="environments planned for together")
    ap.add_argument("--workers", type=int, default=None,
                    help="processes sharing the episodes (default: 2 where two cores are free, else 1)")
    ap.add_argument("--video-dir", type=Path, default=None, help="film the first episode of each task")
    ap.add_argument("--num-candidates", type=int, default=None, help="B (default: the checkpoint's)")
    ap.add_argument("--top-k", type=int, default=None, help="K (default: the checkpoint's)")
    ap.add_argument("--refine-steps", type=int, default=None, help="T (default: the checkpoint's)")
    ap.add_argument("--replan-every", type=int, default=None, help="N (default: the checkpoint's)")
    ap.add_argument("--bf16", action="store_true", help="plan under bfloat16 autocast (faster, other rounding)")
    ap.add_argument("--threads", type=int, default=1, help="torch threads with --workers 1")
    ap.add_argument("--overwrite", action="store_true",
                    help="replace an existing --out (kept as it was until the new result is complete)")
    ap.add_argument("--device", default=None,
                    help="where the planner runs: cpu, cuda (several GPUs: the workers round-robin) or cuda:N "
                         "(default: CUDA when present)")
    args = ap.parse_args(argv)
    stop_workers_on_sigterm()
    command = "python -m pad_mini.evaluate " + " ".join(argv if argv is not None else sys.argv[1:])
    partial = args.out.with_name(args.out.name + ".partial.jsonl")   # a killed read resumes from it
    try:
        check_out_file(args.out)
        if args.video_dir is not None:
            check_out_dir(args.video_dir, "--video-dir")
        if args.out.exists() and not args.overwrite:
            raise FileExistsError(f"{args.out} exists: pass --overwrite to replace it, or choose another --out")
        warn_threads(args.threads)
        check_device(args.device)
        if args.workers is not None and args.workers > usable_cores():
            print(f"note: --workers {args.workers} is more than the {usable_cores()} cores this process may use: "
                  f"{usable_cores()} will run (the result records it)", file=sys.stderr)
        res = evaluate(args.checkpoint, args.episodes, args.tasks, args.seed, args.video_dir, args.env,
                       args.envs, default_workers(args.device) if args.workers is None else args.workers,
                       num_candidates=args.num_candidates, device=args.device, bf16=args.bf16,
                       threads=args.threads, partial=partial, top_k=args.top_k,
                       refine_steps=args.refine_steps, replan_every=args.replan_every)
    except (FileNotFoundError, FileExistsError, ValueError, TypeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    res["command"] = command
    write_result(res, args.out, partial)
    rates = " ".join(f"t{k}={v['success_rate']:.2f}" for k, v in res["per_task"].items())
    print(f"overall success {res['overall_success']:.3f} ({rates}); plan call {res['plan_call_ms']:.0f} ms; "
          f"{res['wall_time_s'] / 60:.1f} min with {res['workers']} worker(s); wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
