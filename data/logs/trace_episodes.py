"""Step-by-step trace of chosen protocol episodes (eval seed 0, the protocol batch of 10, so outcomes match
pad_mini.evaluate): every 4th step the cube-goal xy distance and height (cm), gripper contact and opening
(obs 18, 17), effector-cube distance (cm) and the decoded action (gripper, xyz). Thirteenth session.
Usage: python data/logs/trace_episodes.py CHECKPOINT TASK EPISODES (comma-separated, e.g. 0,7)"""
import sys, numpy as np, torch
sys.path.insert(0,'.')
from pad_mini.envs import make_eval_env
from pad_mini.evaluate import episode_seed
from pad_mini.agent import load_batch_agent
from pad_mini.checkpoint import load_raw
torch.set_num_threads(1)
ck=sys.argv[1]; task=int(sys.argv[2]); show=[int(x) for x in sys.argv[3].split(',')]
env_name='cube-single-noisy-v0' if 'noisy' in str(load_raw(ck).get('dataset','')) else 'cube-single-play-v0'
agent=load_batch_agent(ck,None,0)
agent.planner.gen.manual_seed(episode_seed(0,task,10**9))
seeds=[episode_seed(0,task,e) for e in range(10)]
envs=[make_eval_env(env_name) for _ in seeds]
f=[e.reset(seed=s,options=dict(task_id=task)) for e,s in zip(envs,seeds)]
obs=np.array([o for o,_ in f]); goals=np.array([i['goal'] for _,i in f]); agent.reset(goals)
active=np.ones(10,bool); t=0; log={i:[] for i in show}
while active.any():
    a=agent.act(obs,active)
    for i in np.flatnonzero(active):
        ob,_,te,tr,info=envs[i].step(a[i]); obs[i]=ob
        if i in log and t%4==0:
            g=goals[i]
            log[i].append(f"t{t:3d} xy {10*np.linalg.norm(ob[19:21]-g[19:21]):5.1f} z {10*(ob[21]-g[21]):5.1f} c {ob[18]:.1f} grip {ob[17]:.2f} eff-cube {10*np.linalg.norm(ob[12:15]-ob[19:22]):5.1f} a_g {a[i][4]:+.2f} a_xyz {a[i][0]:+.2f} {a[i][1]:+.2f} {a[i][2]:+.2f}")
        if te or tr: active[i]=False
    t+=1
for i in show:
    print('episode',i); print('\n'.join(log[i]))
