"""Self-describing checkpoints: written atomically, loaded on whatever device is present."""
from __future__ import annotations

import argparse
import os
import sys
from dataclasses import replace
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


def set_plan_settings(src, dst, **settings) -> dict:
    """Copy checkpoint ``src`` to ``dst`` with some inference settings (``PlanConfig``) changed.

    The weights, normalizer and training history are copied unchanged; only ``config['plan']``
    differs, so ``Agent.from_checkpoint(dst)`` plans with the new settings by default. ``dst`` may be
    ``src`` (replaced atomically). Returns the new plan settings.
    """
    ckpt = load_raw(src)
    cfg = PaDConfig.from_dict(ckpt["config"])
    known = set(cfg.plan.__dataclass_fields__)
    bad = set(settings) - known
    if bad:
        raise ValueError(f"unknown plan settings {sorted(bad)}; choose from {sorted(known)}")
    for k, v in settings.items():
        if k == "lambda_scale":
            continue  # a float, checked by PlanConfig
        if not isinstance(v, int) or isinstance(v, bool) or v < (0 if k in ("act_steps", "warm_start") else 1):
            raise ValueError(f"plan setting {k} must be a positive integer (act_steps, warm_start may be 0), got {v!r}")
    plan = replace(cfg.plan, **settings)
    ckpt["config"] = replace(cfg, plan=plan).to_dict()
    ckpt.setdefault("plan_history", []).append(dict(plan.__dict__))  # what was set, in order
    save_atomic(ckpt, dst)
    return dict(plan.__dict__)


TRAINING_STATE = ("optimizer", "scheduler", "idm_optimizer", "rng")  # what an average has no meaning for


def _shared_training_time(srcs) -> float | None:
    """The training time the sources share (branches of one run: the last training-log row present,
    identical, in every source's ``.log.jsonl``), 0.0 if they share none, None if a log is missing."""
    import json

    rows = []
    for s in srcs:
        log = Path(s).with_suffix(".log.jsonl")
        if not log.exists():
            return None
        logged = [json.loads(line) for line in log.read_text().splitlines() if line.strip()]
        rows.append({(r["step"], r["wall_time_s"], r.get("loss")) for r in logged if r.get("phase") == "pad"})
    common = set.intersection(*rows)
    return max((w for _, w, _ in common), default=0.0)


def average_weights(srcs, dst) -> dict:
    """Write to ``dst`` the uniform average of the weights of ``srcs`` (f, E, p, eta and g): a
    "model soup" (Wortsman et al., 2022) of runs branched from one state; a cpu-preset lever, not
    the paper's. The sources must share model config, normalizer and dataset; the config (plan
    settings included) is the first source's. The result plans but cannot be resumed (its optimizer
    state would be one source's): its ``averaged_from`` names the sources. Its ``wall_time_s`` is
    the training time behind it, the history the sources share (from their logs) counted once.
    Returns ``averaged_from``.
    """
    srcs, dst = [Path(s) for s in srcs], Path(dst)
    if len(srcs) < 2:
        raise ValueError(f"give at least two checkpoints to average, got {len(srcs)}")
    if dst.exists() or dst.resolve() in {s.resolve() for s in srcs}:
        raise FileExistsError(f"{dst} exists: choose a new --out (no checkpoint is ever overwritten by an average)")
    cks = [load_raw(s) for s in srcs]
    first = cks[0]
    for s, ck in zip(srcs[1:], cks[1:]):
        if ck["config"]["model"] != first["config"]["model"]:
            raise ValueError(f"{s} has another model config than {srcs[0]}: only runs of one preset average")
        if ck.get("dataset") != first.get("dataset"):
            raise ValueError(f"{s} was trained on {ck.get('dataset')}, {srcs[0]} on {first.get('dataset')}")
        n_a, n_b = first["normalizer"], ck["normalizer"]
        if n_a.keys() != n_b.keys() or not all(torch.equal(torch.as_tensor(n_a[k]), torch.as_tensor(n_b[k])) for k in n_a):
            raise ValueError(f"{s} has another observation normalizer than {srcs[0]}: train on the same dataset")
    out = {k: v for k, v in first.items() if k not in TRAINING_STATE}
    for part in ("model", "idm"):
        out[part] = {k: (torch.stack([ck[part][k] for ck in cks]).mean(0) if v.is_floating_point() else v)
                     for k, v in first[part].items()}
    out["averaged_from"] = [{"path": str(s), "step": ck["step"], "wall_time_s": ck["wall_time_s"]}
                            for s, ck in zip(srcs, cks)]
    shared = _shared_training_time(srcs)
    # the training time behind the average: the shared history once, plus what each source added to it
    out["wall_time_s"] = (shared or 0.0) + sum(ck["wall_time_s"] - (shared or 0.0) for ck in cks)
    out["shared_wall_time_s"] = shared          # None: no logs to find it, so each source counted whole
    save_atomic(out, dst)
    return out["averaged_from"]


