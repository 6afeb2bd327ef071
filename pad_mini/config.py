"""Typed configs and named presets: ``preset("paper")``, ``preset("cpu-play")``, ``preset("cpu-noisy")``,
``preset("lecture-play")``, ``preset("tiny")``.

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
    idm_hidden: int = 512             # g: MLP with two hidden layers (Sec. 4.5)
    eta_init: float = 2.5             # learnable step size, init 2.5 (App. B)

    def __post_init__(self):
        _check(self.goal_dims in ("full", "cube"), f"goal_dims must be 'full' or 'cube', got {self.goal_dims!r}")
        _check(self.n_blocks >= 1, f"the energy needs at least one Transformer block, got n_blocks={self.n_blocks}")
        _check(self.width % self.n_heads == 0, f"width {self.width} must be divisible by n_heads {self.n_heads}")

    @property
    def window(self) -> int:
        """Latents per training window: past + future."""
        return self.max_past + self.horizon


@dataclass(frozen=True)
class Phase:
    """One stage of a training schedule: a cosine decay from ``lr`` to ``lr_min`` over ``steps``
    updates (App. B: one stage, 3e-4 -> 3e-5 over 200K), with the loss weights and the range of
    training goals that hold during it."""

    steps: int
    lr: float
    lr_min: float
    first_weight: float = 1.0         # loss weight of the first future latent, against 1 for each other (paper: 1)
    goal_weight: float = 1.0          # loss weight of each window's goal latent (G, Sec. 4.3) (paper: 1);
                                      # where the goal is the first latent, the two multiply
    goal_min: int | None = None       # G's lower end, latents ahead (None: P_max, the paper's G in [P_max, H])

    def __post_init__(self):
        _check(self.steps >= 1, f"a phase's steps must be a positive integer (updates), got {self.steps!r}")
        _check(self.lr > 0, f"a phase's lr must be positive, got {self.lr!r}")
        _check(0 <= self.lr_min <= self.lr, f"a phase's lr_min must be in [0, lr={self.lr:g}], got {self.lr_min!r}")
        _check(self.first_weight > 0 and self.goal_weight > 0,
               f"a phase's loss weights must be positive, got {self.first_weight!r}, {self.goal_weight!r}")
        _check(self.goal_min is None or self.goal_min >= 1, f"a phase's goal_min must be >= 1, got {self.goal_min!r}")


PRECISIONS = ("float32", "tf32", "bfloat16", "auto")


@dataclass
class TrainConfig:
    """Alg. 1, the inverse dynamics g and their optimisers. The defaults are App. B where it is
    explicit; where it is silent, the README's second deviations table says what we chose."""

    phases: tuple = (Phase(200_000, 3e-4, 3e-5),)  # the schedule, Phase, ... in order (App. B: one
                                      # cosine 3e-4 -> 3e-5 over 200K updates); its length is ``steps``
    batch_size: int = 512             # App. B
    weight_decay: float = 0.01        # AdamW's default in torch (App. B names AdamW, not its decay)
    decay_exempt: bool = False        # True: no weight decay on eta, biases, norm gains and E's positional
                                      # table (cpu presets); False: AdamW on every parameter (App. B)
    grad_clip: float | None = None    # outer gradient-norm clipping at this norm (None: none, App. B)
    refine_steps: int = 2             # T (App. B)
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
    precision: str = "float32"        # 'float32'; on CUDA 'tf32' (TF32 matmuls) or 'bfloat16' (autocast,
                                      # TF32 for the rest; also on a CPU with native bfloat16 matmuls);
                                      # 'auto': bfloat16 where the device has native bfloat16, else float32

    def __post_init__(self):
        _check(isinstance(self.phases, tuple) and len(self.phases) >= 1
               and all(isinstance(p, Phase) for p in self.phases),
               f"phases must be a non-empty tuple of Phase, got {self.phases!r}")
        for name in ("batch_size", "refine_steps", "log_every"):
            _check(getattr(self, name) >= 1, f"{name} must be a positive integer, got {getattr(self, name)!r}")
        for name in ("idm_lr", "obs_std_floor", "checkpoint_minutes"):
            _check(getattr(self, name) > 0, f"{name} must be positive, got {getattr(self, name)!r}")
        _check(self.weight_decay >= 0, f"weight_decay must be >= 0, got {self.weight_decay!r}")
        _check(self.grad_clip is None or self.grad_clip > 0,
               f"grad_clip must be positive (or None: no clipping), got {self.grad_clip!r}")
        _check(0 <= self.ema_decay < 1, f"ema_decay must be in [0, 1) (0: no average), got {self.ema_decay!r}")
        _check(self.idm_final_steps >= 0, f"idm_final_steps must be >= 0, got {self.idm_final_steps!r}")
        _check(self.idm_latents in ("encoded", "refined"),
               f"idm_latents must be 'encoded' or 'refined', got {self.idm_latents!r}")
        _check(self.precision in PRECISIONS, f"precision must be one of {', '.join(PRECISIONS)}, "
                                             f"got {self.precision!r}")

    @property
    def steps(self) -> int:
        """Gradient updates of the whole schedule."""
        return sum(p.steps for p in self.phases)

    def phase_at(self, step: int) -> tuple:
        """(phase, updates done inside it) for the 0-based update ``step``."""
        start = 0
        for ph in self.phases:
            if step < start + ph.steps:
                return ph, step - start
            start += ph.steps
        return ph, ph.steps  # past the end: the last phase, fully decayed

    def lr_at(self, step: int) -> float:
        """Cosine from the phase's lr to its lr_min (App. B; restarted at each phase). Written out:
        torch's schedulers share the optimizer's one base lr, and each phase has its own peak."""
        ph, k = self.phase_at(step)
        return ph.lr_min + 0.5 * (ph.lr - ph.lr_min) * (1 + math.cos(math.pi * k / ph.steps))


