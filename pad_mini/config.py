"""Typed configs and named presets: ``preset("paper")``, ``preset("cpu-play")``, ``preset("cpu-noisy")``, ``preset("tiny")``.

Symbols (one table everywhere): ``B`` batch or candidates, ``P`` past length,
``H`` horizon (future latents), ``D`` latent dim, ``S`` state dim, ``A`` action
dim, ``T`` refinement steps, ``s`` temporal stride (environment steps between
two latents; 1 in the paper).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass, field, fields, replace


def _check(cond: bool, msg: str) -> None:
    if not cond:
        raise ValueError(msg)


@dataclass
class ModelConfig:
    """Architecture of f (encoder), E (energy), p (projector) and g (inverse dynamics)."""

    obs_dim: int = 28                 # S: cube-single state
    action_dim: int = 5               # A
    latent_dim: int = 128             # D = d (App. B)
    horizon: int = 80                 # H future latents (App. B)
    max_past: int = 16                # P_max past latents (App. B)
    stride: int = 1                   # s: env steps between consecutive latents (paper: 1)
    encoder_hidden: int = 256         # f: 2-layer MLP + LayerNorm (Sec. 5)
    conv_channels: tuple = (256, 384)  # E stage (i): 2 conv layers d -> 256 -> 384, kernel 3 (App. B)
    conv_strides: tuple = (2, 2)      # temporal reduction x4 in the paper
    width: int = 384                  # Transformer model dim (App. B)
    n_blocks: int = 3                 # Transformer blocks (App. B)
    n_heads: int = 4                  # heads per block (App. B)
    mlp_ratio: int = 4                # Transformer MLP hidden = ratio * width
    goal_hidden: int = 384            # goal token: 3-layer MLP of s_g (Sec. 5)
    lambda_freqs: int = 32            # sinusoidal embedding of lambda: 32 log-spaced frequencies
    lambda_hidden: int = 384          # lambda token: 3-layer MLP of the embedding (Sec. 5)
    projector_hidden: int = 512       # p: 2-layer MLP, 128*512*2 ~ 130K params (Sec. 4.2)
    use_projector: bool = True        # Table 4 / Fig. 2 ablation switch
    goal_dims: str = "full"           # 'full': s_g is the 28-d state (paper); 'cube': only dims 19:28
    goal_min: int | None = None       # G's lower end, latents ahead (Sec. 4.3: G in [P_max, H]); None: P_max
    idm_hidden: int = 512             # g: MLP with two hidden layers (Sec. 4.5)
    eta_init: float = 2.5             # learnable step size, init 2.5 (App. B)

    def __post_init__(self):
        _check(self.goal_dims in ("full", "cube"), f"goal_dims must be 'full' or 'cube', got {self.goal_dims!r}")
        _check(self.goal_min is None or 1 <= self.goal_min <= self.horizon,
               f"goal_min must be in [1, H={self.horizon}] latents ahead (or None: P_max), got {self.goal_min}")
        _check(self.n_blocks >= 1, f"the energy needs at least one Transformer block, got n_blocks={self.n_blocks}")
        _check(self.width % self.n_heads == 0, f"width {self.width} must be divisible by n_heads {self.n_heads}")

    @property
    def goal_lo(self) -> int:
        """The nearest goal a training window names, in latents ahead: ``goal_min``, else P_max (paper)."""
        return self.max_past if self.goal_min is None else self.goal_min

    @property
    def window(self) -> int:
        """Latents per training window: past + future."""
        return self.max_past + self.horizon


@dataclass(frozen=True)
class Phase:
    """One stage of a training schedule: a cosine decay from ``lr`` to ``lr_min`` over ``steps``
    updates, with the loss weights and training-goal range that hold during it (the CPU recipes)."""

    steps: int
    lr: float
    lr_min: float
    first_weight: float = 1.0         # TrainConfig.first_weight, for this phase
    goal_weight: float = 1.0          # TrainConfig.goal_weight, for this phase
    goal_min: int | None = None       # G's lower end in this phase (None: the model's ``goal_lo``)

    def __post_init__(self):
        _check(self.steps >= 1, f"a phase needs at least one update, got steps={self.steps!r}")
        _check(0 <= self.lr_min <= self.lr, f"a phase's lr_min must be in [0, lr={self.lr:g}], got {self.lr_min!r}")
        _check(self.first_weight > 0 and self.goal_weight > 0,
               f"a phase's loss weights must be positive, got {self.first_weight!r}, {self.goal_weight!r}")
        _check(self.goal_min is None or self.goal_min >= 1, f"a phase's goal_min must be >= 1, got {self.goal_min!r}")


PRECISIONS = ("float32", "tf32", "bfloat16")


@dataclass
class TrainConfig:
    """Alg. 1 and its optimiser (App. B). ``steps``, ``lr``, ``lr_min``, ``first_weight`` and
    ``goal_weight`` describe the one phase a run follows when ``phases`` is empty."""

    steps: int = 200_000              # gradient updates (App. B)
    batch_size: int = 512             # App. B
    lr: float = 3e-4                  # cosine decay 3e-4 -> 3e-5 (App. B)
    lr_min: float = 3e-5
    weight_decay: float = 0.01        # AdamW default; none on eta, biases, norms
    grad_clip: float = 1.0            # outer gradient-norm clipping
    refine_steps: int = 2             # T (App. B)
    first_weight: float = 1.0         # loss weight of the first future latent against 1 for each other (paper: 1)
    goal_weight: float = 1.0          # loss weight of each window's goal latent (G, Sec. 4.3) against 1 (paper: 1)
    idm_lr: float = 3e-4              # inverse dynamics: its own Adam, detached latents
    idm_final_steps: int = 0          # extra g-only steps on the final frozen encoder
    idm_latents: str = "encoded"      # g's inputs in those steps: 'encoded' f(s_t), f(s_t+s) (Sec. 4.5), or
                                      # 'refined': also (f(s_t), first latent of a plan refined from noise)
    obs_std_floor: float = 0.05       # normalisation: std floored (joint 5 is almost constant)
    log_every: int = 50               # steps between log lines
    checkpoint_minutes: float = 5.0   # wall-clock minutes between checkpoints
    ema_decay: float = 0.0            # exponential moving average of f, E, p and g's weights, which
                                      # then plan and ship (0: none, the paper); warmed up as
                                      # min(decay, (1 + n) / (10 + n)) after n updates
    phases: tuple = ()                # Phase, ...: a staged schedule (cosine restarts, weights per stage);
                                      # empty: one phase of ``steps`` from lr to lr_min (App. B)
    precision: str = "float32"        # 'float32'; on CUDA 'tf32' (TF32 matmuls) or 'bfloat16' (autocast,
                                      # TF32 for the rest; also on a CPU with native bfloat16 matmuls)

    def __post_init__(self):
        for name in ("steps", "batch_size", "refine_steps", "log_every"):
            _check(getattr(self, name) >= 1, f"{name} must be a positive integer, got {getattr(self, name)!r}")
        for name in ("lr", "idm_lr", "first_weight", "goal_weight", "obs_std_floor", "checkpoint_minutes"):
            _check(getattr(self, name) > 0, f"{name} must be positive, got {getattr(self, name)!r}")
        _check(0 <= self.lr_min <= self.lr, f"lr_min must be in [0, lr={self.lr:g}] (a cosine decay "
                                            f"from lr to lr_min), got {self.lr_min!r}")
        _check(0 <= self.ema_decay < 1, f"ema_decay must be in [0, 1) (0: no average), got {self.ema_decay!r}")
        _check(self.idm_final_steps >= 0, f"idm_final_steps must be >= 0, got {self.idm_final_steps!r}")
        _check(self.idm_latents in ("encoded", "refined"),
               f"idm_latents must be 'encoded' or 'refined', got {self.idm_latents!r}")
        _check(self.precision in PRECISIONS, f"precision must be one of {', '.join(PRECISIONS)}, "
                                             f"got {self.precision!r}")
        _check(not self.phases or self.steps == sum(p.steps for p in self.phases),
               f"steps={self.steps} differs from its phases' {sum(p.steps for p in self.phases)} updates: a "
               "staged schedule sets its own length (for a short run, replace phases=() and set steps)")

    def schedule(self) -> tuple:
        """The phases this run follows: ``phases``, or the single one its top-level fields describe."""
        return self.phases or (Phase(self.steps, self.lr, self.lr_min, self.first_weight, self.goal_weight),)

    def phase_at(self, step: int) -> tuple:
        """(phase, updates done inside it) for the 0-based update ``step``."""
        start = 0
        for ph in self.schedule():
            if step < start + ph.steps:
                return ph, step - start
            start += ph.steps
        return ph, ph.steps  # past the end: the last phase, fully decayed

    def lr_at(self, step: int) -> float:
        """Cosine from the phase's lr to its lr_min (App. B; restarted at each phase). Written out:
        torch's schedulers share the optimizer's one base lr, and each phase has its own peak."""
        ph, k = self.phase_at(step)
        return ph.lr_min + 0.5 * (ph.lr - ph.lr_min) * (1 + math.cos(math.pi * k / ph.steps))


@dataclass
class PlanConfig:
    """Alg. 2 and online replanning (Sec. 4.4)."""

    num_candidates: int = 768         # B temporal hypotheses (Sec. 5)
    top_k: int = 5                    # K (Sec. 5)
    refine_steps: int = 2             # T, same as training (Sec. 5)
    replan_every: int = 1             # N planned transitions executed before replanning (Sec. 5)

    def __post_init__(self):
        for name in ("num_candidates", "top_k", "refine_steps", "replan_every"):
            v = getattr(self, name)
            _check(isinstance(v, numbers.Integral) and not isinstance(v, bool) and v >= 1,
                   f"plan setting {name} must be a positive integer, got {v!r}")
            setattr(self, name, int(v))           # numpy integers stored as int (results are JSON)
        _check(self.top_k <= self.num_candidates, f"top_k={self.top_k} is larger than num_candidates="
                                                  f"{self.num_candidates}: choose K <= B (Alg. 2, line 10)")


# Fields that older checkpoints carry and this version dropped, with the values that behave as now.
# ``None``: any value (training-only bookkeeping). Another value fails to load, naming the field.
RETIRED = {"ModelConfig": {"idm_gap": (1,)}, "TrainConfig": {"idm_loss": None, "snapshot_every": None},
           "PlanConfig": {"act_steps": (0,), "warm_start": (0,), "lambda_scale": (1.0,)}}


@dataclass
class PaDConfig:
    """Everything a run needs; stored in every checkpoint."""

    name: str = "paper"
    model: ModelConfig = field(default_factory=ModelConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    plan: PlanConfig = field(default_factory=PlanConfig)

    def __post_init__(self):
        for ph in self.train.phases:
            _check(ph.goal_min is None or ph.goal_min <= self.model.horizon,
                   f"a phase's goal_min {ph.goal_min} lies beyond the horizon H={self.model.horizon}")

    def to_dict(self) -> dict:
        return asdict(self)

    @staticmethod
    def from_dict(d: dict, written_by: str = "an unknown version") -> "PaDConfig":
        """The config stored in a checkpoint; ``written_by`` names its format in errors."""
        def build(cls, sub):
            known = {f.name for f in fields(cls)}
            kw = {}
            for k, v in sub.items():
                if k == "phases" and cls is TrainConfig:
                    kw[k] = tuple(Phase(**p) for p in v)
                    continue
                if k in known:
                    kw[k] = tuple(v) if isinstance(v, list) else v
                    continue
                retired = RETIRED[cls.__name__].get(k, ())
                if retired is not None and v not in retired:
                    raise ValueError(f"{cls.__name__}.{k} = {v!r} is unknown to this version of pad_mini "
                                     f"(the file was written by {written_by}); that setting was removed")
            return cls(**kw)
        return PaDConfig(name=d["name"], model=build(ModelConfig, d["model"]),
                         train=build(TrainConfig, d["train"]), plan=build(PlanConfig, d["plan"]))


def _paper() -> PaDConfig:
    """Appendix B exactly: d=128, H=80, P_max=16, conv (d,256,384), 3x4x384, eta 2.5, T=2,
    AdamW cosine 3e-4 -> 3e-5, batch 512, 200K updates, B=768, K=5, N=1. ~6.5M params (f+E+p)."""
    return PaDConfig(name="paper")


def _cpu_play() -> PaDConfig:
    """The play recipe: a 0.52M-parameter model a 2-core laptop trains, in one run of 36K updates.

    Architecture: temporal stride 4 (H=24 latents cover 96 env steps), a cube-only goal token,
    batch 64. Schedule (data/experiments.md, "The recipes"): 8K updates at 1e-3 -> 1e-4, three
    cosine restarts of 8K at 5e-4 -> 1e-4, then 4K at 2e-4 -> 2e-5 with the first planned latent
    weighted 24x; g then trains 2K steps on encoded and refined latents; plans use T=2, as the
    paper and as training (T=8 read 80 % on the selection set, T=2 76 %, in a third of the time).
    Every way it differs from the paper is in the README's deviations table."""
    restart = Phase(8_000, 5e-4, 1e-4)
    phases = (Phase(8_000, 1e-3, 1e-4), restart, restart, restart, Phase(4_000, 2e-4, 2e-5, first_weight=24.0))
    return PaDConfig(
        name="cpu-play",
        model=ModelConfig(latent_dim=32, horizon=24, max_past=4, stride=4, encoder_hidden=128,
                          conv_channels=(64, 128), conv_strides=(1, 1), width=128, n_blocks=2,
                          n_heads=4, goal_hidden=128, lambda_hidden=128, projector_hidden=128,
                          goal_dims="cube", idm_hidden=256),
        train=TrainConfig(steps=sum(p.steps for p in phases), batch_size=64, idm_final_steps=2000,
                          idm_latents="refined", phases=phases),
        plan=PlanConfig(num_candidates=64, top_k=5, refine_steps=2, replan_every=1),
    )


