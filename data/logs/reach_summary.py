"""The reach / grasp rungs of evaluation results (evaluate.py records them per episode since the
fourth session): success, effector within 2 cm of the cube, gripper contact, lift > 2 cm, mean
displacement toward the goal, median closest effector-cube distance (obs units: x0.1 m); and, for
results with the end-of-episode fields, how the failures ended (never lifted / held / set down).
Usage: .venv/bin/python data/logs/reach_summary.py data/results/levers/L1*.json ..."""
import json
import sys

import numpy as np

for f in sys.argv[1:]:
    d = json.load(open(f))
    eps = [e for t in d["per_task"].values() for e in t["episodes"]]
    if "min_reach" not in eps[0]:
        print(f, "(written before the reach rungs were recorded)")
        continue
    reach = np.array([e["min_reach"] for e in eps])
    print(f"{f}: success {np.mean([e['success'] for e in eps]):.2f}  within 2 cm {np.mean(reach < 0.2):.2f}  "
          f"contact {np.mean([e['contact_steps'] > 0 for e in eps]):.2f}  lift {np.mean([e['max_lift'] > 0.2 for e in eps]):.2f}  "
          f"displacement {np.mean([e['displacement'] for e in eps]):.2f}  median closest {np.median(reach):.3f}")
    fails = [e for e in eps if not e["success"]]
    if fails and "final_contact" in fails[0]:  # the end-of-episode fields (seventh session on)
        lifted = [e for e in fails if e["max_lift"] > 0.2]
        down = [e for e in lifted if not e["final_contact"]]
        print(f"   failures {len(fails)}: never lifted the cube {len(fails) - len(lifted)}, lifted and held it "
              f"at the end {len(lifted) - len(down)}, lifted and set it down off the goal {len(down)} (median "
              f"{np.median([e['final_xy_dist'] for e in down]) if down else float('nan'):.2f} away in the table plane)")
        never = {t: sum(not e["success"] and e["max_lift"] <= 0.2 for e in v["episodes"]) for t, v in d["per_task"].items()}
        print(f"   never lifted, per task: {never}; set down at (table plane, sorted): "
              f"{sorted(round(e['final_xy_dist'], 2) for e in down)}")
        # min_dist = the cube's closest distance to the goal over the episode (0.4 = the 4 cm bar)
        print(f"   failures that ever had the cube within 4 cm of the goal: {sum(e['min_dist'] < 0.4 for e in fails)}")
        # the near misses (twenty-ninth session): within 5 cm at some step; held >= 6 cm up within 6 cm in the plane
        print(f"   failures within 5 cm of the goal at some step: {sum(e['min_dist'] < 0.5 for e in fails)}; "
              f"held at the end >= 6 cm up within 6 cm of the goal in the table plane: "
              f"{sum(e['final_contact'] and e['final_height'] >= 0.6 and e['final_xy_dist'] <= 0.6 for e in fails)}")