def one_phase(train: TrainConfig, **change) -> TrainConfig:
    """``train`` with its single phase changed (``steps``, ``lr``, ``lr_min``, ...): a shorter or
    re-tuned run of a one-phase preset (``paper``, ``tiny``). A staged schedule is refused."""
    _check(len(train.phases) == 1, f"this schedule has {len(train.phases)} phases: change the one you mean "
                                   "with replace(train, phases=...), or stop the run early (--stop-at)")
    return replace(train, phases=(replace(train.phases[0], **change),))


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
        """The config stored in a checkpoint; ``written_by`` names its format in errors. A setting
        this version does not know fails, naming it; a config written before the schedule became
        phases only is read as the same training (``_schedule_as_phases``)."""
        model, train = d["model"], d["train"]
        if "steps" in train:
            model, train = _schedule_as_phases(model, train)

        def build(cls, sub):
            known = {f.name for f in fields(cls)}
            for k, v in sub.items():
                if k not in known:
                    raise ValueError(f"{cls.__name__}.{k} = {v!r} is unknown to this version of pad_mini "
                                     f"(the file was written by {written_by}); that setting was removed")
            kw = {k: tuple(v) if isinstance(v, list) else v for k, v in sub.items()}
            if cls is TrainConfig and "phases" in kw:
                kw["phases"] = tuple(Phase(**p) for p in kw["phases"])
            return cls(**kw)
        return PaDConfig(name=d["name"], model=build(ModelConfig, model),
                         train=build(TrainConfig, train), plan=build(PlanConfig, d["plan"]))


def _schedule_as_phases(model: dict, train: dict) -> tuple[dict, dict]:
    """A config of formats pad_mini/1-2 in this version's fields, with the same training: its top-level
    ``steps, lr, lr_min, first_weight, goal_weight`` (the one phase of a run without ``phases``; beside
    ``phases`` they had no effect) become ``phases``; ``ModelConfig.goal_min`` moves into every phase
    that left G's lower end to the model; those versions exempted eta, biases, norms and the
    positional table from weight decay (``decay_exempt``). A missing field had that version's default."""
    model, train = dict(model), dict(train)
    one = Phase(train.pop("steps"), train.pop("lr", 3e-4), train.pop("lr_min", 3e-5),
                train.pop("first_weight", 1.0), train.pop("goal_weight", 1.0))
    phases = [Phase(**p) for p in train.get("phases") or ()] or [one]
    goal_min = model.pop("goal_min", None)
    train["phases"] = [asdict(replace(p, goal_min=goal_min) if p.goal_min is None else p) for p in phases]
    train.setdefault("decay_exempt", True)
    return model, train


def _paper() -> PaDConfig:
    """Appendix B where it is explicit: d=128, H=80, P_max=16, E's conv (d, 256, 384) with kernel 3 and
    time reduced 4x, 3 blocks x 4 heads x 384, eta learnable from 2.5, T=2, AdamW with a cosine decay
    3e-4 -> 3e-5, batch 512, 200K updates; plans with B=768, K=5, N=1 (Sec. 5). f + E + p hold
    almost 6.5M parameters, as the paper says. g is trained separately (Sec. 4.5): beside the planner
    on detached latents, then 2,000 steps on the final encoder, as the recipes. For a GPU; where the
    paper is silent, the README's table of choices says what this preset does."""
    return PaDConfig(name="paper", train=TrainConfig(idm_final_steps=2000))


