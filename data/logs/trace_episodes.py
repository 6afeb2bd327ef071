"""Step-by-step trace of chosen protocol episodes (eval seed 0, the protocol batch of 10, so outcomes match
pad_mini.evaluate): every 4th step the cube-goal xy distance and height (cm), gripper contact and opening
(obs 18, 17), effector-cube distance (cm) and the decoded action (gripper, xyz). Thirteenth session.
Usage: python data/logs/trace_episodes.py CHECKPOINT TASK EPISODES (comma-separated, e.g. 0,7)"""
import sys, numpy as np, torch
sys.path.insert(0, '.')
from pad_mini.evaluate import checkpoint_env, protocol_episodes
from pad_mini.agent import load_batch_agent
from pad_mini.checkpoint import load_raw
torch.set_num_threads(1)
ck = sys.argv[1]; task = int(sys.argv[2]); show = [int(x) for x in sys.argv[3].split(',')]
env_name = checkpoint_env(load_raw(ck))
agent = load_batch_agent(ck, None, 0)
log = {i: [] for i in show}


def trace(s):
    ob, g, a = s.next_obs, s.goal, s.action
    if s.env in log and s.t % 4 == 0:
        log[s.env].append(f"t{s.t:3d} xy {10*np.linalg.norm(ob[19:21]-g[19:21]):5.1f} z {10*(ob[21]-g[21]):5.1f} c {ob[18]:.1f} grip {ob[17]:.2f} eff-cube {10*np.linalg.norm(ob[12:15]-ob[19:22]):5.1f} a_g {a[4]:+.2f} a_xyz {a[0]:+.2f} {a[1]:+.2f} {a[2]:+.2f}")


protocol_episodes(agent, env_name, task, on_step=trace)
for i in show:
    print('episode', i); print('\n'.join(log[i]))
