"""Training as inference (Alg. 1) and the inverse dynamics model (Sec. 4.5).

CLI::

    python -m pad_mini.train --dataset data/datasets/cube-single-play-v0.npz --preset cpu \\
        --steps 20000 --out data/checkpoints/NAME.pt [--resume]

The log (one JSON object per line) goes to ``NAME.log.jsonl`` beside the checkpoint.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import torch
import torch.nn.functional as F

from . import data as data_mod
from .checkpoint import FORMAT, default_device, load_raw, save_atomic
from .config import PaDConfig, preset
from .model import PaD, InverseDynamics
from .normalize import Normalizer
from .refine import refine
from .relabel import WindowSampler, Windows, corrupt, goal_index


def encode_windows(model: PaD, norm: Normalizer, w: Windows, device):
    """Alg. 1 lines 2-3: z_past = f(s_past), z_clean = sg(f(s_future)); goal normalised."""
    z_past = model.encoder(norm(w.past.to(device)))                    # (B, P_max, D)
    with torch.no_grad():
        z_clean = model.encoder(norm(w.future.to(device)))             # (B, H, D), stop-gradient
    return z_past, z_clean, norm(w.goal.to(device)), w.lam.to(device)


def latent_loss(z, z_clean, first_weight: float = 1.0, goal_weight: float = 1.0, goal_pos=None):
    """Smooth-L1 between a trajectory (B, H, D) and z_clean (Alg. 1 line 12), as a weighted mean over
    positions, so w = 1 everywhere is the paper's plain mean. cpu-preset options:
    ``first_weight`` weighs the first future latent (the transition executed) w times each other one;
    ``goal_weight`` weighs, in each window, the latent of its hindsight goal (0-based position
    ``goal_pos`` (B,), G - 1 of Sec. 4.3), the plan's end that the goal token names (where the two
    positions meet, P_max = 1 and G = 1, the goal's weight holds)."""
    if first_weight == 1.0 and goal_weight == 1.0:
        return F.smooth_l1_loss(z, z_clean)
    if goal_weight == 1.0:  # the per-position form earlier runs used, kept so that they resume bit for bit
        per_pos = F.smooth_l1_loss(z, z_clean, reduction="none").mean(dim=(0, 2))   # (H,)
        weights = torch.ones_like(per_pos)
        weights[0] = first_weight
        return (weights * per_pos).sum() / weights.sum()
    if goal_pos is None:
        raise ValueError("goal_weight needs goal_pos, each window's goal latent position (B,)")
    per = F.smooth_l1_loss(z, z_clean, reduction="none").mean(dim=2)   # (B, H)
    weights = torch.ones_like(per)                                      # (B, H)
    weights[:, 0] = first_weight
    weights[torch.arange(per.shape[0]), goal_pos] = goal_weight          # the goal's latent, per window
    return (weights * per).sum() / weights.sum()


def pad_loss(model: PaD, norm: Normalizer, w: Windows, gen: torch.Generator, steps: int, device,
             with_stats: bool = False, first_weight: float = 1.0, goal_weight: float = 1.0):
    """Alg. 1: corrupt, refine T steps (second order), sum of smooth-L1 to z_clean.

    Returns ``(loss, stats)``; ``stats`` holds per-step losses (and, with
    ``with_stats``, the energy gap E(z^T) - E(z_clean) and the identity loss).
    """
    z_past, z_clean, goal, lam = encode_windows(model, norm, w, device)
    z0, _ = corrupt(z_clean, gen)                                       # Alg. 1 lines 4-6
    ref = refine(model, z0, z_past, goal, lam, steps, create_graph=True)  # Alg. 1 lines 8-14
    mc = model.cfg                                                      # ModelConfig
    goal_pos = (goal_index(lam, mc.goal_lo, mc.horizon) - 1).clamp(0, mc.horizon - 1)   # (B,) G - 1, Sec. 4.3
    step_losses = [latent_loss(z, z_clean, first_weight, goal_weight, goal_pos)
                   for z in ref.latents[1:]]                            # Alg. 1 line 12
    loss = torch.stack(step_losses).sum()
    stats = {f"loss_step{t + 1}": l.item() for t, l in enumerate(step_losses)}
    if with_stats:
        with torch.no_grad():
            zT = ref.latents[-1].detach()
            e_ref = model.energy(zT, z_past, goal, lam)
            e_clean = model.energy(z_clean, z_past, goal, lam)
            stats["energy_gap"] = (e_ref - e_clean).mean().item()     # E(z^T) - E(z_clean); the loss does not constrain its sign
            stats["loss_identity"] = F.smooth_l1_loss(z0, z_clean).item()  # returning z0 unchanged
    return loss, stats, z_past.detach(), z_clean


