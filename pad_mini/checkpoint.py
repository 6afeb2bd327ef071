"""Self-describing checkpoints: written atomically, loaded on whatever device is present."""
from __future__ import annotations

import os
from pathlib import Path

import torch

from .config import PaDConfig
from .model import PaD, InverseDynamics
from .normalize import Normalizer

FORMAT = "pad_mini/1"


def default_device(device=None) -> torch.device:
    """``device`` if given, else CUDA when present, else CPU."""
    if device is not None:
        return torch.device(device)
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def save_atomic(obj: dict, path) -> None:
    """``torch.save`` to ``path.tmp`` then rename: a crash never leaves a half-written checkpoint."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def load_raw(path, map_location="cpu") -> dict:
    """Read and check a checkpoint file; raise a clear error for a missing, truncated or foreign file."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"checkpoint {path} not found; train one with "
                                f"`python -m pad_mini.train --dataset ... --preset cpu --out {path}`")
    try:
        ckpt = torch.load(path, map_location=map_location, weights_only=False)
    except Exception as e:  # truncated zip, pickle of something else, ...
        raise ValueError(f"{path} is not a readable pad_mini checkpoint (truncated or another format?): "
                         f"{type(e).__name__}: {e}") from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise ValueError(f"{path} is not a pad_mini checkpoint (expected format {FORMAT!r}, "
                         f"found {ckpt.get('format') if isinstance(ckpt, dict) else type(ckpt).__name__!r})")
    return ckpt


def load_models(path, device=None):
    """``(cfg, model, idm, normalizer, ckpt)`` from a checkpoint, in eval mode on ``device``."""
    dev = default_device(device)
    ckpt = load_raw(path, map_location=dev)
    cfg = PaDConfig.from_dict(ckpt["config"])
    model, idm = PaD(cfg).to(dev), InverseDynamics(cfg.model).to(dev)
    try:
        model.load_state_dict(ckpt["model"])
        idm.load_state_dict(ckpt["idm"])
    except RuntimeError as e:
        raise ValueError(f"{path}: weights do not match its config {cfg.name!r}: {e}") from None
    return cfg, model.eval(), idm.eval(), Normalizer.from_state_dict(ckpt["normalizer"]), ckpt
