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
from pad_mini.envs import TASK_IDS
from pad_mini.evaluate import checkpoint_env, protocol_episodes

ap = argparse.ArgumentParser()
ap.add_argument('checkpoint'); ap.add_argument('episodes', type=int, nargs='?', default=10)
ap.add_argument('--refine-steps', type=int, default=None)
args = ap.parse_args()
torch.set_num_threads(1)
ckpt = load_raw(args.checkpoint)
env_name = checkpoint_env(ckpt)
agent = load_batch_agent(args.checkpoint, None, 0, refine_steps=args.refine_steps)
states = analysis.load_states(env_name, 100, progress=False)
probe = analysis.fit_probe(agent.planner, states)
print(args.checkpoint, env_name, 'T =', agent.planner.cfg.refine_steps)
print('probe held-out RMSE (cm): ' + ', '.join(f"{k} {100 * v:.1f}" for k, v in probe.rmse_m.items()))
C = analysis.CUBE
rows = []
for task in TASK_IDS:
    E = args.episodes
    plan_end = np.full((E, 3), np.nan); now_read = np.full((E, 3), np.nan)
    obs, goals, success = np.zeros((E, 28)), np.zeros((E, 28)), np.zeros(E, bool)

    def follow(s):
        if s.replanned:                                                        # this step's plan is new
            plan_end[s.env] = probe(s.plan.z_plan[:, -1].numpy())[0, :3]      # (3,) the plan's horizon end
            now_read[s.env] = probe(s.plan.z_past[:, -1].numpy())[0, :3]      # (3,) f(s_t) read
        obs[s.env], goals[s.env], success[s.env] = s.next_obs, s.goal, s.success

    protocol_episodes(agent, env_name, task, E, on_step=follow)
    goal_m = analysis.to_metres(goals[:, C])                                   # (E, 3)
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
a = np.array(rows, dtype=float)
ok, far = a[:, 1] == 1, (a[:, 1] == 0) & (a[:, 2] > 4)
print(f"success {ok.mean():.2f} over {len(a)} episodes")
for name, m in (('successes', ok), ('failures set down > 4 cm off (xy)', far)):
    if m.any():
        print(f"{name} (n={m.sum()}): median real {np.median(a[m, 2]):.1f} cm, read from f(s_T) "
              f"{np.median(a[m, 3]):.1f}, last plan's end {np.median(a[m, 4]):.1f} cm off the goal; "
              f"plans ending within 4 cm of the goal: {(a[m, 4] < 4).sum()} of {m.sum()}")