IDM_LOSSES = {"mse": F.mse_loss, "l1": F.l1_loss}


def idm_regression(kind: str):
    """g's regression loss by name (``TrainConfig.idm_loss``): 'mse' fits the conditional mean of the
    recorded actions, 'l1' their conditional median, which ignores a minority of outlier actions."""
    if kind not in IDM_LOSSES:
        raise ValueError(f"idm_loss must be one of {sorted(IDM_LOSSES)}, not {kind!r}")
    return IDM_LOSSES[kind]


def idm_loss(idm: InverseDynamics, z_past, z_clean, actions, kind: str = "mse"):
    """g(z_t, z_{t+gap}) -> the s actions after z_t, on detached latents (no gradient to f)."""
    k = idm.gap                                                         # 1: consecutive latents (Sec. 4.5)
    z = torch.cat([z_past[:, -1:], z_clean], dim=1).detach()            # (B, H+1, D): current, future
    pred = idm(z[:, :-k], z[:, k:])                                     # (B, H+1-k, s, A)
    return idm_regression(kind)(pred, actions[:, :z.shape[1] - k])      # actions (B, H, s, A)


def idm_refined_loss(model: PaD, idm: InverseDynamics, z_past, goal, lam, actions, steps: int,
                     gen: torch.Generator, kind: str = "mse"):
    """g on what it decodes in closed loop: (f(s_t), the first latent of a plan refined from noise).

    The plan is Alg. 2's (z^0 ~ N(0, I), T refinement steps, no second order) with the window's
    hindsight goal and lambda; the target is the s recorded actions after s_t (g's second input is
    the plan's latent ``idm.gap`` transitions ahead). A cpu-preset option
    (``TrainConfig.idm_latents = 'refined'``); the paper trains g on encoded latents only (Sec. 4.5).
    """
    B, H, D = z_past.shape[0], model.cfg.horizon, model.cfg.latent_dim
    z0 = torch.randn(B, H, D, generator=gen).to(z_past)                          # (B, H, D) Alg. 2, line 2
    z_plan = refine(model, z0, z_past, goal, lam, steps, create_graph=False).latents[-1]  # (B, H, D)
    pred = idm(z_past[:, -1].detach(), z_plan[:, idm.gap - 1].detach())          # (B, s, A)
    return idm_regression(kind)(pred, actions[:, 0])


def make_optimizers(model: PaD, idm: InverseDynamics, cfg: PaDConfig):
    """AdamW; eta, biases and norm gains in a group without weight decay; cosine schedule (App. B)."""
    decay, no_decay = [], []
    for name, p in model.named_parameters():
        (decay if p.ndim >= 2 and name != "energy.pos" else no_decay).append(p)
    opt = torch.optim.AdamW([{"params": decay, "weight_decay": cfg.train.weight_decay},
                             {"params": no_decay, "weight_decay": 0.0}], lr=cfg.train.lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(cfg.train.steps, 1), eta_min=cfg.train.lr_min)
    idm_opt = torch.optim.Adam(idm.parameters(), lr=cfg.train.idm_lr)
    return opt, sched, idm_opt


