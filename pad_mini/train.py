"""Training as inference (Alg. 1) and the inverse dynamics model (Sec. 4.5): ``Trainer`` runs the
losses of ``pad_mini.loss`` over the recipe's phases, with resume, snapshots and Ctrl-C; ``train``
is the entry point for notebooks and tests, ``python -m pad_mini.train`` the command line
(``pad_mini.train_cli``). The log (one JSON object per line) goes to ``NAME.log.jsonl`` beside the
checkpoint; under ``torchrun`` rank 0 writes both (``pad_mini.distributed``).
"""
from __future__ import annotations

import json
import math
import signal
import threading
import time
import warnings
from pathlib import Path

import torch

from . import data as data_mod
from . import distributed as dist_mod
from .checkpoint import FORMAT, config_of, load_raw, save_atomic
from .config import PaDConfig
from .loss import encode_windows, idm_loss, idm_refined_loss, loss_stats, pad_loss
from .model import PaD, InverseDynamics
from .normalize import Normalizer
from .relabel import WindowSampler
from .optim import ema_of, ema_update, make_optimizers, precision_context, resolve_precision
from .runfiles import RunLock, run_files, snapshot_dir
from .seeding import derive_seed, rng_bytes, rng_state


class Interrupted(Exception):
    """Training stopped by SIGINT or SIGTERM at a step boundary, after writing its checkpoint."""


