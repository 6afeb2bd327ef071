"""Where does a plan mean to put the cube, and where does the cube end up? (thirteenth session)

Replays the first N protocol episodes of each task (eval seed 0: the same seeds, batch and planner
generator as ``pad_mini.evaluate``, so each episode's outcome is the protocol's) and reads, with the
linear latent probe (``analysis.fit_probe``, fitted on the checkpoint's validation split), the cube
position out of (a) the current latent f(s_t), and (b) the last latent of the chosen plan (where
the plan puts the cube at its horizon), at every planning call. At the end of each episode it prints
the cube's real distance to the goal in the table plane, the probe's reading of it from f(s_T) and
the last plan's intended distance. A failure whose last plan ends near the goal is one of
execution (g, contact); one whose plan ends where the cube already lies is one of the energy
(the plan believes the goal reached).
Usage: python data/logs/plan_target.py CHECKPOINT [EPISODES_PER_TASK (<= 10)] [--refine-steps T]
"""
import argparse, sys
import numpy as np, torch
sys.path.insert(0, '.')
from pad_mini import analysis
from pad_mini.agent import load_batch_agent
from pad_mini.checkpoint import load_raw
from pad_mini.envs import make_eval_env, TASK_IDS
from pad_mini.evaluate import episode_seed

ap = argparse.ArgumentParser()
ap.add_argument('checkpoint'); ap.add_argument('episodes', type=int, nargs='?', default=10)
ap.add_argument('--refine-steps', type=int, default=None)
args = ap.parse_args()
assert args.episodes <= 10, 'the protocol batches 10 episodes: more would change the planner draws'
torch.set_num_threads(1)
ckpt = load_raw(args.checkpoint)
env_name = 'cube-single-noisy-v0' if 'noisy' in str(ckpt.get('dataset', '')) else 'cube-single-play-v0'
agent = load_batch_agent(args.checkpoint, None, 0, refine_steps=args.refine_steps)
states = analysis.load_states(env_name, 100, progress=False)
probe = analysis.fit_probe(agent.planner, states)
print(args.checkpoint, env_name, 'T =', agent.planner.cfg.refine_steps)
print('probe held-out RMSE (cm): ' + ', '.join(f"{k} {100 * v:.1f}" for k, v in probe.rmse_m.items()))
C = analysis.CUBE
rows = []
for task in TASK_IDS:
    agent.planner.gen.manual_seed(episode_seed(0, task, 10**9))
    seeds = [episode_seed(0, task, e) for e in range(args.episodes)]
    envs = [make_eval_env(env_name) for _ in seeds]
    obs, goals = [], []
    for env, s in zip(envs, seeds):
        ob, info = env.reset(seed=s, options=dict(task_id=task))
        obs.append(ob); goals.append(info['goal'])
    obs, goals = np.array(obs), np.array(goals)
    goal_m = analysis.to_metres(goals[:, C])                                   # (E, 3)
    agent.reset(goals)
    E = len(envs); active = np.ones(E, bool); success = np.zeros(E, bool)
    plan_end = np.full((E, 3), np.nan); now_read = np.full((E, 3), np.nan)
    while active.any():
        need = [i for i in np.flatnonzero(active) if not agent.queue[i]]
        actions = agent.act(obs, active)
        if need:
            p = agent.last_plan
            plan_end[need] = probe(p.z_plan[:, -1].numpy())[:, :3]            # (E', 3) plan's horizon end
            now_read[need] = probe(p.z_past[:, -1].numpy())[:, :3]            # (E', 3) f(s_t) read
        for i in np.flatnonzero(active):
            ob, _, term, trunc, info = envs[i].step(actions[i]); obs[i] = ob
            if term or trunc:
                active[i] = False; success[i] = bool(info['success'])
    z_end = analysis.encode(agent.planner, obs)                               # (E, D) f(s_T)
    end_read = probe(z_end)[:, :3]
    real = analysis.to_metres(obs[:, C])
    xy = lambda a: 100 * np.linalg.norm(a[:, :2] - goal_m[:, :2], axis=1)    # cm, table plane
    for i in range(E):
        rows.append((task, success[i], xy(real)[i], xy(end_read)[i], xy(plan_end)[i], xy(now_read)[i],
                     100 * (real[i, 2] - goal_m[i, 2])))
        print(f"task {task} ep {i} {'OK  ' if success[i] else 'FAIL'} cube-goal xy {rows[-1][2]:5.1f} cm | "
              f"read from f(s_T) {rows[-1][3]:5.1f} | last plan's end {rows[-1][4]:5.1f} | "
              f"f(s) at that call {rows[-1][5]:5.1f} | height {rows[-1][6]:5.1f} cm", flush=True)
    for env in envs:
        env.close()
a = np.array(rows, dtype=float)
ok, far = a[:, 1] == 1, (a[:, 1] == 0) & (a[:, 2] > 4)
print(f"success {ok.mean():.2f} over {len(a)} episodes")
for name, m in (('successes', ok), ('failures set down > 4 cm off (xy)', far)):
    if m.any():
        print(f"{name} (n={m.sum()}): median real {np.median(a[m, 2]):.1f} cm, read from f(s_T) "
              f"{np.median(a[m, 3]):.1f}, last plan's end {np.median(a[m, 4]):.1f} cm off the goal; "
              f"plans ending within 4 cm of the goal: {(a[m, 4] < 4).sum()} of {m.sum()}")
