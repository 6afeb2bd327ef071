"""Success against the rotation the goal's cube orientation asks for (evaluation goals have yaw 0, starts a
random yaw; the data's oracle turns the cube at most 45 deg, to the nearest of its 4 symmetric yaws).
Each episode is reset again from its recorded seed to read its start. Usage: python data/logs/yaw_offset.py RESULT.json..."""
import json, sys, numpy as np
sys.path.insert(0, '.')
from pad_mini.envs import make_eval_env
res = [json.load(open(p)) for p in sys.argv[1:]]
env = make_eval_env(res[0]['env'])
for d in res:
    rows = []
    for t, p in d['per_task'].items():
        for e in p['episodes']:
            ob, info = env.reset(seed=e['seed'], options=dict(task_id=int(t)))
            y0 = np.arctan2(ob[27], ob[26]); yg = np.arctan2(info['goal'][27], info['goal'][26])
            dy = (y0 - yg + np.pi) % (2 * np.pi) - np.pi     # rotation the goal's representation asks for
            rows.append((abs(dy), e['success']))
    a = np.array(rows)
    near = a[:, 0] <= np.pi / 4
    print(d['checkpoint'], d['seed'], f"overall {a[:,1].mean():.2f}",
          f"| goal yaw within 45 deg of the start: {a[near,1].mean():.2f} (n={near.sum()})",
          f"| 45-135: {a[(~near)&(a[:,0]<=3*np.pi/4),1].mean():.2f} (n={((~near)&(a[:,0]<=3*np.pi/4)).sum()})",
          f"| >135: {a[a[:,0]>3*np.pi/4,1].mean():.2f} (n={(a[:,0]>3*np.pi/4).sum()})")