def _cpu_noisy() -> PaDConfig:
    """The noisy recipe: the play architecture widened (latent d=64, width 256 in every hidden
    layer; 2.05M parameters) with E's conv strides (2, 1), which pay for half of the extra cost;
    one run of 36K updates. Schedule: 8K at 1e-3 -> 1e-4, 8K at 5e-4 -> 1e-4, 8K at 2e-4 -> 2e-5,
    4K at 2e-4 -> 2e-5 and 4K at 1e-4 -> 1e-5 with the first latent weighted 24x, then 4K at
    1e-4 -> 1e-5 that also weighs the goal's latent 12x and draws goals from one latent ahead;
    g trains 2K more steps on encoded latents (refined ones hurt on noisy data); plans use T=2, as
    play (T=8 read 78 % on the selection set, T=2 76 %, in a third of the time)."""
    play = _cpu_play()
    first = dict(first_weight=24.0)
    phases = (Phase(8_000, 1e-3, 1e-4), Phase(8_000, 5e-4, 1e-4), Phase(8_000, 2e-4, 2e-5),
              Phase(4_000, 2e-4, 2e-5, **first), Phase(4_000, 1e-4, 1e-5, **first),
              Phase(4_000, 1e-4, 1e-5, **first, goal_weight=12.0, goal_min=1))
    return replace(play, name="cpu-noisy",
                   model=replace(play.model, latent_dim=64, width=256, conv_channels=(128, 256),
                                 conv_strides=(2, 1), encoder_hidden=256, goal_hidden=256,
                                 lambda_hidden=256, projector_hidden=256, idm_hidden=512),
                   train=replace(play.train, steps=sum(p.steps for p in phases), phases=phases,
                                 idm_latents="encoded"))


