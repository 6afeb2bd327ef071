"""Mid-air drops: the gripper lets go of the cube more than 3 cm above the table and it falls (thirteenth session).

In a dataset (its validation split): how often per 1,000 rows the cube is dropped, against how often it is
lifted. In closed loop (with CHECKPOINT): the first N protocol episodes of each task, replayed with the
protocol's seeds and planner draws (as ``pad_mini.evaluate`` runs them, so outcomes match its results),
counting drops per episode, split by success.
Usage: python data/logs/drop_count.py [--checkpoint CKPT] [--episodes N (<= 10)] [--tasks 1 2 ...]
"""
import argparse, sys
import numpy as np, torch
sys.path.insert(0, '.')
from pad_mini.envs import make_eval_env, TASK_IDS, OBS_LAYOUT
from pad_mini.evaluate import episode_seed

Z, CONTACT = OBS_LAYOUT['cube_xyz'].start + 2, OBS_LAYOUT['gripper_contact'].start
TABLE_Z, UP, FALL, AFTER = None, 0.3, 0.2, 8   # obs units (x10 of metres): 3 cm up, 2 cm fall, within 8 steps


def drops(o: np.ndarray, table_z: float) -> int:
    """Rows (T, S) of one episode -> mid-air drops: contact 1 -> 0 while the cube is > 3 cm up,
    and the cube falls > 2 cm in the next 8 steps."""
    z, c = o[:, Z], o[:, CONTACT] > 0.5
    t = np.arange(1, len(o) - AFTER)
    return int((c[t - 1] & ~c[t] & (z[t] - table_z > UP) & (z[t + AFTER] < z[t] - FALL)).sum())


ap = argparse.ArgumentParser()
ap.add_argument('--checkpoint'); ap.add_argument('--episodes', type=int, default=10)
ap.add_argument('--tasks', type=int, nargs='+', default=list(TASK_IDS))
args = ap.parse_args()
for kind in ('play', 'noisy'):
    with np.load(f'data/datasets/cube-single-{kind}-v0-val.npz') as f:
        o, term = f['observations'], f['terminals']
    table_z = float(np.percentile(o[:, Z], 1))
    ends = np.flatnonzero(term) + 1
    n = sum(drops(o[a:b], table_z) for a, b in zip(np.r_[0, ends[:-1]], ends))
    lifts = ((o[1:, Z] - table_z > UP) & (o[:-1, Z] - table_z <= UP)).sum()
    print(f"{kind} validation split: {n} drops and {lifts} lifts past 3 cm in {len(o):,} rows "
          f"({1000 * n / len(o):.1f} drops per 1,000 rows)")
if not args.checkpoint:
    sys.exit(0)
assert args.episodes <= 10, 'the protocol batches 10 episodes: more would change the planner draws'
from pad_mini.agent import load_batch_agent
from pad_mini.checkpoint import load_raw
torch.set_num_threads(1)
env_name = 'cube-single-noisy-v0' if 'noisy' in str(load_raw(args.checkpoint).get('dataset', '')) else 'cube-single-play-v0'
agent = load_batch_agent(args.checkpoint, None, 0)
print(args.checkpoint, env_name, 'T =', agent.planner.cfg.refine_steps)
out = []
for task in args.tasks:
    agent.planner.gen.manual_seed(episode_seed(0, task, 10**9))
    seeds = [episode_seed(0, task, e) for e in range(args.episodes)]
    envs = [make_eval_env(env_name) for _ in seeds]
    first = [env.reset(seed=s, options=dict(task_id=task)) for env, s in zip(envs, seeds)]
    obs = np.array([ob for ob, _ in first]); agent.reset(np.array([info['goal'] for _, info in first]))
    table_z = float(obs[:, Z].min())
    rows = [[ob] for ob in obs]; active = np.ones(len(envs), bool); success = np.zeros(len(envs), bool)
    while active.any():
        actions = agent.act(obs, active)
        for i in np.flatnonzero(active):
            ob, _, term_, trunc, info = envs[i].step(actions[i]); obs[i] = ob; rows[i].append(ob)
            if term_ or trunc:
                active[i] = False; success[i] = bool(info['success'])
    for i, r in enumerate(rows):
        out.append((task, success[i], drops(np.array(r), table_z)))
        print(f"task {task} ep {i} {'OK  ' if success[i] else 'FAIL'} drops {out[-1][2]}", flush=True)
    for env in envs:
        env.close()
a = np.array(out)
for name, m in (('successes', a[:, 1] == 1), ('failures', a[:, 1] == 0)):
    if m.any():
        print(f"{name} (n={m.sum()}): {a[m, 2].sum()} drops, episodes with a drop {(a[m, 2] > 0).sum()}")
