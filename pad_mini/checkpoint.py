"""Self-describing checkpoints: written atomically, loaded on whatever device is present.

A checkpoint is one dict: ``format``, ``config`` (``PaDConfig.to_dict()``), the weights of f, E, p
(``model``) and g (``idm``), the ``normalizer``, ``step``, ``wall_time_s``, ``dataset`` and its
``dataset_fingerprint``; a resumable one also holds the optimizers' and the sampler's state.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import torch

from .config import PaDConfig
from .model import PaD, InverseDynamics
from .normalize import Normalizer

FORMAT = "pad_mini/3"
READABLE = ("pad_mini/1", "pad_mini/2", FORMAT)   # 1-2: written before the schedule became phases only


def default_device(device=None) -> torch.device:
    """``device`` if given, else CUDA when present, else CPU. A CUDA device torch cannot see is refused."""
    if device is not None:
        try:
            dev = torch.device(device)
        except RuntimeError:
            raise ValueError(f"device {device!r} is not a torch device: pass 'cpu' or 'cuda'") from None
        if dev.type == "cuda" and (not torch.cuda.is_available() or (dev.index or 0) >= torch.cuda.device_count()):
            raise ValueError(f"device {device!r} was asked for, but torch sees {torch.cuda.device_count()} CUDA "
                             "GPU(s) here: pass device='cpu' (or leave it out to use a GPU when there is one)")
        return dev
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def save_atomic(obj: dict, path) -> None:
    """``torch.save`` to ``path.tmp`` then rename: a crash never leaves a half-written checkpoint."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def load_raw(path, map_location="cpu", formats=READABLE) -> dict:
    """Read and check a checkpoint file; raise a clear error for a missing, truncated or foreign file."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"checkpoint {path} not found; train one with "
                                f"`python -m pad_mini.train --dataset ... --preset cpu-play --out {path}`")
    try:
        ckpt = torch.load(path, map_location=map_location, weights_only=False)
    except Exception as e:  # truncated zip, pickle of something else, ...
        raise ValueError(f"{path} is not a readable pad_mini checkpoint (truncated or another format?): "
                         f"{type(e).__name__}: {e}") from None
    found = ckpt.get("format") if isinstance(ckpt, dict) else type(ckpt).__name__
    if found not in formats:
        raise ValueError(f"{path} is not a pad_mini checkpoint this version reads (expected format "
                         f"{' or '.join(formats)}, found {found!r})")
    return ckpt


def config_of(ckpt: dict) -> PaDConfig:
    """The run's config; a setting this version no longer has fails here, naming it."""
    return PaDConfig.from_dict(ckpt["config"], written_by=f"format {ckpt['format']}")


def load_models(path, device=None):
    """``(cfg, model, idm, normalizer, ckpt)`` from a checkpoint, in eval mode on ``device``."""
    dev = default_device(device)
    ckpt = load_raw(path, map_location=dev)
    try:
        cfg = config_of(ckpt)
    except (ValueError, TypeError) as e:
        raise ValueError(f"{path}: {e}") from None
    model, idm = PaD(cfg).to(dev), InverseDynamics(cfg.model).to(dev)
    try:
        model.load_state_dict(ckpt["model"])
        idm.load_state_dict(ckpt["idm"])
    except RuntimeError as e:
        raise ValueError(f"{path}: weights do not match its config {cfg.name!r}: {e}") from None
    return cfg, model.eval(), idm.eval(), Normalizer.from_state_dict(ckpt["normalizer"]), ckpt


# -- fingerprints: what a result records of the checkpoint it read ----------------------------
WEIGHT_KEYS = ("model", "idm", "normalizer", "policy", "nets")   # what plans or acts: PaD, GCBC, GCIQL


def weights_sha256(ckpt: dict) -> str:
    """16 hex digits of a SHA-256 over the weights a checkpoint plans or acts with, not its config,
    step or optimizer state: a shipped file and the run it was written from share it."""
    h = hashlib.sha256()

    def feed(name: str, v) -> None:
        if isinstance(v, dict):
            for k in sorted(v):
                feed(f"{name}.{k}", v[k])
            return
        h.update(name.encode())
        if isinstance(v, torch.Tensor):
            v = v.detach().cpu().contiguous()
            h.update(f"{v.dtype}{tuple(v.shape)}".encode() + v.reshape(-1).view(torch.uint8).numpy().tobytes())
        else:
            h.update(json.dumps(v).encode())

    for key in WEIGHT_KEYS:
        if key in ckpt:
            feed(key, ckpt[key])
    return h.hexdigest()[:16]


def file_sha256(path) -> str:
    """16 hex digits of a SHA-256 over a file's bytes (what a result's ``checkpoint_sha256`` holds)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
