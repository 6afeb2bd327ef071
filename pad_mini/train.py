"""Training as inference (Alg. 1) and the inverse dynamics model (Sec. 4.5).

CLI::

    python -m pad_mini.train --dataset data/datasets/cube-single-play-v0.npz --preset cpu-play \\
        --out data/checkpoints/NAME.pt [--seed 0] [--resume]

The log (one JSON object per line) goes to ``NAME.log.jsonl`` beside the checkpoint.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import torch
import torch.nn.functional as F

from . import data as data_mod
from .checkpoint import FORMAT, config_of, default_device, load_raw, save_atomic
from .config import PaDConfig, Phase, one_phase, preset
from .cores import free_cores
from .curve import snapshot_dir
from .model import PaD, InverseDynamics
from .normalize import Normalizer
from .refine import refine
from .relabel import WindowSampler, Windows, corrupt


def encode_windows(model: PaD, norm: Normalizer, w: Windows, device):
    """Alg. 1 lines 2-3: z_past = f(s_past), z_clean = sg(f(s_future)); goal normalised."""
    z_past = model.encoder(norm(w.past.to(device)))                    # (B, P_max, D)
    with torch.no_grad():
        z_clean = model.encoder(norm(w.future.to(device)))             # (B, H, D), stop-gradient
    return z_past, z_clean, norm(w.goal.to(device)), w.lam.to(device)


def latent_loss(z, z_clean, first_weight: float = 1.0, goal_weight: float = 1.0, goal_pos=None):
    """Smooth-L1 between a trajectory (B, H, D) and z_clean (Alg. 1 line 12), as a weighted mean over
    positions, so w = 1 everywhere is the paper's plain mean. cpu-preset options: ``first_weight``
    weighs the first future latent (the transition executed) w times each other one; ``goal_weight``
    weighs, in each window, the latent of its hindsight goal (0-based position ``goal_pos`` (B,)).
    Where a window's goal is its first latent, that latent weighs ``first_weight * goal_weight``."""
    if first_weight == 1.0 and goal_weight == 1.0:
        return F.smooth_l1_loss(z, z_clean)
    per = F.smooth_l1_loss(z, z_clean, reduction="none").mean(dim=2)   # (B, H)
    weights = torch.ones_like(per)                                      # (B, H)
    weights[:, 0] *= first_weight
    if goal_weight != 1.0:
        weights[torch.arange(per.shape[0]), goal_pos] *= goal_weight    # the goal's latent, per window
    return (weights * per).sum() / weights.sum()


@dataclass
class PadLoss:
    """Alg. 1 on one batch: the loss, its part after each refinement step, and the latents it used."""

    loss: torch.Tensor      # () sum over the T steps (Alg. 1 line 12), with the graph to theta
    per_step: list          # T tensors (): the smooth-L1 of z^1 ... z^T against z_clean
    z0: torch.Tensor        # (B, H, D) the corrupted start (Alg. 1 line 6)
    z_final: torch.Tensor   # (B, H, D) z^T
    z_past: torch.Tensor    # (B, P_max, D) f(s_past), with its graph
    z_clean: torch.Tensor   # (B, H, D) sg(f(s_future))
    goal: torch.Tensor      # (B, S) normalised
    lam: torch.Tensor       # (B,)


def pad_loss(model: PaD, norm: Normalizer, w: Windows, gen: torch.Generator, steps: int,
             phase: Phase | None = None) -> PadLoss:
    """Alg. 1: encode, corrupt, refine T steps (second order), sum of smooth-L1 to z_clean.

    ``phase``: the loss weights in force (``Phase.first_weight``, ``.goal_weight``; None: 1 and 1,
    the paper's plain mean); the goal's latent is the one the sampler drew (``Windows.G``)."""
    device = next(model.parameters()).device
    z_past, z_clean, goal, lam = encode_windows(model, norm, w, device)  # Alg. 1 lines 2-3
    z0, _ = corrupt(z_clean, gen)                                       # Alg. 1 lines 4-6
    ref = refine(model, z0, z_past, goal, lam, steps, create_graph=True)  # Alg. 1 lines 8-14
    fw, gw = (1.0, 1.0) if phase is None else (phase.first_weight, phase.goal_weight)
    goal_pos = (w.G - 1).to(z0.device)                                  # (B,) 0-based position of G
    per_step = [latent_loss(z, z_clean, fw, gw, goal_pos) for z in ref.latents[1:]]  # Alg. 1 line 12
    return PadLoss(torch.stack(per_step).sum(), per_step, z0, ref.latents[-1], z_past, z_clean, goal, lam)