class Trainer:
    """Holds everything a run needs; ``run()`` trains to ``cfg.train.steps`` with checkpoints."""

    def __init__(self, cfg: PaDConfig, dataset_path, out, seed: int | None = None, device=None, log_path=None):
        self.cfg, self.out, self.device = cfg, Path(out), default_device(device)
        self.dataset_path = str(dataset_path)
        ds = data_mod.load(dataset_path)
        obs = ds["observations"]
        self.dataset_fingerprint = data_mod.fingerprint(ds)   # checked on resume: has the split changed?
        if obs.shape[1] != cfg.model.obs_dim:
            raise ValueError(f"{dataset_path}: observations have {obs.shape[1]} dims, preset {cfg.name!r} "
                             f"expects {cfg.model.obs_dim} (cube-single)")
        self.norm = Normalizer.fit(obs, cfg.train.obs_std_floor)
        self.sampler = WindowSampler(obs, ds["actions"], data_mod.episode_bounds(ds), cfg.model)
        self.seed_given = seed                     # None: 0 for a new run, the checkpoint's on resume
        seed = 0 if seed is None else seed
        torch.manual_seed(seed)
        self.model = PaD(cfg).to(self.device)
        self.idm = InverseDynamics(cfg.model).to(self.device)
        self.opt, self.sched, self.idm_opt = make_optimizers(self.model, self.idm, cfg)
        self.gen = torch.Generator().manual_seed(seed)
        self.seed, self.step, self.wall = seed, 0, 0.0
        self.wrote = True                          # False after a run() that had nothing left to do
        self.idm_step = 0
        self.provenance: dict = {}                 # an average's sources, kept by a g fine-tuned from it
        self.log_path = Path(log_path) if log_path else self.out.with_suffix(".log.jsonl")

    # -- checkpoints ---------------------------------------------------------------------
    def state(self) -> dict:
        return {"format": FORMAT, "config": self.cfg.to_dict(), "model": self.model.state_dict(),
                "idm": self.idm.state_dict(), "optimizer": self.opt.state_dict(),
                "scheduler": self.sched.state_dict(), "idm_optimizer": self.idm_opt.state_dict(),
                "normalizer": self.norm.state_dict(), "step": self.step, "idm_step": self.idm_step,
                "rng": self.gen.get_state(), "seed": self.seed, "wall_time_s": self.wall,
                "dataset": self.dataset_path, "dataset_fingerprint": self.dataset_fingerprint,
                "num_parameters": self.model.num_parameters(), **self.provenance}

    def save(self) -> None:
        save_atomic(self.state(), self.out)

    def load(self, path) -> None:
        ck = load_raw(path, map_location=self.device)
        if "averaged_from" in ck:
            raise ValueError(f"{path} is an average of {len(ck['averaged_from'])} checkpoints' weights "
                             "(`checkpoint average`): it plans but has no optimizer state to resume; "
                             "resume one of its sources instead (or start a new run from it with "
                             "--init-from, or fine-tune its g with --idm-from)")
        if "stripped_from" in ck:
            raise ValueError(f"{path} is a weights-only copy of {ck['stripped_from']['path']} (`checkpoint "
                             "strip`): it plans but has no optimizer state to resume; resume its source "
                             "instead (or start a new run from it with --init-from)")
        extend = self.cfg.train.steps > ck["config"]["train"]["steps"] and ck["step"] >= ck["config"]["train"]["steps"]
        ck_model = PaDConfig.from_dict(ck["config"]).model                 # fields added since: their defaults
        if replace(ck_model, goal_min=self.cfg.model.goal_min) != self.cfg.model:
            raise ValueError(f"{path} was trained with preset {ck['config']['name']!r} and another model "
                             f"config; resume it with that preset, or write to a new --out")
        if ck_model.goal_lo != self.cfg.model.goal_lo and not extend:     # what lambda means: fixed within a cycle
            raise ValueError(f"{path} is mid-cycle with --goal-min {ck_model.goal_lo}: resume it with that "
                             f"value; another value can start only a new cycle (--steps above "
                             f"{ck['config']['train']['steps']})")
        if self.seed_given is not None and self.seed_given != ck["seed"] and not extend:  # before any write
            raise ValueError(f"{path} was trained with seed {ck['seed']}: resume it without --seed (or with "
                             f"--seed {ck['seed']}); a new seed can start only a new cycle (--steps above "
                             f"{ck['config']['train']['steps']})")
        for field, default in (("first_weight", 1.0), ("goal_weight", 1.0), ("refine_steps", 2)):   # loss settings: fixed within a cycle
            ck_value = ck["config"]["train"].get(field, default)
            if ck_value != getattr(self.cfg.train, field) and not extend:    # before any write
                flag = "--" + field.replace("_", "-")
                raise ValueError(f"{path} is mid-cycle with {flag} {ck_value:g}: resume it with that "
                                 f"value; another value can start only a new cycle (--steps above "
                                 f"{ck['config']['train']['steps']})")
        self.seed = ck["seed"]
        self.model.load_state_dict(ck["model"])
        self.idm.load_state_dict(ck["idm"])
        self.opt.load_state_dict(ck["optimizer"])
        self.sched.load_state_dict(ck["scheduler"])
        self.idm_opt.load_state_dict(ck["idm_optimizer"])
        self.norm = Normalizer.from_state_dict(ck["normalizer"])
        self.gen.set_state(ck["rng"])
        self.step, self.idm_step, self.wall = ck["step"], ck.get("idm_step", 0), ck["wall_time_s"]
        # the log keeps only what the checkpoint has seen, so a resumed log has no duplicates
        if self.log_path.exists():
            rows = self._read_log()
            self.log_path.write_text("".join(json.dumps(r) + "\n" for r in rows if self._seen(r)))
        self._check_dataset(path, ck)
        if extend:
            self._extend(ck["config"]["train"]["steps"])

    def _read_log(self) -> list[dict]:
        return [json.loads(l) for l in self.log_path.read_text().splitlines() if l.strip()]

    def _seen(self, row: dict) -> bool:
        """Whether the loaded checkpoint has seen a log row (pad rows by step, idm rows by the pad step
        they followed: a run extended past its first schedule fine-tunes g again)."""
        if row.get("phase") == "pad":
            return row["step"] <= self.step
        if row.get("phase") == "idm":
            return row.get("after_step", self.step) < self.step or row["step"] <= self.idm_step
        return row.get("step", 0) <= self.step

    def _extend(self, old_steps: int) -> None:
        """A finished run continued to more steps (``--resume --steps N``): a second cosine cycle from
        ``cfg.train.lr`` to ``lr_min`` over the added steps (a warm restart), then g is fine-tuned
        again on the final encoder."""
        cycle = self._start_cycle()
        self.restart_idm()
        if self.seed_given is not None and self.seed_given != self.seed:
            # a replicate of the cycle: same state, another draw of windows (the model's init is untouched)
            self.gen.manual_seed(self.seed_given)
            self.seed = self.seed_given
        self._log({"phase": "extend", "step": self.step, "from_steps": old_steps, **cycle, "seed": self.seed,
                   "dataset_fingerprint": self.dataset_fingerprint})

    def _start_cycle(self) -> dict:
        """A cosine schedule ``cfg.train.lr -> lr_min`` from the current step to ``cfg.train.steps``;
        returns the cycle's settings, for its log row."""
        tc = self.cfg.train
        for g in self.opt.param_groups:
            g["lr"] = g["initial_lr"] = tc.lr
        self.sched = torch.optim.lr_scheduler.CosineAnnealingLR(self.opt, T_max=tc.steps - self.step,
                                                                eta_min=tc.lr_min)
        return {"to_steps": tc.steps, "lr": tc.lr, "lr_min": tc.lr_min, "first_weight": tc.first_weight,
                "goal_weight": tc.goal_weight, "refine_steps": tc.refine_steps, "goal_lo": self.cfg.model.goal_lo}

    def load_weights(self, path, ck: dict | None = None) -> dict:
        """f, E, p, eta, g, the normalizer, the step and the training time of ``path`` (any finished run,
        or a ``checkpoint average``); the optimizers stay as they are. Returns the raw checkpoint."""
        ck = ck if ck is not None else load_raw(path, map_location=self.device)
        ck_model = PaDConfig.from_dict(ck["config"]).model        # a new cycle: it may name nearer goals
        if replace(ck_model, goal_min=self.cfg.model.goal_min) != self.cfg.model:
            raise ValueError(f"{path} has another model config than preset {self.cfg.name!r}: "
                             "start from a checkpoint of that preset")
        if Path(str(ck.get("dataset", ""))).name != Path(self.dataset_path).name:
            raise ValueError(f"{path} was trained on {ck.get('dataset')}, not {self.dataset_path}: "
                             "give its dataset with --dataset")
        self.model.load_state_dict(ck["model"])
        self.idm.load_state_dict(ck["idm"])
        self.norm = Normalizer.from_state_dict(ck["normalizer"])
        self.step, self.idm_step, self.wall = ck["step"], 0, ck["wall_time_s"]
        self._check_dataset(path, ck)
        return ck

    def _check_dataset(self, path, ck: dict) -> None:
        """Say so on stderr when a run goes on with other transitions than it trained on: allowed, as
        another draw of the same recipe, but it will not reproduce a run on the first split (each new
        cycle's log row names its split). Checkpoints from before fingerprints are not checked."""
        fp = ck.get("dataset_fingerprint")
        if fp is not None and fp != self.dataset_fingerprint:
            print(f"warning: {path} was trained on a dataset with fingerprint {fp}, and {self.dataset_path} "
                  f"has {self.dataset_fingerprint}: the run goes on with other transitions (the same generate "
                  "command writes another split on another kind of CPU), so it will not reproduce a run on "
                  "the first one", file=sys.stderr)

    def init_from(self, path) -> None:
        """A new cycle from the weights of ``path`` (any finished run, or a ``checkpoint average``):
        f, E, p, eta, g and the normalizer are loaded, the optimizers start afresh, and the cosine
        schedule runs ``cfg.train.lr -> lr_min`` from the source's step to ``cfg.train.steps``; g is
        fine-tuned again at the end, as after ``--resume --steps N``. A cpu-preset lever (the paper
        trains one run from scratch); the training time behind the source is carried on."""
        ck = load_raw(path, map_location=self.device)
        if self.cfg.train.steps <= ck["step"]:
            raise ValueError(f"{path} is at step {ck['step']}: --steps must be above it (the new cycle's end)")
        self.load_weights(path, ck)
        self._log({"phase": "init_from", "step": self.step, "source": str(path),
                   "averaged_from": ck.get("averaged_from"), **self._start_cycle(), "seed": self.seed,
                   "dataset_fingerprint": self.dataset_fingerprint})

    def restart_idm(self) -> None:
        """Fine-tune g again at the end of ``run()``; earlier g rows stay in the log, marked as such."""
        self.idm_step = 0
        if self.log_path.exists():
            rows = self._read_log()
            for r in rows:
                if r.get("phase") == "idm":
                    r.setdefault("after_step", self.step)
            self.log_path.write_text("".join(json.dumps(r) + "\n" for r in rows))

    # -- one update ----------------------------------------------------------------------
    def train_step(self, with_stats: bool = False) -> dict:
        self.model.train()
        w = self.sampler.sample(self.cfg.train.batch_size, self.gen)
        where = f"at step {self.step + 1}; the last good checkpoint is {self.out} (step <= {self.step})"
        try:
            loss, stats, z_past, z_clean = pad_loss(self.model, self.norm, w, self.gen, self.cfg.train.refine_steps,
                                                    self.device, with_stats, self.cfg.train.first_weight,
                                                    self.cfg.train.goal_weight)
        except FloatingPointError as e:  # a non-finite inner gradient (refine_step)
            raise FloatingPointError(f"{e} {where}") from None
        if not torch.isfinite(loss):
            raise FloatingPointError(f"non-finite loss {loss.item()} {where}")
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        gnorm = torch.nn.utils.clip_grad_norm_(self.model.parameters(), self.cfg.train.grad_clip)
        self.opt.step()
        self.sched.step()
        # inverse dynamics on the same window's detached latents (Sec. 4.5)
        l_idm = idm_loss(self.idm, z_past, z_clean, w.actions.to(self.device), self.cfg.train.idm_loss)
        self.idm_opt.zero_grad(set_to_none=True)
        l_idm.backward()
        self.idm_opt.step()
        self.step += 1
        stats.update(loss=loss.item(), idm_loss=l_idm.item(), grad_norm=float(gnorm),
                     eta=self.model.eta.item(), lr=self.sched.get_last_lr()[0])
        return stats

    def idm_finetune_step(self) -> float:
        """g alone on the final, frozen encoder's latents (and, with ``idm_latents='refined'``, on
        the first transition of plans refined from noise: the sum of both losses)."""
        w = self.sampler.sample(self.cfg.train.batch_size, self.gen)
        self.model.eval()
        with torch.no_grad():
            z_past, z_clean, goal, lam = encode_windows(self.model, self.norm, w, self.device)
        actions = w.actions.to(self.device)
        kind = self.cfg.train.idm_loss
        l = idm_loss(self.idm, z_past, z_clean, actions, kind)
        if self.cfg.train.idm_latents == "refined":
            l = l + idm_refined_loss(self.model, self.idm, z_past, goal, lam, actions,
                                     self.cfg.train.refine_steps, self.gen, kind)
        elif self.cfg.train.idm_latents != "encoded":
            raise ValueError(f"idm_latents must be 'encoded' or 'refined', not {self.cfg.train.idm_latents!r}")
        self.idm_opt.zero_grad(set_to_none=True)
        l.backward()
        self.idm_opt.step()
        self.idm_step += 1
        return l.item()

    def _log(self, row: dict) -> None:
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        with self.log_path.open("a") as f:
            f.write(json.dumps(row) + "\n")

    def run(self, stop_at: int | None = None, progress: bool = True, callback=None) -> None:
        """Train to ``cfg.train.steps`` (or ``stop_at``), then fine-tune g; checkpoint as we go."""
        from tqdm.auto import tqdm

        tc = self.cfg.train
        end = min(tc.steps, stop_at) if stop_at is not None else tc.steps
        self.wrote = not (self.step >= end and (self.step < tc.steps or self.idm_step >= tc.idm_final_steps))
        if not self.wrote:
            return  # nothing left (e.g. a finished stage rerun by a resume script): the file stays as it was
        last_ckpt, t_run = time.time(), time.time()
        bar = tqdm(total=end, initial=self.step, desc=f"train {self.cfg.name}", disable=not progress)
        t0 = time.time()
        while self.step < end:
            log_now = (self.step + 1) % tc.log_every == 0 or self.step + 1 == end
            stats = self.train_step(with_stats=log_now)
            bar.update(1)
            if log_now:
                now = time.time()
                self.wall += now - t0
                t0 = now
                row = {"phase": "pad", "step": self.step, "wall_time_s": round(self.wall, 2), **stats}
                self._log(row)
                bar.set_postfix(loss=f"{stats['loss']:.4f}", eta=f"{stats['eta']:.2f}")
                if callback is not None:
                    callback(row)
            if tc.snapshot_every and self.step % tc.snapshot_every == 0:
                self.wall += time.time() - t0
                t0 = time.time()
                save_atomic(self.state(), self.out.parent / "snapshots" / f"{self.out.stem}.step{self.step:06d}.pt")
            if time.time() - last_ckpt > 60 * tc.checkpoint_minutes:
                self.wall += time.time() - t0
                t0 = time.time()
                self.save()
                last_ckpt = time.time()
        bar.close()
        self.wall += time.time() - t0
        t0 = time.time()
        if self.step >= tc.steps and self.idm_step < tc.idm_final_steps:
            for _ in tqdm(range(self.idm_step, tc.idm_final_steps), desc="inverse dynamics", disable=not progress):
                l = self.idm_finetune_step()
                if self.idm_step % tc.log_every == 0 or self.idm_step == tc.idm_final_steps:
                    self._log({"phase": "idm", "step": self.idm_step, "after_step": self.step, "idm_loss": l})
        self.wall += time.time() - t0
        self.save()