def strip_training_state(src, dst) -> dict:
    """Write to ``dst`` a weights-only copy of ``src`` (no optimizer, scheduler or RNG state): what
    a shipped file needs, about a third of a resumable one's size. The source is kept; ``dst`` must
    be a new file. The copy plans as the source does but cannot be resumed; its ``stripped_from``
    names the source. Returns ``stripped_from``."""
    src, dst = Path(src), Path(dst)
    if dst.exists() or dst.resolve() == src.resolve():
        raise FileExistsError(f"{dst} exists: choose a new --out (strip never overwrites a checkpoint)")
    ck = load_raw(src)
    out = {k: v for k, v in ck.items() if k not in TRAINING_STATE}
    out["stripped_from"] = {"path": str(src), "step": ck["step"], "idm_step": ck.get("idm_step")}
    save_atomic(out, dst)
    return out["stripped_from"]


def _report(call, done) -> int:
    """Run one CLI command: ``done(result)`` on stdout and 0, or the error on stderr and 2."""
    try:
        result = call()
    except (FileNotFoundError, FileExistsError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(done(result))
    return 0


def main(argv=None) -> int:
    """``python -m pad_mini.checkpoint set-plan SRC --out DST --refine-steps 4``;
    ``python -m pad_mini.checkpoint average A.pt B.pt ... --out SOUP.pt``;
    ``python -m pad_mini.checkpoint strip SRC --out WEIGHTS.pt``."""
    ap = argparse.ArgumentParser(prog="python -m pad_mini.checkpoint",
                                 description="Change a checkpoint's stored inference settings (Alg. 2), "
                                             "average the weights of several runs, or strip a "
                                             "checkpoint to its weights.")
    sub = ap.add_subparsers(dest="cmd", required=True)
    av = sub.add_parser("average", help="write the average of the weights of SRC... to --out")
    av.add_argument("srcs", type=Path, nargs="+")
    av.add_argument("--out", required=True, type=Path, help="a new file")
    st = sub.add_parser("strip", help="write a weights-only copy of SRC (no optimizer state) to --out")
    st.add_argument("src", type=Path)
    st.add_argument("--out", required=True, type=Path, help="a new file")
    sp = sub.add_parser("set-plan", help="copy SRC to --out with new plan settings")
    sp.add_argument("src", type=Path)
    sp.add_argument("--out", required=True, type=Path, help="may equal SRC (replaced atomically)")
    for flag in ("num-candidates", "top-k", "refine-steps", "replan-every", "act-steps", "warm-start"):
        sp.add_argument(f"--{flag}", type=int, default=None)
    sp.add_argument("--lambda-scale", type=float, default=None, help="selection logits = -scale * lambda (paper: 1)")
    args = ap.parse_args(argv)
    if args.cmd == "average":
        return _report(lambda: average_weights(args.srcs, args.out),
                       lambda _: f"wrote {args.out}: the average of {len(args.srcs)} checkpoints' weights")
    if args.cmd == "strip":
        return _report(lambda: strip_training_state(args.src, args.out),
                       lambda _: f"wrote {args.out}: the weights of {args.src}, without its optimizer state")
    settings = {k: v for k, v in vars(args).items() if k not in ("cmd", "src", "out") and v is not None}
    if not settings:
        ap.error("give at least one setting, e.g. --refine-steps 4")
    return _report(lambda: set_plan_settings(args.src, args.out, **settings),
                   lambda plan: f"wrote {args.out} with plan settings {plan}")


if __name__ == "__main__":
    sys.exit(main())
