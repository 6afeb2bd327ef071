"""The training loop GCBC and GCIQL share: log, checkpoints, resume, snapshots, a clean stop on a signal.

A run writes, beside its checkpoint ``NAME.pt``:

- ``NAME.log.jsonl``: one JSON row every ``log_every`` updates (``step``, ``wall_time_s``, the losses);
- ``NAME.pt`` itself every ``checkpoint_minutes`` and at the end, atomically, with everything a
  resume needs (weights, target nets, optimizer, the sampler's generator, step, training wall time);
- with ``snapshot_every = N``: ``NAME.snapshots/step{N:07d}.pt`` every N updates, weights only, in
  the checkpoint's own format (``pad_mini.evaluate.evaluate`` reads it), for success against time.

``wall_time_s`` is training time alone: checkpoint and snapshot writes are not counted. SIGINT or
SIGTERM during ``run`` stops at the next update boundary with a checkpoint; ``interrupted`` then
holds the signal number.
"""
from __future__ import annotations

import json
import signal
import threading
import time
from dataclasses import asdict
from pathlib import Path

from . import data as data_mod
from .checkpoint import load_raw, save_atomic
from .gcdataset import check_finite
from .runfiles import snapshot_dir

RESUMABLE_KEYS = ("optimizer", "rng")   # what a weights-only file (a snapshot) lacks
FREE_ON_RESUME = ("steps", "log_every", "checkpoint_minutes")   # settings a resume may change


def load_dataset(path) -> dict:
    """``pad_mini.data.load`` (OGBench's compact layout) with finite observations and actions."""
    ds = data_mod.load(path)
    for key in ("observations", "actions"):
        check_finite(f"{path}: {key}", ds[key])
    return ds