@torch.no_grad()
def loss_stats(model: PaD, out: PadLoss) -> dict:
    """What a log row shows of one ``pad_loss``: each step's loss, the energy gap E(z^T) - E(z_clean)
    (its sign is unconstrained) and the loss of returning z^0 unchanged (no refinement)."""
    stats = {f"loss_step{t + 1}": l.item() for t, l in enumerate(out.per_step)}
    z_past = out.z_past.detach()
    e_ref = model.energy(out.z_final.detach(), z_past, out.goal, out.lam)   # (B,)
    e_clean = model.energy(out.z_clean, z_past, out.goal, out.lam)          # (B,)
    stats["energy_gap"] = (e_ref - e_clean).mean().item()
    stats["loss_identity"] = F.smooth_l1_loss(out.z0, out.z_clean).item()
    return stats


def idm_loss(idm: InverseDynamics, z_past, z_clean, actions):
    """Sec. 4.5: MSE of g(z_t, z_{t+1}) against the s recorded actions, on detached latents."""
    z = torch.cat([z_past[:, -1:], z_clean], dim=1).detach()            # (B, H+1, D): current, future
    return F.mse_loss(idm(z[:, :-1], z[:, 1:]), actions)                # (B, H, s, A)


def idm_refined_loss(model: PaD, idm: InverseDynamics, z_past, goal, lam, actions, steps: int,
                     gen: torch.Generator):
    """g on what it decodes in closed loop: (f(s_t), the first latent of a plan refined from noise).

    The plan is Alg. 2's (z^0 ~ N(0, I), T refinement steps, no second order) with the window's
    hindsight goal and lambda; the target is the s recorded actions after s_t. A cpu-preset option
    (``TrainConfig.idm_latents = 'refined'``); the paper trains g on encoded latents only (Sec. 4.5).
    """
    B, H, D = z_past.shape[0], model.cfg.horizon, model.cfg.latent_dim
    z0 = torch.randn(B, H, D, generator=gen).to(z_past)                          # (B, H, D) Alg. 2, line 2
    z_plan = refine(model, z0, z_past, goal, lam, steps, create_graph=False).latents[-1]  # (B, H, D)
    return F.mse_loss(idm(z_past[:, -1].detach(), z_plan[:, 0].detach()), actions[:, 0])  # (B, s, A)


def make_optimizers(model: PaD, idm: InverseDynamics, cfg: PaDConfig):
    """AdamW on f, E, p and eta (App. B) with ``TrainConfig.weight_decay``; with ``decay_exempt`` (the cpu
    presets, not App. B) eta, biases, norm gains and E's positional table sit in a group without decay.
    The learning rate is set before every update from ``TrainConfig.lr_at`` (cosine per phase). g: Adam."""
    tc = cfg.train
    decay, no_decay = [], []
    for name, p in model.named_parameters():
        exempt = tc.decay_exempt and (p.ndim < 2 or name == "energy.pos")
        (no_decay if exempt else decay).append(p)
    groups = [{"params": decay, "weight_decay": tc.weight_decay}]
    if no_decay:
        groups.append({"params": no_decay, "weight_decay": 0.0})
    opt = torch.optim.AdamW(groups, lr=tc.phases[0].lr)
    return opt, torch.optim.Adam(idm.parameters(), lr=tc.idm_lr)


def ema_of(module: torch.nn.Module, decay: float) -> torch.optim.swa_utils.AveragedModel:
    """An exponential moving average of ``module``'s weights (torch's ``AveragedModel``), warmed up
    so that early copies do not remember the initialisation: after n updates the decay is
    min(decay, (1 + n) / (10 + n))."""
    def lerp(averaged, current, n):
        d = min(decay, (1 + float(n)) / (10 + float(n)))
        torch._foreach_lerp_(averaged, current, 1 - d)               # avg <- d avg + (1 - d) current
    return torch.optim.swa_utils.AveragedModel(module, multi_avg_fn=lerp)


class Interrupted(Exception):
    """Training stopped by SIGINT or SIGTERM at a step boundary, after writing its checkpoint."""


