"""Mid-air drops: the gripper lets go of the cube more than 3 cm above the table and it falls (thirteenth session).

In a dataset (its validation split): how often per 1,000 rows the cube is dropped, against how often it is
lifted. In closed loop (with CHECKPOINT): the first N protocol episodes of each task, replayed with the
protocol's seeds and planner draws (as ``pad_mini.evaluate`` runs them, so outcomes match its results),
counting drops per episode, split by success. At each drop it also says what the plan in force meant:
a linear probe (ridge on the checkpoint's validation latents) reads the gripper contact (obs 18) from the
planned next latent z_1 and from the current one, beside the gripper action g decoded for the step that let
go. A drop the plan asked for (z_1 reads no contact) is the energy's; one decoded from a plan that still
holds (z_1 reads contact) is g's. Fourteenth session: at every plan made while the cube is held in mid-air,
which of the B candidates let go (their z_1 reads no contact), among all B and among the K lowest energies
that Alg. 2 selects from, split by whether the plan led to a drop: does the energy prefer letting go?
Usage: python data/logs/drop_count.py [--checkpoint CKPT] [--episodes N (<= 10)] [--tasks 1 2 ...] [--refine-steps T]
"""
import argparse, sys
import numpy as np, torch
sys.path.insert(0, '.')
from pad_mini.envs import TASK_IDS, OBS_LAYOUT
from pad_mini.evaluate import checkpoint_env, protocol_episodes

Z, CONTACT = OBS_LAYOUT['cube_xyz'].start + 2, OBS_LAYOUT['gripper_contact'].start
TABLE_Z, UP, FALL, AFTER = None, 0.3, 0.2, 8   # obs units (x10 of metres): 3 cm up, 2 cm fall, within 8 steps


def drop_steps(o: np.ndarray, table_z: float) -> np.ndarray:
    """Rows (T, S) of one episode -> the rows t of mid-air drops: contact 1 -> 0 while the cube is
    > 3 cm up, and the cube falls > 2 cm in the next 8 steps."""
    z, c = o[:, Z], o[:, CONTACT] > 0.5
    t = np.arange(1, len(o) - AFTER)
    return t[c[t - 1] & ~c[t] & (z[t] - table_z > UP) & (z[t + AFTER] < z[t] - FALL)]


def drops(o: np.ndarray, table_z: float) -> int:
    return len(drop_steps(o, table_z))


ap = argparse.ArgumentParser()
ap.add_argument('--checkpoint'); ap.add_argument('--episodes', type=int, default=10)
ap.add_argument('--tasks', type=int, nargs='+', default=list(TASK_IDS))
ap.add_argument('--refine-steps', type=int, default=None, help="T at inference (default: the checkpoint's)")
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
from pad_mini.agent import load_batch_agent
from pad_mini.checkpoint import load_raw
torch.set_num_threads(1)
env_name = checkpoint_env(load_raw(args.checkpoint))
agent = load_batch_agent(args.checkpoint, None, 0, refine_steps=args.refine_steps)
print(args.checkpoint, env_name, 'T =', agent.planner.cfg.refine_steps)
from pad_mini.analysis import encode
with np.load(f'data/datasets/{env_name}-val.npz') as f:
    vo = f['observations'][:50_000]
X = np.c_[encode(agent.planner, vo), np.ones(len(vo))]                       # (N, D + 1)
fit = len(X) * 3 // 4
W = np.linalg.solve(X[:fit].T @ X[:fit] + 1e-2 * fit * np.eye(X.shape[1]), X[:fit].T @ (vo[:fit, CONTACT] > 0.5))
held_out = ((X[fit:] @ W > 0.5) == (vo[fit:, CONTACT] > 0.5)).mean()
print(f"contact probe: held-out accuracy {held_out:.3f} (threshold 0.5)")
read = lambda z: np.c_[z, np.ones(len(z))] @ W
out, plans, mid_air = [], [], []
span = agent.planner.cfg.act_steps or agent.planner.cfg.replan_every * agent.stride  # env steps one plan serves
for task in args.tasks:
    E = args.episodes
    rows = [[] for _ in range(E)]; why = [[] for _ in range(E)]; success = np.zeros(E, bool)
    holds = [[] for _ in range(E)]                                                 # (t, B frac, top-K frac, chosen)

    def follow(s):
        if s.t == 0:
            rows[s.env].append(s.obs)                                              # the reset state
        z1, zt = s.plan.z_plan[:, 0].numpy(), s.plan.z_past[:, -1].numpy()        # (1, D) each
        why[s.env].append((float(read(z1)[0]), float(read(zt)[0]), float(s.action[4])))  # in force for this step
        if s.replanned and s.obs[CONTACT] > 0.5 and s.obs[Z] - rows[s.env][0][Z] > UP:   # a plan made mid-air
            c = read(s.plan.latents[-1][0, :, 0].numpy()) <= 0.5                            # (B,) candidate lets go
            holds[s.env].append((s.t, c.mean(), c[s.plan.top_k[0].numpy()].mean(), bool(c[int(s.plan.chosen[0])])))
        rows[s.env].append(s.next_obs); success[s.env] = s.success

    protocol_episodes(agent, env_name, task, E, on_step=follow)
    table_z = float(min(r[0][Z] for r in rows))
    for i, r in enumerate(rows):
        ts = drop_steps(np.array(r), table_z)
        out.append((task, success[i], len(ts)))
        # row t is the state after action t-1: the plan in force for that action
        at = '; '.join(f"step {t}: z_1 reads contact {why[i][t - 1][0]:.2f}, z_t {why[i][t - 1][1]:.2f}, "
                       f"gripper action {why[i][t - 1][2]:+.2f}" for t in ts)
        print(f"task {task} ep {i} {'OK  ' if success[i] else 'FAIL'} drops {len(ts)}" + (f" ({at})" if at else ""), flush=True)
        plans.extend(why[i][t - 1] for t in ts)
        # the plan in force at drop row t was made at the latest planning step <= t - 1
        for (t0, b, k, ch), nxt in zip(holds[i], [h[0] for h in holds[i][1:]] + [10**9]):
            mid_air.append((b, k, ch, any(t0 <= t - 1 < min(nxt, t0 + span) for t in ts)))
a = np.array(out)
for name, m in (('successes', a[:, 1] == 1), ('failures', a[:, 1] == 0)):
    if m.any():
        print(f"{name} (n={m.sum()}): {a[m, 2].sum()} drops, episodes with a drop {(a[m, 2] > 0).sum()}")
if plans:
    q = np.array(plans)
    print(f"at the {len(q)} drops, the plan's z_1 read contact > 0.5 in {(q[:, 0] > 0.5).sum()} (g let go of a "
          f"planned hold), <= 0.5 in {(q[:, 0] <= 0.5).sum()} (the plan let go); gripper action median {np.median(q[:, 2]):+.2f}")
if mid_air:
    h = np.array(mid_air, dtype=float)                                               # (plans, 4)
    for name, m in (('plans made mid-air that led to a drop', h[:, 3] == 1), ('the other plans made mid-air', h[:, 3] == 0)):
        if m.any():
            print(f"{name} (n={int(m.sum())}): candidates letting go {h[m, 0].mean():.2f} of B, {h[m, 1].mean():.2f} of "
                  f"the top K; chosen plan lets go in {int(h[m, 2].sum())}")