def _cpu_play() -> PaDConfig:
    """The play recipe: a 0.52M-parameter model that a 2-core CPU trains in one run of 36K updates.

    Temporal stride 4 (H=24 latents cover 96 env steps), a cube-only goal token, batch 64, outer
    gradients clipped at norm 1; a cosine decay over 8K updates, three restarts, then a last phase that
    weighs the first planned latent 24x; g then trains 2K steps on encoded and refined latents; plans
    use B=64 and T=2, as training. The README's deviations table says how and why each setting
    differs from the paper; ``data/experiments.md`` ("The recipes") holds the runs behind them."""
    restart = Phase(8_000, 5e-4, 1e-4)
    phases = (Phase(8_000, 1e-3, 1e-4), restart, restart, restart, Phase(4_000, 2e-4, 2e-5, first_weight=24.0))
    return PaDConfig(
        name="cpu-play",
        model=ModelConfig(latent_dim=32, horizon=24, max_past=4, stride=4, encoder_hidden=128,
                          conv_channels=(64, 128), conv_strides=(1, 1), width=128, n_blocks=2,
                          n_heads=4, goal_hidden=128, lambda_hidden=128, projector_hidden=128,
                          goal_dims="cube", idm_hidden=256),
        train=TrainConfig(phases=phases, batch_size=64, decay_exempt=True, grad_clip=1.0,
                          idm_final_steps=2000, idm_latents="refined"),
        plan=PlanConfig(num_candidates=64, top_k=5, refine_steps=2, replan_every=1),
    )


def _cpu_noisy() -> PaDConfig:
    """The noisy recipe: the play architecture widened (latent d=64, width 256 in every hidden
    layer; 2.05M parameters) with E's conv strides (2, 1); one run of 36K updates in six phases, the
    last three weighing the first planned latent 24x and the very last also the goal's latent 12x,
    with goals drawn from one latent ahead; g trains 2K more steps on encoded latents; plans as play."""
    play = _cpu_play()
    first = dict(first_weight=24.0)
    phases = (Phase(8_000, 1e-3, 1e-4), Phase(8_000, 5e-4, 1e-4), Phase(8_000, 2e-4, 2e-5),
              Phase(4_000, 2e-4, 2e-5, **first), Phase(4_000, 1e-4, 1e-5, **first),
              Phase(4_000, 1e-4, 1e-5, **first, goal_weight=12.0, goal_min=1))
    return replace(play, name="cpu-noisy",
                   model=replace(play.model, latent_dim=64, width=256, conv_channels=(128, 256),
                                 conv_strides=(2, 1), encoder_hidden=256, goal_hidden=256,
                                 lambda_hidden=256, projector_hidden=256, idm_hidden=512),
                   train=replace(play.train, phases=phases, idm_latents="encoded"))


def _lecture_play() -> PaDConfig:
    """A play model a learner trains in one sitting (31-34 minutes on two cores with native
    bfloat16): the play architecture, a cosine decay over 9K updates at 1e-3 -> 1e-4 then 3K at
    2e-4 -> 2e-5 with the first planned latent weighted 24x (the recipe's last phase), an EMA of the
    weights (decay 0.999) that plans, 3,000 final steps of g on encoded and refined latents (g is the
    cheapest part to train and the one a short run leaves furthest behind), and bfloat16 autocast
    where the CPU has it (float32 elsewhere: the same schedule, slower). Trained on 400 play
    episodes (``data/README.md``); ``data/experiments.md`` ("The 12K schedule under bfloat16") has
    the runs that chose it over 9K float32 updates with 6,000 steps of g."""
    play = _cpu_play()
    phases = (Phase(9_000, 1e-3, 1e-4), Phase(3_000, 2e-4, 2e-5, first_weight=24.0))
    return replace(play, name="lecture-play",
                   train=replace(play.train, phases=phases, idm_final_steps=3000, ema_decay=0.999,
                                 precision="auto"))


def _tiny() -> PaDConfig:
    """A model for tests and fast-mode notebooks: seconds, not minutes. Not for results."""
    return PaDConfig(
        name="tiny",
        model=ModelConfig(latent_dim=8, horizon=8, max_past=2, stride=2, encoder_hidden=32,
                          conv_channels=(16, 32), conv_strides=(1, 1), width=32, n_blocks=1,
                          n_heads=2, goal_hidden=32, lambda_freqs=8, lambda_hidden=32,
                          projector_hidden=32, idm_hidden=32),
        train=TrainConfig(phases=(Phase(200, 1e-3, 1e-4),), batch_size=32, decay_exempt=True, grad_clip=1.0,
                          log_every=20, idm_final_steps=50),
        plan=PlanConfig(num_candidates=32, top_k=4, refine_steps=2, replan_every=1),
    )


PRESETS = {"paper": _paper, "cpu-play": _cpu_play, "cpu-noisy": _cpu_noisy, "lecture-play": _lecture_play,
           "tiny": _tiny}


def preset(name: str, **overrides) -> PaDConfig:
    """A named preset (``paper``, ``cpu-play``, ``cpu-noisy``, ``lecture-play``, ``tiny``), optionally
    with top-level overrides.

    ``preset("tiny", train=one_phase(preset("tiny").train, steps=100))``.
    """
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; choose one of {', '.join(sorted(PRESETS))}")
    return replace(PRESETS[name](), **overrides)