class BaselineRun:
    """One training run of a baseline. Subclasses set ``FORMAT`` and implement ``update``
    (one gradient update, returning its stats), ``weights`` (what the evaluator loads),
    ``train_state`` / ``load_train_state`` (what only resuming needs) and ``num_parameters``."""

    FORMAT = ""
    NAME = ""

    def __init__(self, cfg, dataset_path, out, seed: int, snapshot_every: int = 0):
        self.cfg, self.out, self.seed = cfg, Path(out), seed
        self.dataset_path = str(dataset_path)
        self.ds = load_dataset(dataset_path)
        self.dataset_fingerprint = data_mod.fingerprint(self.ds)
        self.snapshot_every = snapshot_every
        self.step, self.wall, self.interrupted = 0, 0.0, None
        self.log_path = self.out.with_suffix(".log.jsonl")

    # -- what subclasses provide ---------------------------------------------------------
    def update(self) -> dict:
        raise NotImplementedError

    def weights(self) -> dict:
        raise NotImplementedError

    def train_state(self) -> dict:
        raise NotImplementedError

    def load_train_state(self, ck: dict) -> None:
        raise NotImplementedError

    def num_parameters(self) -> int:
        raise NotImplementedError

    # -- checkpoints ---------------------------------------------------------------------
    def weights_only(self) -> dict:
        """An evaluable checkpoint: a snapshot, or a file to ship."""
        return {"format": self.FORMAT, "config": asdict(self.cfg), **self.weights(), "step": self.step,
                "wall_time_s": self.wall, "seed": self.seed, "dataset": self.dataset_path,
                "dataset_fingerprint": self.dataset_fingerprint, "num_parameters": self.num_parameters()}

    def state(self) -> dict:
        return {**self.weights_only(), **self.train_state()}

    def save(self) -> None:
        save_atomic(self.state(), self.out)

    def snapshot(self) -> None:
        save_atomic(dict(self.weights_only(), weights="raw"), snapshot_dir(self.out) / f"step{self.step:07d}.pt")

    def load(self, path) -> None:
        """Resume the run stored in ``path``: same settings (but ``FREE_ON_RESUME``), seed and split."""
        ck = load_raw(path, formats=(self.FORMAT,))
        if any(k not in ck for k in RESUMABLE_KEYS):
            raise ValueError(f"{path} holds weights only (a snapshot?): it cannot be resumed")
        mine = asdict(self.cfg)
        diff = [f"{k}: {v!r} there, {mine[k]!r} here" for k, v in ck["config"].items()
                if k not in FREE_ON_RESUME and _plain(mine.get(k)) != _plain(v)]
        if diff:
            raise ValueError(f"{path} was trained with other settings ({'; '.join(diff)}): resume it with "
                             "its options, or write to a new --out")
        if ck["seed"] != self.seed:
            raise ValueError(f"{path} was trained with --seed {ck['seed']}: resume it with that seed")
        if ck["dataset_fingerprint"] != self.dataset_fingerprint:
            raise ValueError(f"{path} was trained on a split with fingerprint {ck['dataset_fingerprint']}, "
                             f"{self.dataset_path} has {self.dataset_fingerprint}: give the dataset it trained on")
        self.load_train_state(ck)
        self.step, self.wall = ck["step"], ck["wall_time_s"]
        if self.log_path.exists():   # keep what the checkpoint saw: a resumed log has no duplicates
            rows = [json.loads(l) for l in self.log_path.read_text().splitlines() if l.strip()]
            self.log_path.write_text("".join(json.dumps(r) + "\n" for r in rows if r["step"] <= self.step))

    def _log(self, row: dict) -> None:
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        with self.log_path.open("a") as f:
            f.write(json.dumps(row) + "\n")

    # -- the loop ------------------------------------------------------------------------
    def run(self, stop_at: int | None = None, progress: bool = True, callback=None, minutes: float | None = None) -> None:
        """Train to ``cfg.steps`` (or ``stop_at``, or until ``minutes`` of training time, with a last
        snapshot there: a baseline given the same wall time as another run); checkpoint as we go and at the end."""
        from tqdm.auto import tqdm

        cfg = self.cfg
        end = cfg.steps if stop_at is None else min(cfg.steps, stop_at)
        caught: list[int] = []
        handlers = {}
        if threading.current_thread() is threading.main_thread():   # signal.signal works there only
            handlers = {s: signal.signal(s, lambda signum, frame: caught.append(signum))
                        for s in (signal.SIGINT, signal.SIGTERM)}
        t0 = last_ckpt = time.time()

        def tick():   # training time so far, excluding checkpoint writes
            nonlocal t0
            self.wall += time.time() - t0
            t0 = time.time()

        try:
            bar = tqdm(total=end, initial=self.step, desc=f"train {self.NAME}", disable=not progress)
            out_of_time = lambda: minutes is not None and self.wall + time.time() - t0 >= 60 * minutes  # noqa: E731
            while self.step < end and not caught and not out_of_time():
                stats = self.update()
                self.step += 1
                bar.update(1)
                if self.step % cfg.log_every == 0 or self.step == end:
                    tick()
                    row = {"step": self.step, "wall_time_s": round(self.wall, 2), **stats}
                    self._log(row)
                    bar.set_postfix({k: f"{v:.3g}" for k, v in list(stats.items())[:3]})
                    if callback is not None:
                        callback(row)
                if self.snapshot_every and self.step % self.snapshot_every == 0:
                    tick()
                    self.snapshot()
                    t0 = time.time()
                if time.time() - last_ckpt > 60 * cfg.checkpoint_minutes:
                    tick()
                    self.save()
                    last_ckpt = t0 = time.time()
            bar.close()
            tick()
            if self.snapshot_every and self.step < end and not caught and self.step % self.snapshot_every:
                self.snapshot()                                  # the point at the time budget
            self.save()
        finally:
            for s, h in handlers.items():
                signal.signal(s, h)
        self.interrupted = caught[0] if caught else None


def _plain(v):
    """Config values as JSON would hold them (tuples and lists alike)."""
    return list(v) if isinstance(v, (tuple, list)) else v


def fit(run_cls, cfg, dataset, out, seed: int = 0, resume: bool = False, snapshot_every: int = 0,
        stop_at: int | None = None, progress: bool = True, threads: int | None = 1, callback=None,
        minutes: float | None = None):
    """Build a ``run_cls`` run, resume it from ``out`` if asked, train it; return the run.
    ``threads``: torch's intra-op threads (None: torch's default)."""
    import torch

    if threads is not None:
        torch.set_num_threads(threads)
    if not resume and Path(out).exists():
        raise FileExistsError(f"{out} exists: pass --resume to continue it, or choose a new --out")
    if resume and not Path(out).exists():
        raise FileNotFoundError(f"{out} not found: there is nothing to resume (drop --resume to start it)")
    run = run_cls(cfg, dataset, out, seed, snapshot_every)
    if resume:
        run.load(out)
    if minutes is not None and not minutes > 0:
        raise ValueError(f"minutes must be positive, got {minutes}")
    run.run(stop_at=stop_at, progress=progress, callback=callback, minutes=minutes)
    return run