class Trainer:
    """Holds everything a run needs; ``run()`` trains to ``cfg.train.steps`` with checkpoints.

    ``snapshot_every`` (updates, 0: none): keep the planning weights at every multiple in
    ``NAME.snapshots/step{N}.pt`` (and the un-averaged ones in ``step{N}-raw.pt`` when the run
    keeps an EMA), for success against training time (``pad_mini.curve``)."""

    def __init__(self, cfg: PaDConfig, dataset_path, out, seed: int = 0, device=None, snapshot_every: int = 0):
        self.cfg, self.out, self.device = cfg, Path(out), default_device(device)
        self.snapshot_every = snapshot_every
        self.dataset_path = str(dataset_path)
        ds = data_mod.load(dataset_path)
        obs = ds["observations"]
        if obs.shape[1] != cfg.model.obs_dim:
            raise ValueError(f"{dataset_path}: observations have {obs.shape[1]} dims, preset {cfg.name!r} "
                             f"expects {cfg.model.obs_dim} (cube-single)")
        self.dataset_fingerprint = data_mod.fingerprint(ds)   # the split a run trained on
        self.norm = Normalizer.fit(obs, cfg.train.obs_std_floor)
        self.sampler = WindowSampler(obs, ds["actions"], data_mod.episode_bounds(ds), cfg.model)
        torch.manual_seed(seed)
        self.model = PaD(cfg).to(self.device)
        self.idm = InverseDynamics(cfg.model).to(self.device)
        self.opt, self.idm_opt = make_optimizers(self.model, self.idm, cfg)
        d = cfg.train.ema_decay                     # the averaged copies plan; None once g's final steps began
        self.ema = (ema_of(self.model, d), ema_of(self.idm, d)) if d > 0 else None
        self.gen = torch.Generator().manual_seed(seed)
        self.seed, self.step, self.idm_step, self.wall = seed, 0, 0, 0.0
        self.log_path = self.out.with_suffix(".log.jsonl")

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
                "dataset_fingerprint": self.dataset_fingerprint, "num_parameters": self.model.num_parameters()}

    def state(self) -> dict:
        """``model`` and ``idm`` hold the planning weights (what ``load_models`` reads); with an EMA,
        ``raw`` holds the trained ones the optimizer steps."""
        st = dict(self.weights_only(), optimizer=self.opt.state_dict(), idm_optimizer=self.idm_opt.state_dict(),
                  rng=self.gen.get_state())
        if self.ema:
            st.update(raw={"model": self.model.state_dict(), "idm": self.idm.state_dict()},
                      ema_updates=int(self.ema[0].n_averaged))
        return st

    def save(self) -> None:
        save_atomic(self.state(), self.out)

    def snapshot(self) -> None:
        """Keep this step's planning weights (and, with an EMA, the trained ones) for the curve."""
        folder = snapshot_dir(self.out)
        save_atomic(dict(self.weights_only(), weights="ema" if self.ema else "raw"), folder / f"step{self.step:07d}.pt")
        if self.ema:
            save_atomic(dict(self.weights_only(), model=self.model.state_dict(), idm=self.idm.state_dict(),
                             weights="raw"), folder / f"step{self.step:07d}-raw.pt")

    def load(self, path) -> None:
        """Resume the run stored in ``path``: same model and training settings, same seed, same split.
        The plan setting is this run's config's: it does not change training."""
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
        if "raw" in ck:                                  # a run with an EMA, before g's final steps
            if not self.ema:
                raise ValueError(f"{path} keeps an EMA of its weights; resume it with its ema_decay")
            self.model.load_state_dict(ck["raw"]["model"])
            self.idm.load_state_dict(ck["raw"]["idm"])
            for e, part in zip(self.ema, ("model", "idm")):
                e.module.load_state_dict(ck[part])
                e.n_averaged.fill_(ck["ema_updates"])
        else:                                            # no EMA, or it already replaced the weights
            self.model.load_state_dict(ck["model"])
            self.idm.load_state_dict(ck["idm"])
            self.ema = None
        self.opt.load_state_dict(ck["optimizer"])
        self.idm_opt.load_state_dict(ck["idm_optimizer"])
        self.norm = Normalizer.from_state_dict(ck["normalizer"])
        self.gen.set_state(ck["rng"])
        self.step, self.idm_step, self.wall = ck["step"], ck["idm_step"], ck["wall_time_s"]
        if self.log_path.exists():  # keep only what the checkpoint has seen: a resumed log has no duplicates
            rows = [json.loads(l) for l in self.log_path.read_text().splitlines() if l.strip()]
            seen = [r for r in rows if r["step"] <= (self.step if r["phase"] == "pad" else self.idm_step)]
            self.log_path.write_text("".join(json.dumps(r) + "\n" for r in seen))

    # -- one update ----------------------------------------------------------------------
    def train_step(self, with_stats: bool = False) -> dict:
        """Alg. 1 on one batch of relabeled windows, then one step of g on the same latents."""
        tc = self.cfg.train
        phase, _ = tc.phase_at(self.step)                                 # this update's lr, weights, goals
        self.model.train()
        w = self.sampler.sample(tc.batch_size, self.gen, phase.goal_min)
        where = (f"at step {self.step + 1}; the last good checkpoint is {self.out} (step <= {self.step})"
                 if self.out.exists() else f"at step {self.step + 1}, before the first checkpoint")
        try:
            out = pad_loss(self.model, self.norm, w, self.gen, tc.refine_steps, phase)
        except FloatingPointError as e:  # a non-finite inner gradient (refine_step)
            raise FloatingPointError(f"{e} {where}") from None
        loss = out.loss
        if not torch.isfinite(loss):
            raise FloatingPointError(f"non-finite loss {loss.item()} {where}")
        stats = loss_stats(self.model, out) if with_stats else {}
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        max_norm = math.inf if tc.grad_clip is None else tc.grad_clip      # inf: the norm, unclipped
        gnorm = torch.nn.utils.clip_grad_norm_(self.model.parameters(), max_norm)
        lr = tc.lr_at(self.step)
        for group in self.opt.param_groups:
            group["lr"] = lr
        self.opt.step()
        l_idm = idm_loss(self.idm, out.z_past, out.z_clean, w.actions.to(self.device))   # Sec. 4.5
        self.idm_opt.zero_grad(set_to_none=True)
        l_idm.backward()
        self.idm_opt.step()
        if self.ema:
            self.ema[0].update_parameters(self.model)
            self.ema[1].update_parameters(self.idm)
        self.step += 1
        stats.update(loss=loss.item(), idm_loss=l_idm.item(), grad_norm=float(gnorm),
                     eta=self.model.eta.item(), lr=lr)
        return stats

    def idm_finetune_step(self) -> float:
        """g alone on the final, frozen encoder's latents (and, with ``idm_latents='refined'``, on
        the first transition of plans refined from noise: the sum of both losses)."""
        tc = self.cfg.train
        w = self.sampler.sample(tc.batch_size, self.gen)
        self.model.eval()
        with torch.no_grad():
            z_past, z_clean, goal, lam = encode_windows(self.model, self.norm, w, self.device)
        actions = w.actions.to(self.device)
        loss = idm_loss(self.idm, z_past, z_clean, actions)
        if tc.idm_latents == "refined":
            loss = loss + idm_refined_loss(self.model, self.idm, z_past, goal, lam, actions, tc.refine_steps, self.gen)
        self.idm_opt.zero_grad(set_to_none=True)
        loss.backward()
        self.idm_opt.step()
        self.idm_step += 1
        return loss.item()

    def _log(self, row: dict) -> None:
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        with self.log_path.open("a") as f:
            f.write(json.dumps(row) + "\n")

    def run(self, stop_at: int | None = None, progress: bool = True, callback=None) -> None:
        """Train to ``cfg.train.steps`` (or ``stop_at``), then fine-tune g; checkpoint as we go.
        ``callback(row)`` sees every log row (a notebook's live plot). SIGINT or SIGTERM stop it at
        the next step boundary with a checkpoint, raising ``Interrupted``."""
        from tqdm.auto import tqdm

        tc = self.cfg.train
        end = tc.steps if stop_at is None else min(tc.steps, stop_at)
        last_ckpt = t0 = time.time()
        stop = []

        def tick():  # training time so far, excluding checkpoint writes
            nonlocal t0
            self.wall += time.time() - t0
            t0 = time.time()

        def boundary():  # between two updates: a periodic checkpoint, or the one an interrupt asked for
            nonlocal last_ckpt, t0
            if stop or time.time() - last_ckpt > 60 * tc.checkpoint_minutes:
                tick()
                self.save()
                last_ckpt = t0 = time.time()
            if stop:
                raise Interrupted(f"stopped by {stop[0]} at step {self.step} (g: {self.idm_step}); {self.out} "
                                  "is saved: run the same command with --resume to continue")

        handlers = {}
        if threading_main():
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
                    if callback is not None:
                        callback(row)
                if self.snapshot_every and self.step % self.snapshot_every == 0:
                    tick()
                    self.snapshot()
                    t0 = time.time()
                boundary()
            bar.close()
            if self.step >= tc.steps:
                if self.ema:  # g's final steps decode the averaged encoder's latents: it now plans alone
                    self.model.load_state_dict(self.ema[0].module.state_dict())
                    self.idm.load_state_dict(self.ema[1].module.state_dict())
                    self.ema = None
                for _ in tqdm(range(self.idm_step, tc.idm_final_steps), desc="inverse dynamics", disable=not progress):
                    loss = self.idm_finetune_step()
                    if self.idm_step % tc.log_every == 0 or self.idm_step == tc.idm_final_steps:
                        self._log({"phase": "idm", "step": self.idm_step, "idm_loss": loss})
                    boundary()
            tick()
            self.save()
        finally:
            for sig, h in handlers.items():
                signal.signal(sig, h)


