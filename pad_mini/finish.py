"""A snapshot finished as a run stopped there would be: g's final steps on its frozen encoder.

A run's snapshots plan with the g trained beside the moving encoder; a run that ends there first
trains g alone on the final encoder (``TrainConfig.idm_final_steps``, ``Trainer.idm_finetune_step``).
``finish`` does that to a snapshot, so a curve read with ``python -m pad_mini.curve --finish-g N``
shows what a run stopped at each snapshot would ship. Two things differ from a run stopped there:
g's optimizer starts afresh (a snapshot keeps no optimizer state) and its windows are drawn from a
seed derived from the training seed and the step.
"""
from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import torch

from .checkpoint import config_of, load_raw, save_atomic
from .normalize import Normalizer
from .seeding import derive_seed


def finished_path(snapshot, g_steps: int) -> Path:
    """``NAME.snapshots/g{N}/step{S}.pt``: a folder of its own, so it is never read as a snapshot."""
    snapshot = Path(snapshot)
    return snapshot.parent / f"g{g_steps}" / snapshot.name


def finish(snapshot, g_steps: int, dataset=None, progress: bool = True) -> Path:
    """Train g ``g_steps`` steps on ``snapshot``'s frozen encoder (its planning weights; the run's
    ``idm_latents``) and write the result to ``finished_path``; an existing one is kept. Its
    ``wall_time_s`` is the snapshot's plus g's time here; ``idm_step`` is ``g_steps``.
    ``dataset``: the split the run trained on (default: the path the snapshot names)."""
    from tqdm.auto import tqdm

    from .train import Trainer

    if g_steps < 1:
        raise ValueError(f"g_steps must be at least 1, got {g_steps}")
    out = finished_path(snapshot, g_steps)
    if out.exists():
        return out
    ck = load_raw(snapshot)
    if ck.get("idm_step", 0):
        raise ValueError(f"{snapshot} has had g's final steps already: finish a snapshot of a run")
    cfg = config_of(ck)
    cfg = replace(cfg, train=replace(cfg.train, ema_decay=0.0, idm_final_steps=g_steps))
    tr = Trainer(cfg, dataset or ck["dataset"], out, seed=ck["seed"])
    if tr.dataset_fingerprint != ck["dataset_fingerprint"]:
        raise ValueError(f"{snapshot} trained on a split with fingerprint {ck['dataset_fingerprint']}, "
                         f"{tr.dataset_path} has {tr.dataset_fingerprint}: give the split it trained on")
    tr.model.load_state_dict(ck["model"])
    tr.idm.load_state_dict(ck["idm"])
    tr.norm = Normalizer.from_state_dict(ck["normalizer"]).to(tr.device)
    tr.gen.manual_seed(derive_seed(ck["seed"], ck["step"]))
    tr.step, tr.wall = ck["step"], ck["wall_time_s"]
    t0 = time.time()
    for _ in tqdm(range(g_steps), desc=f"g on {Path(snapshot).name}", disable=not progress):
        loss = tr.idm_finetune_step()
    if not torch.isfinite(loss):
        raise FloatingPointError(f"g's loss is not finite after {g_steps} steps on {snapshot}")
    tr.wall += time.time() - t0
    out.parent.mkdir(parents=True, exist_ok=True)
    save_atomic(dict(tr.weights_only(), weights=f"{ck.get('weights', 'raw')}+g"), out)
    return out