class Trainer:
    """Holds everything a run needs; ``run()`` trains to ``cfg.train.steps`` with checkpoints.

    ``snapshot_every`` (updates, 0: none): keep the planning weights at every multiple in
    ``NAME.snapshots/step{N}.pt`` (and the un-averaged ones in ``step{N}-raw.pt`` when the run
    keeps an EMA), for success against training time (``pad_mini.curve``). ``world``: this
    process's place in a data-parallel run (``pad_mini.distributed``; one process by default).

    Everything an update touches lives on ``device``: the dataset's arrays, the generator of the
    windows and the noise, the normaliser. The host reads a value from the device on logging steps
    and before checkpoints only (the losses, and whether every loss since the last read was finite)."""

    def __init__(self, cfg: PaDConfig, dataset_path, out, seed: int = 0, device=None, snapshot_every: int = 0,
                 world: dist_mod.World = dist_mod.World()):
        self.cfg, self.out, self.world = cfg, Path(out), world
        self.device = dist_mod.device_for(world, device)
        tc = cfg.train
        if tc.batch_size % world.size:
            raise ValueError(f"batch size {tc.batch_size} does not split over {world.size} processes: "
                             f"give --batch-size a multiple of {world.size}")
        self.batch = tc.batch_size // world.size                       # this rank's share of the batch
        self.precision = resolve_precision(tc.precision, self.device)  # what this run's updates ran in
        self.autocast = precision_context(self.precision, self.device)
        self.snapshot_every = snapshot_every
        self.dataset_path = str(dataset_path)
        ds = data_mod.load(dataset_path)
        obs = ds["observations"]
        if obs.shape[1] != cfg.model.obs_dim:
            raise ValueError(f"{dataset_path}: observations have {obs.shape[1]} dims, preset {cfg.name!r} "
                             f"expects {cfg.model.obs_dim} (cube-single)")
        self.dataset_fingerprint = data_mod.fingerprint(ds)   # the split a run trained on
        self.norm = Normalizer.fit(obs, tc.obs_std_floor).to(self.device)
        self.sampler = WindowSampler(obs, ds["actions"], data_mod.episode_bounds(ds), cfg.model, self.device)
        torch.manual_seed(seed)                     # the same initial weights on every rank
        self.model = PaD(cfg).to(self.device)
        self.idm = InverseDynamics(cfg.model).to(self.device)
        self.opt, self.idm_opt = make_optimizers(self.model, self.idm, cfg)
        # the averaged copies plan; None once g's final steps began
        self.ema = (ema_of(self.model), ema_of(self.idm)) if tc.ema_decay > 0 else None
        self.gen = torch.Generator(device=self.device).manual_seed(dist_mod.rank_seed(seed, world))
        self.seed, self.step, self.idm_step, self.wall = seed, 0, 0, 0.0
        self.log_path = self.out.with_suffix(".log.jsonl")
        self.first_bad = torch.full((), NEVER, dtype=torch.long, device=self.device)   # first non-finite loss

    # -- checkpoints ---------------------------------------------------------------------
    def planning_weights(self) -> dict:
        """What plans: the EMA copies while the run keeps them, else the trained weights."""
        model, idm = (e.module for e in self.ema) if self.ema else (self.model, self.idm)
        return {"model": model.state_dict(), "idm": idm.state_dict()}

    def weights_only(self) -> dict:
        """An evaluable checkpoint without what only resuming needs (a snapshot, a shipped file)."""
        return {"format": FORMAT, "config": self.cfg.to_dict(), **self.planning_weights(),
                "normalizer": self.norm.state_dict(), "step": self.step, "idm_step": self.idm_step,
                "seed": self.seed, "wall_time_s": self.wall, "dataset": self.dataset_path,
                "dataset_fingerprint": self.dataset_fingerprint, "num_parameters": self.model.num_parameters(),
                "precision": self.precision}

    def state(self) -> dict:
        """``model`` and ``idm`` hold the planning weights (what ``load_models`` reads); with an EMA,
        ``raw`` holds the trained ones the optimizer steps. ``rng``: every rank's generator state
        (bytes, in rank order) on ``rng_device``'s type, for ``world_size`` processes. A collective:
        every rank calls it."""
        st = dict(self.weights_only(), optimizer=self.opt.state_dict(), idm_optimizer=self.idm_opt.state_dict(),
                  rng=dist_mod.gather(rng_bytes(self.gen), self.world), rng_device=self.device.type,
                  world_size=self.world.size)
        if self.ema:
            st.update(raw={"model": self.model.state_dict(), "idm": self.idm.state_dict()},
                      ema_updates=int(self.ema[0].n_averaged))
        return st

    def check_finite(self) -> None:
        """Raise if a loss since the start was not finite, naming its step; the weights it produced
        are never written, so the last checkpoint stays good. Reads the device (a sync)."""
        first = int(dist_mod.min_over_ranks(self.first_bad, self.world))
        if first != NEVER:
            where = (f"the last good checkpoint is {self.out} (step < {first})" if self.out.exists()
                     else "before the first checkpoint")
            raise FloatingPointError(f"non-finite loss at step {first} (a non-finite grad_z E in refinement, "
                                     f"or the loss itself: lower eta or the learning rate); {where}")

    def save(self) -> None:
        self.check_finite()
        st = self.state()
        if self.world.main:
            save_atomic(st, self.out)

    def snapshot(self) -> None:
        """Keep this step's planning weights (and, with an EMA, the trained ones) for the curve."""
        self.check_finite()
        if not self.world.main:
            return
        folder = snapshot_dir(self.out)
        save_atomic(dict(self.weights_only(), weights="ema" if self.ema else "raw"), folder / f"step{self.step:07d}.pt")
        if self.ema:
            save_atomic(dict(self.weights_only(), model=self.model.state_dict(), idm=self.idm.state_dict(),
                             weights="raw"), folder / f"step{self.step:07d}-raw.pt")

    def load(self, path) -> None:
        """Resume the run stored in ``path``: same model and training settings, same seed, same split,
        as many processes. The plan setting is this run's config's: it does not change training.
        Weights load onto this run's device whichever device wrote them; the generator continues
        where it stopped when the device type is the same (a stream drawn on a CPU cannot continue on
        a GPU: it restarts from a seed derived from the step, with a warning)."""
        ck = load_raw(path, map_location=self.device)
        if "optimizer" not in ck:
            raise ValueError(f"{path} holds weights only (no optimizer state): it plans but cannot be "
                             "resumed; train a new run with another --out")
        saved = config_of(ck).to_dict()
        diff = [f"{part}.{k}: {v!r} there, {self.cfg.to_dict()[part][k]!r} here"
                for part in ("model", "train") for k, v in saved[part].items()
                if self.cfg.to_dict()[part][k] != v]
        if diff:
            raise ValueError(f"{path} was trained with other settings ({'; '.join(diff)}): resume it "
                             f"with its preset {saved['name']!r} and options, or write to a new --out")
        if ck["seed"] != self.seed:
            raise ValueError(f"{path} was trained with --seed {ck['seed']}: resume it with that seed")
        if ck.get("dataset_fingerprint", self.dataset_fingerprint) != self.dataset_fingerprint:
            raise ValueError(f"{path} was trained on a split with fingerprint {ck['dataset_fingerprint']}, "
                             f"{self.dataset_path} has {self.dataset_fingerprint}: give the dataset it "
                             "trained on (the same generate command can write another split on another CPU)")
        world = ck.get("world_size", 1)
        if world != self.world.size:
            raise ValueError(f"{path} was trained by {world} process(es), this run has {self.world.size}: resume "
                             f"it with {'torchrun --nproc_per_node=' + str(world) if world > 1 else 'one process'}"
                             " (each draws its own windows)")
        if "raw" in ck and not self.ema:                 # a run with an EMA, before g's final steps
            raise ValueError(f"{path} keeps an EMA of its weights; resume it with its ema_decay")
        try:
            if "raw" in ck:
                self.model.load_state_dict(ck["raw"]["model"])
                self.idm.load_state_dict(ck["raw"]["idm"])
                for e, part in zip(self.ema, ("model", "idm")):
                    e.module.load_state_dict(ck[part])
                    e.n_averaged.fill_(ck["ema_updates"])
            else:                                        # no EMA, or it already replaced the weights
                self.model.load_state_dict(ck["model"])
                self.idm.load_state_dict(ck["idm"])
                self.ema = None
            self.opt.load_state_dict(ck["optimizer"])
            self.idm_opt.load_state_dict(ck["idm_optimizer"])
            states = ck["rng"] if isinstance(ck["rng"], list) else [ck["rng"]]   # a tensor: files before
            if ck.get("rng_device", "cpu") == self.device.type:
                self.gen.set_state(rng_state(states[self.world.rank]))
            else:
                warnings.warn(f"{path}'s random stream was drawn on {ck['rng_device']}, this run draws on "
                              f"{self.device.type}: it continues from a seed derived from step {ck['step']}, "
                              "so it differs from a run that never moved", stacklevel=2)
                self.gen.manual_seed(derive_seed(dist_mod.rank_seed(self.seed, self.world), ck["step"]))
        except (RuntimeError, TypeError, KeyError, IndexError) as e:
            raise ValueError(f"{path} cannot be resumed by this run: {type(e).__name__}: "
                             f"{str(e).splitlines()[0] if str(e) else e!r}") from None
        if ck.get("precision", self.precision) != self.precision:
            warnings.warn(f"{path} trained in {ck['precision']} so far; this machine continues it in "
                          f"{self.precision} (precision 'auto')", stacklevel=2)
        self.norm = Normalizer.from_state_dict(ck["normalizer"]).to(self.device)
        self.step, self.idm_step, self.wall = ck["step"], ck["idm_step"], ck["wall_time_s"]
        if self.world.main and self.log_path.exists():  # keep only what the checkpoint has seen: no duplicates
            rows = [json.loads(l) for l in self.log_path.read_text().splitlines() if l.strip()]
            seen = [r for r in rows if r["step"] <= (self.step if r["phase"] == "pad" else self.idm_step)]
            self.log_path.write_text("".join(json.dumps(r) + "\n" for r in seen))

    # -- one update ----------------------------------------------------------------------
    def train_step(self, with_stats: bool = False) -> dict:
        """Alg. 1 on one batch of relabeled windows, then one step of g on the same latents.
        Returns the log's values: on a logging step (``with_stats``) floats (the mean over the
        processes of a data-parallel run), else this process's 0-dim tensors on the device, which
        wait for it only if read."""
        tc = self.cfg.train
        phase, _ = tc.phase_at(self.step)                                 # this update's lr, weights, goals
        self.model.train()
        w = self.sampler.sample(self.batch, self.gen, phase.goal_min)
        with self.autocast():
            out = pad_loss(self.model, self.norm, w, self.gen, tc.refine_steps, phase)
        loss = out.loss
        # the first non-finite loss's step, kept on the device (Alg. 1 has no such check: a guard)
        self.first_bad = torch.where(torch.isfinite(loss.detach()) | (self.first_bad < NEVER), self.first_bad,
                                     self.step + 1)
        if with_stats:
            self.check_finite()
            with self.autocast():                                         # its latents are in that precision
                stats = loss_stats(self.model, out)
        else:
            stats = {f"loss_step{t + 1}": l.detach() for t, l in enumerate(out.per_step)}  # read only if logged
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        dist_mod.average_gradients(self.model.parameters(), self.world)  # the global batch's gradient
        max_norm = math.inf if tc.grad_clip is None else tc.grad_clip      # inf: the norm, unclipped
        gnorm = torch.nn.utils.clip_grad_norm_(self.model.parameters(), max_norm)
        lr = tc.lr_at(self.step)
        for group in self.opt.param_groups:
            group["lr"] = lr
        self.opt.step()
        l_idm = idm_loss(self.idm, out.z_past, out.z_clean, w.actions)                  # Sec. 4.5
        self.idm_opt.zero_grad(set_to_none=True)
        l_idm.backward()
        dist_mod.average_gradients(self.idm.parameters(), self.world)
        self.idm_opt.step()
        if self.ema:
            ema_update(self.ema[0], self.model, tc.ema_decay)
            ema_update(self.ema[1], self.idm, tc.ema_decay)
        self.step += 1
        if not with_stats:
            return dict(stats, loss=loss.detach(), idm_loss=l_idm.detach(), grad_norm=gnorm,
                        eta=self.model.eta.detach(), lr=lr)
        stats = dist_mod.mean_over_ranks(dict({k: float(v) for k, v in stats.items()}, loss=loss.item(),
                                              idm_loss=l_idm.item()), self.world, self.device)
        return dict(stats, grad_norm=float(gnorm), eta=self.model.eta.item(), lr=lr)

    def idm_finetune_step(self) -> torch.Tensor:
        """g alone on the final, frozen encoder's latents (and, with ``idm_latents='refined'``, on
        the first transition of plans refined from noise: the sum of both losses). Returns the loss
        on the device."""
        tc = self.cfg.train
        w = self.sampler.sample(self.batch, self.gen)
        self.model.eval()
        with torch.no_grad():
            z_past, z_clean, goal, lam = encode_windows(self.model, self.norm, w, self.device)
        actions = w.actions
        loss = idm_loss(self.idm, z_past, z_clean, actions)
        if tc.idm_latents == "refined":
            loss = loss + idm_refined_loss(self.model, self.idm, z_past, goal, lam, actions, tc.refine_steps, self.gen)
        self.idm_opt.zero_grad(set_to_none=True)
        loss.backward()
        dist_mod.average_gradients(self.idm.parameters(), self.world)
        self.idm_opt.step()
        self.idm_step += 1
        return loss.detach()

    def _log(self, row: dict) -> None:
        if not self.world.main:
            return
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        with self.log_path.open("a") as f:
            f.write(json.dumps(row) + "\n")

    def run(self, stop_at: int | None = None, progress: bool = True, callback=None) -> None:
        """Train to ``cfg.train.steps`` (or ``stop_at``), then fine-tune g; checkpoint as we go.
        ``callback(row)`` sees every log row (a notebook's live plot). SIGINT or SIGTERM stop it at
        the next step boundary with a checkpoint, raising ``Interrupted``. With several processes
        they agree on checkpoints and stops at logging steps (every ``log_every`` updates)."""
        from tqdm.auto import tqdm

        tc = self.cfg.train
        end = tc.steps if stop_at is None else min(tc.steps, stop_at)
        last_ckpt = t0 = time.time()
        stop = []
        progress = progress and self.world.main

        def tick():  # training time so far, excluding checkpoint writes
            nonlocal t0
            self.wall += time.time() - t0
            t0 = time.time()

        def boundary(logged: bool):  # between two updates: a periodic checkpoint, or the one an interrupt asked for
            nonlocal last_ckpt, t0
            if self.world.size > 1 and not logged:      # processes agree where they read the device anyway
                return
            stopping, due = dist_mod.any_rank([bool(stop), time.time() - last_ckpt > 60 * tc.checkpoint_minutes],
                                              self.world, self.device)
            if stopping or due:
                tick()
                self.save()
                last_ckpt = t0 = time.time()
            if stopping:
                raise Interrupted(f"stopped by {stop[0] if stop else 'a signal'} at step {self.step} "
                                  f"(g: {self.idm_step}); {self.out} is saved: run the same command with "
                                  "--resume to continue")

        handlers = {}
        if threading.current_thread() is threading.main_thread():   # signal.signal works there only
            for sig in (signal.SIGINT, signal.SIGTERM):
                handlers[sig] = signal.signal(sig, lambda n, f: stop.append(signal.Signals(n).name))
        try:
            bar = tqdm(total=end, initial=self.step, desc=f"train {self.cfg.name}", disable=not progress)
            while self.step < end:
                log_now = (self.step + 1) % tc.log_every == 0 or self.step + 1 == end
                stats = self.train_step(with_stats=log_now)
                bar.update(1)
                if log_now:
                    tick()
                    row = {"phase": "pad", "step": self.step, "wall_time_s": round(self.wall, 2), **stats}
                    self._log(row)
                    bar.set_postfix(loss=f"{stats['loss']:.4f}", eta=f"{stats['eta']:.2f}")
                    if callback is not None and self.world.main:
                        callback(row)
                if self.snapshot_every and self.step % self.snapshot_every == 0:
                    tick()
                    self.snapshot()
                    t0 = time.time()
                boundary(log_now)
            bar.close()
            if self.step >= tc.steps:
                if self.ema:  # g's final steps decode the averaged encoder's latents: it now plans alone
                    self.model.load_state_dict(self.ema[0].module.state_dict())
                    self.idm.load_state_dict(self.ema[1].module.state_dict())
                    self.ema = None
                for _ in tqdm(range(self.idm_step, tc.idm_final_steps), desc="inverse dynamics", disable=not progress):
                    loss = self.idm_finetune_step()
                    log_now = self.idm_step % tc.log_every == 0 or self.idm_step == tc.idm_final_steps
                    if log_now:
                        mean = dist_mod.mean_over_ranks({"idm_loss": loss.item()}, self.world, self.device)
                        self._log({"phase": "idm", "step": self.idm_step, **mean})
                    boundary(log_now)
            tick()
            self.save()
        finally:
            for sig, h in handlers.items():
                signal.signal(sig, h)


