"""Device work leaves CPU results alone: losses and a plan pinned to the values the code gave before
generators, windows and noise moved to the model's device (recorded on a synthetic dataset, so the
numbers do not depend on the simulator's floating point)."""
import json
from dataclasses import replace

import numpy as np
import pytest
import torch

from pad_mini.agent import load_batch_agent
from pad_mini.config import preset
from pad_mini.data import save_npz
from pad_mini.train import train

# Recorded before the device work: tiny preset, seed 0, 6 updates (EMA 0.9), 2 steps of g on
# encoded and refined latents, on ``synthetic_dataset``; then one plan with seed 0.
PINNED_LOSS = [0.9337048530578613, 0.9085204601287842, 0.9180041551589966, 0.9137518405914307,
               0.8880004286766052, 0.8824666142463684]
PINNED_IDM = [0.24874258041381836, 0.2552025318145752, 0.24600715935230255, 0.2441120594739914,
              0.2548365592956543, 0.2480727732181549, 0.4672584533691406, 0.4946950674057007]
PINNED_PLAN = dict(chosen=[13, 8], lam=[[0.8637239933013916, 0.4470822215080261, 0.29018110036849976],
                                        [0.2525418996810913, 0.1869296431541443, 0.291236937046051]],
                   energy=[[0.6554416418075562, 0.5889853239059448, 0.5764743089675903],
                           [0.4764799177646637, 0.6597445011138916, 0.5302682518959045]],
                   action=[-0.14469487965106964, -0.02329171821475029, -0.12320555001497269,
                           0.06283635646104813, 0.05017201974987984])
REL = 1e-4   # other CPUs' kernels round differently; a changed random draw moves these by far more


def write_synthetic(path, episodes: int = 4, rows: int = 120) -> None:
    """Random-walk states and random actions in OGBench's layout, from numpy's seeded generator."""
    rng = np.random.default_rng(0)
    n = episodes * rows
    obs = np.cumsum(rng.normal(0, 0.05, (n, 28)), axis=0).astype(np.float32)
    act = np.clip(rng.normal(0, 0.5, (n, 5)), -1, 1).astype(np.float32)
    term = np.zeros(n, bool)
    term[rows - 1::rows] = True
    save_npz(path, dict(observations=obs, actions=act, terminals=term,
                        qpos=np.zeros((n, 21), np.float32), qvel=np.zeros((n, 20), np.float32)))


@pytest.fixture(scope="module")
def synthetic_dataset(tmp_path_factory):
    path = tmp_path_factory.mktemp("synthetic") / "cube-single-play-v0.npz"
    write_synthetic(path)
    return path


def pinned_cfg():
    cfg = preset("tiny")
    return replace(cfg, train=replace(cfg.train, steps=6, log_every=1, idm_final_steps=2, ema_decay=0.9,
                                      idm_latents="refined"))


def test_cpu_losses_and_plans_are_unchanged(synthetic_dataset, tmp_path):
    tr = train(pinned_cfg(), synthetic_dataset, tmp_path / "t.pt", seed=0, progress=False)
    rows = [json.loads(l) for l in (tmp_path / "t.log.jsonl").read_text().splitlines()]
    assert [r["loss"] for r in rows if r["phase"] == "pad"] == pytest.approx(PINNED_LOSS, rel=REL)
    assert [r["idm_loss"] for r in rows] == pytest.approx(PINNED_IDM, rel=REL)
    assert tr.step == 6
    pl = load_batch_agent(tmp_path / "t.pt", seed=0).planner
    g = torch.Generator().manual_seed(5)
    past, goal = torch.randn(2, 2, 28, generator=g), torch.randn(2, 28, generator=g)
    p = pl.plan(past, goal)
    assert p.chosen.tolist() == PINNED_PLAN["chosen"]
    assert p.lam[:, :3].tolist() == PINNED_PLAN["lam"]                     # drawn, not computed: exact
    assert p.energy[:, :3].flatten().tolist() == pytest.approx(np.ravel(PINNED_PLAN["energy"]), rel=REL)
    assert p.actions[0, 0].tolist() == pytest.approx(PINNED_PLAN["action"], rel=REL, abs=1e-6)