def threading_main() -> bool:
    """Signal handlers can be set only from the main thread (a notebook kernel's is)."""
    import threading

    return threading.current_thread() is threading.main_thread()


class RunLock:
    """``NAME.lock`` beside a checkpoint while a run writes it: a second run on the same ``--out``
    is refused (a lock whose process has died is taken over)."""

    def __init__(self, out):
        self.path = Path(out).with_name(Path(out).name + ".lock")

    def __enter__(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                try:
                    pid = int(self.path.read_text() or 0)
                except (OSError, ValueError):
                    pid = 0
                if pid and _alive(pid):
                    raise FileExistsError(f"another run (pid {pid}) is writing {self.path.with_suffix('')}: "
                                          "wait for it or choose another --out") from None
                self.path.unlink(missing_ok=True)        # stale: its process is gone
                continue
            os.write(fd, str(os.getpid()).encode())
            os.close(fd)
            return self
        raise FileExistsError(f"cannot take the lock {self.path}")

    def __exit__(self, *exc):
        self.path.unlink(missing_ok=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def run_files(out) -> list[Path]:
    """Everything a run writes beside ``out``: the checkpoint, its log, its snapshots."""
    out = Path(out)
    return [p for p in (out, out.with_suffix(".log.jsonl"), snapshot_dir(out)) if p.exists()]


def train(cfg: PaDConfig, dataset, out, seed: int = 0, resume: bool = False, device=None,
          stop_at: int | None = None, progress: bool = True, callback=None, threads: int | None = 1,
          overwrite: bool = False, snapshot_every: int = 0) -> Trainer:
    """Python entry point (notebooks, tests): build a Trainer, optionally resume ``out``, run.

    A fresh run refuses an ``out`` whose checkpoint, log or snapshots exist, unless ``overwrite``
    (which deletes them first); ``resume`` continues the checkpoint. ``threads``: torch's intra-op
    threads for this process (None leaves torch's default). Measured in
    ``tests/benchmarks/train_throughput.py``: two threads train 1.73x faster than one on an idle
    2-core machine (faster than two gloo processes), but wait on each other when a core is busy."""
    import shutil

    if threads is not None:
        torch.set_num_threads(threads)
    out = Path(out)
    with RunLock(out):
        found = run_files(out)
        if resume and not out.exists():
            raise FileNotFoundError(f"{out} does not exist: there is nothing to resume (drop --resume)")
        if not resume and found:
            if not overwrite:
                raise FileExistsError(f"{', '.join(map(str, found))} exist(s): pass --resume to continue "
                                      "that run, --overwrite to replace it, or choose a new --out")
            for p in found:
                shutil.rmtree(p) if p.is_dir() else p.unlink()
        tr = Trainer(cfg, dataset, out, seed, device, snapshot_every)
        if resume:
            tr.load(out)
        tr.run(stop_at=stop_at, progress=progress, callback=callback)
    return tr


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pad_mini.train", description="Train PaD (Alg. 1) and g.")
    ap.add_argument("--dataset", required=True, type=Path)
    ap.add_argument("--preset", default="cpu-play", help="cpu-play, cpu-noisy, paper or tiny (pad_mini/config.py)")
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--steps", type=int, default=None,
                    help="gradient updates of a single-phase preset (paper, tiny; default: the preset's)")
    ap.add_argument("--batch-size", type=int, default=None)
    ap.add_argument("--lr", type=float, default=None, help="peak learning rate (default: the preset's)")
    ap.add_argument("--lr-min", type=float, default=None, help="end of the cosine decay (default: the preset's)")
    ap.add_argument("--refine-steps", type=int, default=None,
                    help="T in training (Alg. 1); planning uses the same T, as in the paper")
    ap.add_argument("--no-projector", action="store_true", help="the projector ablation (Table 4)")
    ap.add_argument("--seed", type=int, default=0, help="initialisation and window draws")
    ap.add_argument("--resume", action="store_true", help="continue the run stored in --out")
    ap.add_argument("--overwrite", action="store_true", help="replace the run stored in --out (and its log)")
    ap.add_argument("--ema-decay", type=float, default=None,
                    help="average the weights that plan with this decay (default: the preset's; 0: none)")
    ap.add_argument("--curve", type=int, nargs="?", const=-1, default=None, metavar="EVERY",
                    help="keep the weights every EVERY updates (default: a ninth of the run) and read "
                         "each on the curve set after training (pad_mini.curve)")
    ap.add_argument("--stop-at", type=int, default=None, help="stop (with a checkpoint) at this step")
    ap.add_argument("--threads", type=int, default=None,
                    help="torch CPU threads (default: 2 where two cores are free, else 1)")
    ap.add_argument("--device", default=None)
    args = ap.parse_args(argv)
    try:
        cfg = preset(args.preset)
        phase = {k: v for k, v in dict(steps=args.steps, lr=args.lr, lr_min=args.lr_min).items() if v is not None}
        if phase and len(cfg.train.phases) > 1:
            raise ValueError(f"preset {cfg.name!r} trains in {len(cfg.train.phases)} phases of its own "
                             f"({cfg.train.steps} updates): --steps, --lr and --lr-min set single-phase runs; "
                             "stop it early with --stop-at N")
        if args.lr is not None and args.lr_min is None:
            phase["lr_min"] = min(cfg.train.phases[0].lr_min, args.lr)
        over = {k: v for k, v in dict(batch_size=args.batch_size, refine_steps=args.refine_steps,
                                      ema_decay=args.ema_decay).items() if v is not None}
        cfg = replace(cfg, train=replace(one_phase(cfg.train, **phase) if phase else cfg.train, **over))
        if args.refine_steps is not None:  # Sec. 5: the same T at inference
            cfg = replace(cfg, plan=replace(cfg.plan, refine_steps=args.refine_steps))
        if args.no_projector:
            cfg = replace(cfg, model=replace(cfg.model, use_projector=False))
        if args.threads is not None and args.threads < 1:
            raise ValueError(f"--threads must be at least 1, got {args.threads}")
        if args.resume and args.overwrite:
            raise ValueError("--resume continues the run in --out and --overwrite replaces it: choose one")
        if not 0 <= args.seed < 2**63:
            raise ValueError(f"--seed must be in [0, 2**63), got {args.seed}")
        from .curve import default_every
        every = 0 if args.curve is None else default_every(cfg.train.steps) if args.curve == -1 else args.curve
        if every < 0:
            raise ValueError(f"--curve EVERY must be a positive number of updates, got {args.curve}")
        tr = train(cfg, args.dataset, args.out, args.seed, args.resume, args.device, args.stop_at,
                   threads=free_cores() if args.threads is None else args.threads, overwrite=args.overwrite,
                   snapshot_every=every)
        if every and tr.step >= cfg.train.steps:
            from .curve import read_curve

            read_curve(args.out)
    except Interrupted as e:
        print(f"interrupted: {e}", file=sys.stderr)
        return 130
    except (FileNotFoundError, FileExistsError, ValueError, FloatingPointError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"saved {args.out} at step {tr.step} ({tr.model.num_parameters():,} parameters, "
          f"{tr.wall / 60:.1f} min of training)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