def _lecture_play() -> PaDConfig:
    """A play model a learner trains in one sitting (about 40 minutes on two cores): the play
    architecture, one cosine decay over 9K updates at 1e-3 -> 1e-4 then 3K at 2e-4 -> 2e-5 with the
    first planned latent weighted 24x (the recipe's last phase), an EMA of the weights (decay 0.999)
    that plans, and 1,000 final steps of g on encoded and refined latents. Trained on 400 play
    episodes (``data/README.md``)."""
    play = _cpu_play()
    phases = (Phase(9_000, 1e-3, 1e-4), Phase(3_000, 2e-4, 2e-5, first_weight=24.0))
    return replace(play, name="lecture-play",
                   train=replace(play.train, steps=sum(p.steps for p in phases), phases=phases,
                                 idm_final_steps=1000, ema_decay=0.999))


def _tiny() -> PaDConfig:
    """A model for tests and fast-mode notebooks: seconds, not minutes. Not for results."""
    return PaDConfig(
        name="tiny",
        model=ModelConfig(latent_dim=8, horizon=8, max_past=2, stride=2, encoder_hidden=32,
                          conv_channels=(16, 32), conv_strides=(1, 1), width=32, n_blocks=1,
                          n_heads=2, goal_hidden=32, lambda_freqs=8, lambda_hidden=32,
                          projector_hidden=32, idm_hidden=32),
        train=TrainConfig(steps=200, batch_size=32, lr=1e-3, lr_min=1e-4, log_every=20,
                          idm_final_steps=50),
        plan=PlanConfig(num_candidates=32, top_k=4, refine_steps=2, replan_every=1),
    )


PRESETS = {"paper": _paper, "cpu-play": _cpu_play, "cpu-noisy": _cpu_noisy, "lecture-play": _lecture_play,
           "tiny": _tiny}


def preset(name: str, **overrides) -> PaDConfig:
    """A named preset (``paper``, ``cpu-play``, ``cpu-noisy``, ``tiny``), optionally with top-level overrides.

    ``preset("tiny", train=replace(preset("tiny").train, steps=100))``.
    """
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; choose one of {', '.join(sorted(PRESETS))}")
    return replace(PRESETS[name](), **overrides)
