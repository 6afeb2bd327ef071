"""Typed configs and named presets: ``preset("paper")`` and ``preset("cpu")``.

Symbols (one table everywhere): ``B`` batch or candidates, ``P`` past length,
``H`` horizon (future latents), ``D`` latent dim, ``S`` state dim, ``A`` action
dim, ``T`` refinement steps, ``s`` temporal stride (environment steps between
two latents; 1 in the paper).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace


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
    idm_gap: int = 1                  # g(z_t, z_{t+gap}) -> the s actions after z_t; 1: consecutive latents (Sec. 4.5)
    eta_init: float = 2.5             # learnable step size, init 2.5 (App. B)

    @property
    def goal_lo(self) -> int:
        """The nearest goal a training window names, in latents ahead: ``goal_min``, else P_max (paper)."""
        return self.max_past if self.goal_min is None else self.goal_min

    @property
    def window(self) -> int:
        """Latents per training window: past + future."""
        return self.max_past + self.horizon


@dataclass
class TrainConfig:
    """Alg. 1 and its optimiser (App. B)."""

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
    idm_loss: str = "mse"             # g's regression loss: 'mse' (conditional mean), or 'l1' (conditional
                                      # median: robust to the noisy data's 10 % uniform random actions)
    obs_std_floor: float = 0.05       # normalisation: std floored (joint 5 is almost constant)
    log_every: int = 50               # steps between log lines
    checkpoint_minutes: float = 5.0   # wall-clock minutes between checkpoints
    snapshot_every: int = 0           # keep a copy every N steps in snapshots/ (learning curves); 0: none


@dataclass
class PlanConfig:
    """Alg. 2 and online replanning (Sec. 4.4)."""

    num_candidates: int = 768         # B temporal hypotheses (Sec. 5)
    top_k: int = 5                    # K (Sec. 5)
    refine_steps: int = 2             # T, same as training (Sec. 5)
    replan_every: int = 1             # N planned transitions executed before replanning (Sec. 5)
    act_steps: int = 0                # env actions executed before replanning; 0: all N*s decoded ones.
                                      # With s > 1, 1 replans every env step (the paper's N=1 at s=1)
    warm_start: int = 0               # candidates (of B) started from the previous plan, shifted by the
                                      # N executed transitions and corrupted as in training (Sec. 4.3);
                                      # the others from noise (Alg. 2, line 2). Paper: 0 (all from noise)
    lambda_scale: float = 1.0         # selection logits = -lambda_scale * lambda over the top K (Alg. 2,
                                      # line 11). Paper: 1 ("logits proportional to -lambda", a mild bias
                                      # toward sooner plans); larger: sharper (1e6: the lowest lambda)

    def __post_init__(self):
        if not (math.isfinite(self.lambda_scale) and self.lambda_scale >= 0):
            raise ValueError(f"lambda_scale must be a finite number >= 0 (paper: 1), got {self.lambda_scale!r}")


@dataclass
class PaDConfig:
    """Everything a run needs; stored in every checkpoint."""

    name: str = "paper"
    model: ModelConfig = field(default_factory=ModelConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    plan: PlanConfig = field(default_factory=PlanConfig)

    def to_dict(self) -> dict:
        return asdict(self)

    @staticmethod
    def from_dict(d: dict) -> "PaDConfig":
        def build(cls, sub):
            known = {f.name for f in fields(cls)}
            unknown = set(sub) - known
            if unknown:
                raise ValueError(f"unknown {cls.__name__} fields {sorted(unknown)}: checkpoint from another version?")
            kw = {k: tuple(v) if isinstance(v, list) else v for k, v in sub.items()}
            return cls(**kw)
        return PaDConfig(name=d["name"], model=build(ModelConfig, d["model"]),
                         train=build(TrainConfig, d["train"]), plan=build(PlanConfig, d["plan"]))


def _paper() -> PaDConfig:
    """Appendix B exactly: d=128, H=80, P_max=16, conv (d,256,384), 3x4x384, eta 2.5, T=2,
    AdamW cosine 3e-4 -> 3e-5, batch 512, 200K updates, B=768, K=5, N=1. ~6.5M params (f+E+p)."""
    return PaDConfig(name="paper")


def _cpu() -> PaDConfig:
    """The preset a 2-core laptop trains in about an hour (8K updates of batch 64 on one core).

    One run of it is one cosine cycle. The shipped checkpoints are this preset continued for more
    cycles with ``--resume --steps`` (``data/logs/continue_cpu.sh``: each adds 8K updates, 5e-4 -> 1e-4)
    and g fine-tuned again, the shipped play one on refined plans (``idm_latents='refined'`` via
    ``data/logs/idm_refined.sh``). Measured in data/experiments.md (E1-E12): play success 5 % (8K
    updates) -> 27 % (16K) -> 60 % (24K, refined g) -> 73 % (32K) -> 75 % (40K), and the shipped play
    file is that 40K run + 4K updates at 2e-4 -> 2e-5 with ``first_weight`` 24 (below), g on refined plans:
    89 % at T=8 (E33, the recipe's second draw of windows; its first, E30: 85 %); noisy
    6 % (8K) -> 4 % (16K) -> 18 % (24K) -> 17 % (32K) -> 11 % (40K): with these 5e-4 restarts noisy
    stops learning to reach the cube; lower-lr cycles from 24K instead, 2e-4 -> 2e-5 then 1e-4 ->
    1e-5 (``data/logs/branch_cpu.sh``, ``--lr``/``--lr-min``), reached 26 % (32K; 20 % with
    another draw of windows) and 29 % (40K); 4K more updates at 1e-4 -> 1e-5 with the first future
    latent weighted 24x in the loss (``first_weight``, E15; the one transition executed, and on noisy
    data the one the plain loss never learned) reached 43 % (44K, E15; the same updates with
    weight 1: 26 %, E17), and at 2e-4 -> 2e-5 instead 55 % (44K, E20); the weight average of E20
    and two sibling branches (S1, ``python -m pad_mini.checkpoint average``: 69 % at T=8; E20 alone
    63 %, E20s alone 68 %) was the noisy file until the ``cpu-wide`` preset (below) replaced it; the
    shipped files plan with T=8 refinement steps, stored in their plan config by ``python -m
    pad_mini.checkpoint set-plan`` (noisy T=2 / 4 / 8: 55 / 58 / 63 %, E20-T4, E20-T8; play
    (E8r) 75 / 70 / 78 %, and 71 against 78 % at T=2 / 8 on eval seed 1; T=12 and 16 were worse on the
    lever set, L30, L31): a deviation, the paper plans with the training T. This preset itself
    keeps T=2 at inference.

    Every deviation from the paper, and where it comes from ("measured" = this repository's
    benchmarks and data/experiments.md; "lead" = the prototype measurements of issue 6):
    - widths: d=32, conv 64->128, width 128, 2 blocks (0.52M parameters against 6.5M); measured:
      a batch-64 step costs ~0.4 s on one core, the paper preset ~15 s per batch-512 step on two.
    - temporal stride s=4 (the paper plans every env step): H=24 future latents cover 96 env
      steps, as far as the evaluation goals lie (80-100 steps), with P_max=4 past latents
      (16 steps). Lead: an unstrided H=40 model never moved the cube; the strided one lifted it.
    - the convolution keeps the temporal resolution (strides 1,1), as in the strided lead;
      measured: strides (2,1) halve the step cost (README "Performance") but cost control at equal
      updates (E31, play at 16K: 26 against 33 %; E32, noisy through its whole recipe: 45 against
      E20's 63 % at T=8).
    - inverse dynamics decodes the s=4 actions between two planned latents (executed open loop).
    - batch 64 with lr 1e-3 -> 1e-4: lead: on this CPU the cost per window is linear in batch
      size, so small batches buy more updates for the same wall time.
    - the goal token sees only the cube part of s_g (dims 19:28). Lead: evaluation goals carry a
      random arm pose and a full-state model chased that pose instead of the cube. Success is
      judged on the cube alone. The paper preset keeps the full state.
    - options measured and left at the paper's values in the preset (data/experiments.md):
      ``idm_gap`` (g reading the plan k latents ahead; L18-L22: no gain at equal training) and
      ``first_weight`` (the first future latent weighted in the loss; used for both shipped files'
      last 4K updates through ``--first-weight 24``, E15/E20/E30; not tried from scratch),
      ``goal_weight`` (each window's goal latent weighted in the loss, ``--goal-weight``; on the
      wide line's 52K stage G1 / G2: 77 / 76 % on eval seed 0 against 63 / 71 % without it, 69 / 81 %
      on eval seed 1; 12x in the shipped noisy file's last 4K updates, G2 and G7),
      ``goal_min`` (the nearest goal a training window names, ``--goal-min``; the paper's P_max = 4
      here; 1 in the shipped noisy file's last 4K updates, G7: 260 of 300 over eval seeds 0-2 against
      242 for the same stage with P_max, G2, on one machine) and
      ``warm_start`` (candidates started from the previous plan; W1/W2: 69 -> 25 % on noisy,
      78 -> 60 % on play, so every candidate starts from noise as in Alg. 2).
    - planning: B=64 candidates (measured: a call costs ~2 ms per candidate on one core, so the
      paper's B=768 would take ~1.5 s and B=256 ~0.5 s; README "Performance"), replan after
      every planned transition (N=1 = 4 env steps).
    """
    return PaDConfig(
        name="cpu",
        model=ModelConfig(latent_dim=32, horizon=24, max_past=4, stride=4, encoder_hidden=128,
                          conv_channels=(64, 128), conv_strides=(1, 1), width=128, n_blocks=2,
                          n_heads=4, goal_hidden=128, lambda_hidden=128, projector_hidden=128,
                          goal_dims="cube", idm_hidden=256),
        train=TrainConfig(steps=8_000, batch_size=64, lr=1e-3, lr_min=1e-4, idm_final_steps=2000,
                          snapshot_every=2000),
        plan=PlanConfig(num_candidates=64, top_k=5, refine_steps=2, replan_every=1),
    )


def _cpu_wide() -> PaDConfig:
    """The capacity lever of data/experiments.md (E34): the cpu preset with latent d=64 and
    Transformer width 256 (every hidden layer widened with it; 2.05M parameters against the cpu
    preset's 0.52M and the paper's 6.5M), and E's conv strides (2, 1), which pay for half of the
    extra cost (``tests/benchmarks/train_throughput.py --variants``: 1.4x the cpu preset's step,
    2.7x the cpu preset with strides (2, 1)). Everything else, and the recipe, as the cpu preset.
    The shipped noisy file's preset since the twenty-second session (E35, G2, then G7: 52K updates,
    651 min on one core, over several sessions; data/README.md names each stage's command)."""
    cpu = _cpu()
    return replace(cpu, name="cpu-wide",
                   model=replace(cpu.model, latent_dim=64, width=256, conv_channels=(128, 256),
                                 conv_strides=(2, 1), encoder_hidden=256, goal_hidden=256,
                                 lambda_hidden=256, projector_hidden=256, idm_hidden=512))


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


PRESETS = {"paper": _paper, "cpu": _cpu, "cpu-wide": _cpu_wide, "tiny": _tiny}


def preset(name: str, **overrides) -> PaDConfig:
    """A named preset (``paper``, ``cpu``, ``cpu-wide``, ``tiny``), optionally with top-level overrides.

    ``preset("cpu", train=replace(preset("cpu").train, steps=100))``.
    """
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; choose one of {sorted(PRESETS)}")
    return replace(PRESETS[name](), **overrides)
