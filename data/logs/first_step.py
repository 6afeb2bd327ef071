"""Where the noisy plans fail offline: the first planned transition (the only one executed, N=1).

On 2,048 validation windows of the run's own split (RUN@play or RUN@noisy for another), per checkpoint: the plan from pure noise (Alg. 2,
T refinement steps, the window's own goal and lambda) against the true future, position by position
(MSE in latent units, beside copying the current latent), and the s actions g decodes after s_t
from the plan's latent g.gap ahead, per action dimension (x, y, z, yaw, gripper), against those from
the true latents and against always answering 0 (the recorded actions' second moment).
Usage: .venv/bin/python data/logs/first_step.py RUN... -> data/results/first_step.json (merged)
   e.g. noisy-40k-lowlr2 noisy-8k play-40k-idmref  (the play split: data/logs/gen_val_only.py);
   a RUN ending in .pt is a checkpoint path (a snapshot)
"""
import json
import sys
from pathlib import Path

import torch

from pad_mini.curve import plans_from_noise

torch.set_num_threads(1)
OUT = Path("data/results/first_step.json")
out = json.loads(OUT.read_text()) if OUT.exists() else {}
r3 = lambda t: [round(float(v), 3) for v in t]
for key in sys.argv[1:]:
    run, _, split = key.partition("@")
    path = Path(run) if run.endswith(".pt") else Path(f"data/checkpoints/pad_cpu_cube-single-{run}.pt")
    kind = split or path.stem.removeprefix("pad_cpu_cube-single-").split("-")[0]
    p = plans_from_noise(path, f"data/datasets/cube-single-{kind}-v0-val.npz", n=2048, seed=0)
    z_past, z_clean, zT, k = p.z_past, p.z_clean, p.z_plan, p.idm.gap
    a = p.windows.actions[:, 0]                                                          # (B, s, A) after s_t
    with torch.no_grad():
        a_plan, a_clean = p.idm(z_past[:, -1], zT[:, k - 1]), p.idm(z_past[:, -1], z_clean[:, k - 1])
    per_dim = lambda x: r3(((x.clamp(-1, 1) - a) ** 2).mean((0, 1)))                      # (A,)
    pos = lambda z: ((z - z_clean) ** 2).mean((0, 2))                                    # (H,)
    plan_pos, copy_pos = pos(zT), pos(z_past[:, -1:].expand_as(z_clean))
    out[key] = dict(idm_gap=k, positions=[1, 6, 12, 24], plan_error=r3(plan_pos[[0, 5, 11, 23]]),
                    copy_error=r3(copy_pos[[0, 5, 11, 23]]), action_mse_plan=per_dim(a_plan),
                    action_mse_clean=per_dim(a_clean), action_mse_zero=per_dim(torch.zeros_like(a)))
    print(key, json.dumps(out[key]), flush=True)
OUT.write_text(json.dumps(out, indent=1))
