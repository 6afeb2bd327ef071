"""How predictable is the first planned latent at all? A plain regressor, not PaD: an MLP from the
encoded past window, the goal's cube part and lambda to f(s_{t+s}), trained on the frozen encoder of
a checkpoint, scored on the validation split beside copying the current latent and beside the PaD plan
(data/logs/first_step.py). Usage: .venv/bin/python data/logs/first_step_regressor.py RUN [STEPS]"""
import sys

import torch
import torch.nn.functional as F

from pad_mini import data as data_mod
from pad_mini.checkpoint import load_models
from pad_mini.layout import CUBE_DIMS
from pad_mini.relabel import WindowSampler
from pad_mini.train import encode_windows

torch.set_num_threads(1)
run, steps = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 3000
kind = run.split("-")[0]
cfg, model, idm, norm, _ = load_models(f"data/checkpoints/pad_cpu_cube-single-{run}.pt", "cpu")
tr, va = (data_mod.load(f"data/datasets/cube-single-{kind}-v0{s}.npz") for s in ("", "-val"))
mk = lambda d: WindowSampler(d["observations"], d["actions"], data_mod.episode_bounds(d), cfg.model)
s_tr, s_va = mk(tr), mk(va)
P, D = cfg.model.max_past, cfg.model.latent_dim


def batch(sampler, n, gen):
    w = sampler.sample(n, gen)
    with torch.no_grad():
        z_past, z_clean, goal, lam = encode_windows(model, norm, w, "cpu")      # (B, P, D), (B, H, D)
    x = torch.cat([z_past.flatten(1), goal[:, CUBE_DIMS], lam[:, None]], 1)   # (B, P*D + 9 + 1)
    return x, z_clean[:, 0], z_past[:, -1], w.actions[:, 0]


torch.manual_seed(0)
net = torch.nn.Sequential(torch.nn.Linear(P * D + 10, 256), torch.nn.GELU(), torch.nn.Linear(256, 256),
                          torch.nn.GELU(), torch.nn.Linear(256, D))
opt = torch.optim.Adam(net.parameters(), lr=1e-3)
gen = torch.Generator().manual_seed(1)
for _ in range(steps):
    x, y, cur, _ = batch(s_tr, 256, gen)
    loss = F.mse_loss(cur + net(x), y)                                        # predict the change
    opt.zero_grad(); loss.backward(); opt.step()
x, y, cur, a = batch(s_va, 2048, torch.Generator().manual_seed(0))
with torch.no_grad():
    y_hat = cur + net(x)
    a_hat = idm(cur, y_hat).clamp(-1, 1)                                      # g on the regressed latent
err = F.mse_loss(y_hat, y).item()
print(f"{run}: first latent, validation MSE: regressor {err:.3f}, copying {F.mse_loss(cur, y).item():.3f} "
      f"({steps} steps of batch 256); the checkpoint's g on it, first-action MSE x/y/z/yaw/gripper "
      f"{[round(v, 3) for v in ((a_hat - a) ** 2).mean((0, 1)).tolist()]}")