NEVER = 2 ** 62   # Trainer.first_bad while every loss was finite


def train(cfg: PaDConfig, dataset, out, seed: int = 0, resume: bool = False, device=None,
          stop_at: int | None = None, progress: bool = True, callback=None, threads: int | None = 1,
          overwrite: bool = False, snapshot_every: int = 0, world: dist_mod.World = dist_mod.World()) -> Trainer:
    """Python entry point (notebooks, tests): build a Trainer, optionally resume ``out``, run.

    A fresh run refuses an ``out`` whose checkpoint, log or snapshots exist, unless ``overwrite``
    (which deletes them first); ``resume`` continues the checkpoint. ``threads``: torch's intra-op
    threads for this process (None leaves torch's default). Measured in
    ``tests/benchmarks/train_throughput.py``: two threads train 1.73x faster than one on an idle
    2-core machine (faster than two gloo processes), but wait on each other when a core is busy.
    ``world``: this process's place in a data-parallel run, whose process group is set up
    (``pad_mini.distributed.init``); rank 0 holds the lock and checks the files for every rank."""
    import shutil

    if threads is not None:
        torch.set_num_threads(threads)
    out = Path(out)
    lock = RunLock(out)

    def take_lock_and_check():
        lock.__enter__()
        try:
            found = run_files(out)
            if resume and not out.exists():
                raise FileNotFoundError(f"{out} does not exist: there is nothing to resume (drop --resume)")
            if not resume and found:
                if not overwrite:
                    raise FileExistsError(f"{', '.join(map(str, found))} exist(s): pass --resume to continue "
                                          "that run, --overwrite to replace it, or choose a new --out")
                for p in found:
                    shutil.rmtree(p) if p.is_dir() else p.unlink()
        except BaseException:
            lock.__exit__()
            raise

    dist_mod.on_main(take_lock_and_check, world)
    try:
        tr = Trainer(cfg, dataset, out, seed, device, snapshot_every, world)
        if resume:
            tr.load(out)
        tr.run(stop_at=stop_at, progress=progress, callback=callback)
    finally:
        if world.main:
            lock.__exit__()
    return tr


if __name__ == "__main__":   # python -m pad_mini.train runs the command line, which imports this module
    import runpy

    runpy.run_module("pad_mini.train_cli", run_name="__main__", alter_sys=True)