def train(cfg: PaDConfig, dataset, out, seed: int | None = None, resume: bool = False, device=None,
          stop_at: int | None = None, progress: bool = True, callback=None, init_from=None) -> Trainer:
    """Python entry point (notebooks, tests): build a Trainer, optionally resume (or start a new
    cycle from another checkpoint's weights, ``init_from``), run."""
    if resume and init_from is not None:
        raise ValueError("give either --resume (continue --out) or --init-from (a new run from weights), not both")
    tr = Trainer(cfg, dataset, out, seed, device)
    if resume:
        tr.load(out)
    elif Path(out).exists():
        raise FileExistsError(f"{out} exists: pass resume=True (--resume) to continue it, or choose a new out")
    if init_from is not None:
        tr.init_from(init_from)
    tr.run(stop_at=stop_at, progress=progress, callback=callback)
    return tr


def finetune_idm(src, dataset, out, latents: str = "refined", steps: int = 2000, seed: int | None = None, device=None,
                 progress: bool = True, loss: str = "mse", gap: int | None = None) -> Trainer:
    """A trained run's g fine-tuned again (f, E, p frozen), written to a new ``out`` with src's log.

    ``gap`` given: g(z_t, z_{t+gap}) -> the s actions after z_t, trained afresh (new initialisation
    and optimiser), also when ``gap`` equals the source's (the control for another gap).

    A ``checkpoint average`` or ``checkpoint strip`` as ``src`` gives its weights to a fresh g
    optimizer, and ``out`` keeps its ``averaged_from`` / ``stripped_from``: it plans, but like its
    source it cannot be resumed.

    ``python -m pad_mini.train --dataset D --idm-from SRC.pt --idm-latents refined --out NEW.pt``
    """
    import shutil

    src, out = Path(src), Path(out)
    if out.exists():
        raise FileExistsError(f"{out} exists: choose a new --out (the source {src} is never overwritten)")
    if latents not in ("encoded", "refined"):
        raise ValueError(f"idm latents must be 'encoded' or 'refined', not {latents!r}")
    raw = load_raw(src, map_location="cpu")
    cfg = PaDConfig.from_dict(raw["config"])
    idm_regression(loss)                                           # a clear error before anything is written
    new_gap = cfg.model.idm_gap if gap is None else gap
    if not 1 <= new_gap <= cfg.model.horizon:
        raise ValueError(f"--idm-gap must be in [1, horizon={cfg.model.horizon}], not {new_gap}")
    cfg = replace(cfg, train=replace(cfg.train, idm_latents=latents, idm_final_steps=steps, idm_loss=loss))
    tr = Trainer(cfg, dataset, out, seed, device)
    if src.with_suffix(".log.jsonl").exists():
        shutil.copyfile(src.with_suffix(".log.jsonl"), tr.log_path)
    if "averaged_from" in raw or "stripped_from" in raw:  # no optimizer state: its weights, a fresh g
        tr.load_weights(src, raw)                            # optimizer; the result stays what it was
        tr.provenance = {k: raw[k] for k in ("averaged_from", "shared_wall_time_s", "stripped_from") if k in raw}
    else:
        tr.load(src)
    if tr.step < cfg.train.steps:
        raise ValueError(f"{src} stopped at step {tr.step} of {cfg.train.steps}: finish it with --resume first")
    if gap is not None:  # a fresh g and optimiser for this gap (f, E, p untouched)
        tr.cfg = replace(cfg, model=replace(cfg.model, idm_gap=new_gap))
        tr.idm = InverseDynamics(tr.cfg.model).to(tr.device)
        tr.idm_opt = torch.optim.Adam(tr.idm.parameters(), lr=cfg.train.idm_lr)
        tr._log({"phase": "idm_reset", "step": tr.step, "idm_gap": new_gap})
    tr.restart_idm()
    tr.run(progress=progress)
    return tr


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pad_mini.train", description="Train PaD (Alg. 1) and g.")
    ap.add_argument("--dataset", required=True, type=Path)
    ap.add_argument("--preset", default="cpu")
    ap.add_argument("--steps", type=int, default=None, help="gradient updates (default: the preset's)")
    ap.add_argument("--batch-size", type=int, default=None)
    ap.add_argument("--lr", type=float, default=None)
    ap.add_argument("--lr-min", type=float, default=None, help="end of the cosine schedule (default: the preset's)")
    ap.add_argument("--first-weight", type=float, default=None,
                    help="weight of the first future latent in the loss against 1 for each other (paper: 1)")
    ap.add_argument("--goal-weight", type=float, default=None,
                    help="weight of each window's goal latent (position G of Sec. 4.3) in the loss against "
                         "1 for each other (paper: 1)")
    ap.add_argument("--refine-steps", type=int, default=None,
                    help="T refinement steps in the loss (Alg. 1); the stored plan setting follows it, as "
                         "the paper plans with the training T (default: the preset's)")
    ap.add_argument("--goal-dims", choices=["full", "cube"], default=None)
    ap.add_argument("--goal-min", type=int, default=None,
                    help="the nearest goal a training window names, in latents ahead (Sec. 4.3: G in "
                         "[P_max, H]; default P_max, the paper); 1 lets the goal lie one latent ahead. "
                         "It changes what lambda means: give it on every --resume of the cycle")
    ap.add_argument("--no-projector", action="store_true", help="the projector ablation (Table 4)")
    ap.add_argument("--conv-strides", type=int, nargs=2, default=None, metavar=("S1", "S2"),
                    help="temporal strides of E's two conv layers (paper (2, 2); cpu preset (1, 1)); "
                         "give the same on every --resume of the run")
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--seed", type=int, default=None,
                    help="window draws and init (default 0; on --resume the checkpoint's; a new seed "
                         "with --resume --steps N draws the new cycle's windows anew)")
    ap.add_argument("--resume", action="store_true", help="continue the run stored in --out")
    ap.add_argument("--init-from", type=Path, default=None,
                    help="a new run (--out) from the weights of this checkpoint, e.g. a `checkpoint average`: "
                         "fresh optimizers, one cosine cycle from its step to --steps")
    ap.add_argument("--stop-at", type=int, default=None, help="stop (with a checkpoint) at this step")
    ap.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    ap.add_argument("--device", default=None)
    ap.add_argument("--idm-from", type=Path, default=None,
                    help="only fine-tune the inverse dynamics of this finished run, into --out")
    ap.add_argument("--idm-latents", choices=["encoded", "refined"], default="refined")
    ap.add_argument("--idm-steps", type=int, default=2000)
    ap.add_argument("--idm-loss", choices=sorted(IDM_LOSSES), default="mse",
                    help="g's regression loss with --idm-from: mse (the mean action) or l1 (the median)")
    ap.add_argument("--idm-gap", type=int, default=None,
                    help="with --idm-from: g decodes the s actions after z_t from (z_t, z_{t+gap}), the plan's "
                         "latent gap transitions ahead (1 in the paper); given, g is trained afresh (default: the source's g, fine-tuned)")
    args = ap.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    cfg = preset(args.preset)
    tr_over = {k: v for k, v in dict(steps=args.steps, batch_size=args.batch_size, lr=args.lr,
                                        lr_min=args.lr_min, first_weight=args.first_weight,
                                        goal_weight=args.goal_weight,
                                        refine_steps=args.refine_steps).items() if v is not None}
    m_over = {}
    if args.goal_dims:
        m_over["goal_dims"] = args.goal_dims
    if args.goal_min is not None:
        m_over["goal_min"] = args.goal_min
    if args.no_projector:
        m_over["use_projector"] = False
    if args.conv_strides:
        if min(args.conv_strides) < 1:
            print(f"error: --conv-strides {args.conv_strides} must be positive (1 keeps every latent)", file=sys.stderr)
            return 2
        m_over["conv_strides"] = tuple(args.conv_strides)
    cfg = replace(cfg, train=replace(cfg.train, **tr_over), model=replace(cfg.model, **m_over))
    if args.goal_min is not None and not 1 <= args.goal_min <= cfg.model.horizon:
        print(f"error: --goal-min {args.goal_min} must be in [1, H={cfg.model.horizon}] (latents ahead; "
              f"the paper's is P_max={cfg.model.max_past})", file=sys.stderr)
        return 2
    if args.refine_steps is not None:
        if args.refine_steps < 1:
            print(f"error: --refine-steps {args.refine_steps} must be at least 1 (the paper's T is 2)", file=sys.stderr)
            return 2
        cfg = replace(cfg, plan=replace(cfg.plan, refine_steps=args.refine_steps))  # Sec. 5: same T at inference
    if cfg.train.lr_min > cfg.train.lr:
        print(f"error: --lr-min {cfg.train.lr_min:g} is above the learning rate {cfg.train.lr:g}; "
              "the cosine schedule decays from lr to lr_min: pass a smaller --lr-min", file=sys.stderr)
        return 2
    for flag, value in (("--first-weight", cfg.train.first_weight), ("--goal-weight", cfg.train.goal_weight)):
        if value <= 0:
            print(f"error: {flag} {value:g} must be positive (1 = the paper's plain mean)", file=sys.stderr)
            return 2
    try:
        if args.idm_from is not None:
            tr = finetune_idm(args.idm_from, args.dataset, args.out, args.idm_latents, args.idm_steps,
                              args.seed, args.device, loss=args.idm_loss, gap=args.idm_gap)
        else:
            tr = train(cfg, args.dataset, args.out, args.seed, args.resume, args.device, args.stop_at,
                       init_from=args.init_from)
    except (FileNotFoundError, FileExistsError, ValueError, FloatingPointError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    done = "saved" if tr.wrote else "nothing left to train: unchanged"
    print(f"{done} {args.out} at step {tr.step} ({tr.model.num_parameters():,} parameters, "
          f"{tr.wall / 60:.1f} min of training)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
