"""The method's facts said once: G from one source (sampler, loss, figures), loss weights that
combine, the schedule as phases only, the paper preset as App. B, old checkpoints read as they trained."""
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from pad_mini import data as data_mod
from pad_mini.checkpoint import FORMAT, load_models, load_raw
from pad_mini.config import PaDConfig, Phase, TrainConfig, one_phase, preset
from pad_mini.draw_planning import lambda_to_steps, steps_to_lambda
from pad_mini.loss import encode_windows, latent_loss, loss_stats, pad_loss
from pad_mini.model import InverseDynamics, PaD
from pad_mini.normalize import Normalizer
from pad_mini.refine import refine
from pad_mini.relabel import WindowSampler, corrupt, goal_index, goal_lo
from pad_mini.optim import make_optimizers

SHIPPED = Path(__file__).resolve().parents[1] / "data" / "checkpoints"


def _sampler(path, cfg):
    ds = data_mod.load(path)
    return WindowSampler(ds["observations"], ds["actions"], data_mod.episode_bounds(ds), cfg.model), ds


def test_goal_index_of_every_noisy_phase_reaches_the_windows_and_the_figures(small_dataset):
    """Each phase of the noisy recipe draws G from its own lower end (P_max = 4, the last phase 1);
    the window carries that G, its goal is the state G latents ahead, and the figures' lambda <->
    env-step map of that phase is the sampler's G before rounding. By default the figures read the
    last phase: lambda = 0 is one latent (4 env steps) ahead for noisy, P_max latents for play."""
    cfg = preset("cpu-noisy")
    mc = cfg.model
    sampler, ds = _sampler(small_dataset, cfg)
    obs = torch.as_tensor(ds["observations"])
    gen = torch.Generator().manual_seed(0)
    for ph in cfg.train.phases:
        lo = goal_lo(mc, ph.goal_min)
        assert lo == (1 if ph is cfg.train.phases[-1] else mc.max_past)
        w = sampler.sample(3000, gen, ph.goal_min)
        assert torch.equal(w.G, goal_index(w.lam, lo, mc.horizon))
        assert int(w.G.min()) == lo and int(w.G.max()) == mc.horizon
        assert torch.equal(w.goal, obs[w.index + w.G * mc.stride])                 # the state G latents ahead
        assert torch.equal(w.goal, w.future[torch.arange(len(w.G)), w.G - 1])
        steps = lambda_to_steps(w.lam.numpy(), cfg, ph)                             # unrounded G, in env steps
        assert np.abs(steps - mc.stride * w.G.numpy()).max() <= mc.stride / 2 + 1e-9
        np.testing.assert_allclose(steps_to_lambda(steps, cfg, ph), w.lam.numpy(), atol=1e-6)
    assert lambda_to_steps(0, cfg) == mc.stride * 1 and lambda_to_steps(1, cfg) == mc.stride * mc.horizon
    assert steps_to_lambda(mc.stride, cfg) == 0.0
    assert lambda_to_steps(0, cfg, cfg.train.phases[0]) == mc.stride * mc.max_past
    play = preset("cpu-play")
    assert lambda_to_steps(0, play) == play.model.stride * play.model.max_past


def test_goal_weight_and_first_weight_multiply_where_the_goal_is_the_first_latent():
    """A window whose goal is its first latent (G = 1, drawn when goal_min = 1) weighs that latent
    first_weight * goal_weight; one whose goal lies further weighs first_weight and goal_weight apart."""
    z_clean = torch.zeros(2, 4, 3)                                           # (B, H, D)
    z = torch.zeros(2, 4, 3)
    z[:, 0] = 0.5                                                            # both windows: error at latent 1 only
    per = 0.5 * 0.5 ** 2                                                     # smooth-L1 below beta = 1
    goal_pos = torch.tensor([0, 2])                                          # window 0: G = 1; window 1: G = 3
    got = latent_loss(z, z_clean, first_weight=4.0, goal_weight=5.0, goal_pos=goal_pos)
    w0, w1 = [4 * 5, 1, 1, 1], [4, 1, 5, 1]                                  # the weights of each window's latents
    assert torch.allclose(got, torch.tensor((w0[0] * per + w1[0] * per) / (sum(w0) + sum(w1))))
    only_first = latent_loss(z, z_clean, first_weight=4.0, goal_pos=goal_pos)
    assert torch.allclose(only_first, torch.tensor(2 * 4 * per / (2 * 7)))


def test_pad_loss_is_the_sum_of_its_steps_with_the_goal_the_sampler_drew(small_dataset):
    """``pad_loss`` returns the loss and its part after each refinement step (Alg. 1 line 12), the
    goal weight on the latent ``Windows.G`` names; ``loss_stats`` reads the same batch beside it."""
    cfg = preset("tiny")
    sampler, _ = _sampler(small_dataset, cfg)
    phase = Phase(10, 1e-3, 1e-4, first_weight=3.0, goal_weight=7.0, goal_min=1)
    w = sampler.sample(32, torch.Generator().manual_seed(1), phase.goal_min)
    torch.manual_seed(0)
    model = PaD(cfg)
    norm = Normalizer.fit(data_mod.load(small_dataset)["observations"], cfg.train.obs_std_floor)
    out = pad_loss(model, norm, w, torch.Generator().manual_seed(2), 2, phase)
    assert len(out.per_step) == 2 and torch.allclose(out.loss, out.per_step[0] + out.per_step[1])
    assert out.loss.requires_grad                                            # second order reaches theta

    z_past, z_clean, goal, lam = encode_windows(model, norm, w, "cpu")       # Alg. 1 by hand
    z0, _ = corrupt(z_clean, torch.Generator().manual_seed(2))
    ref = refine(model, z0, z_past, goal, lam, 2, create_graph=True)
    for t in (1, 2):
        by_hand = latent_loss(ref.latents[t], z_clean, 3.0, 7.0, goal_index(w.lam, 1, cfg.model.horizon) - 1)
        assert torch.allclose(out.per_step[t - 1], by_hand)
    plain = pad_loss(model, norm, w, torch.Generator().manual_seed(2), 2)    # no phase: the paper's plain mean
    assert torch.allclose(plain.per_step[-1], F.smooth_l1_loss(ref.latents[-1], z_clean))

    stats = loss_stats(model, out)
    assert stats["loss_step2"] == pytest.approx(out.per_step[1].item())
    assert stats["loss_identity"] == pytest.approx(F.smooth_l1_loss(z0, z_clean).item())
    with torch.no_grad():
        gap = model.energy(ref.latents[-1], z_past, goal, lam) - model.energy(z_clean, z_past, goal, lam)
    assert stats["energy_gap"] == pytest.approx(gap.mean().item(), abs=1e-6)


def test_the_schedule_is_phases_only():
    """One field says the schedule; its length is the phases'; the paper preset is one phase;
    ``one_phase`` shortens a one-phase preset and refuses a staged one."""
    names = set(TrainConfig.__dataclass_fields__)
    assert not {"steps", "lr", "lr_min", "first_weight", "goal_weight"} & names
    assert "goal_min" not in preset("paper").model.__dataclass_fields__
    assert preset("paper").train.phases == (Phase(200_000, 3e-4, 3e-5),) and preset("paper").train.steps == 200_000
    for name in ("cpu-play", "cpu-noisy", "lecture-play"):
        tc = preset(name).train
        assert tc.steps == sum(p.steps for p in tc.phases)
    assert one_phase(preset("tiny").train, steps=7).steps == 7
    with pytest.raises(ValueError, match="6 phases"):
        one_phase(preset("cpu-noisy").train, steps=7)
    with pytest.raises(ValueError, match="non-empty tuple of Phase"):
        TrainConfig(phases=())
    lecture = preset("lecture-play").train
    assert (lecture.ema_decay, lecture.steps, lecture.idm_final_steps, lecture.precision) == (0.999, 12_000, 3_000, "auto")


def test_the_paper_preset_is_appendix_b_where_it_is_explicit():
    """AdamW on every parameter at its default decay, no gradient clipping (App. B says neither);
    the cpu presets clip at 1 and keep eta, biases, norms and the positional table out of decay."""
    cfg = preset("paper")
    tc, mc, pc = cfg.train, cfg.model, cfg.plan
    assert (mc.latent_dim, mc.horizon, mc.max_past, mc.conv_channels, mc.n_blocks, mc.n_heads, mc.width,
            mc.eta_init, mc.stride) == (128, 80, 16, (256, 384), 3, 4, 384, 2.5, 1)
    assert (tc.batch_size, tc.refine_steps, tc.grad_clip, tc.decay_exempt, tc.ema_decay) == (512, 2, None, False, 0.0)
    assert (pc.num_candidates, pc.top_k, pc.refine_steps, pc.replan_every) == (768, 5, 2, 1)
    tiny = preset("tiny")
    for decay_exempt, groups in ((False, [0.01]), (True, [0.01, 0.0])):
        c = replace(tiny, train=replace(tiny.train, decay_exempt=decay_exempt))
        model = PaD(c)
        opt, _ = make_optimizers(model, InverseDynamics(c.model), c)
        assert [g["weight_decay"] for g in opt.param_groups] == groups
        assert sum(len(g["params"]) for g in opt.param_groups) == len(list(model.parameters()))
        if decay_exempt:
            exempt = {id(p) for p in opt.param_groups[1]["params"]}
            assert id(model.eta_raw) in exempt and id(model.energy.pos) in exempt
    for name in ("cpu-play", "cpu-noisy", "lecture-play", "tiny"):
        assert preset(name).train.grad_clip == 1.0 and preset(name).train.decay_exempt


@pytest.mark.parametrize("name", ["play", "noisy"])
def test_the_shipped_checkpoints_load_as_their_recipe(name):
    """The shipped files (format pad_mini/2: a top-level schedule beside ``phases``, a
    ``ModelConfig.goal_min``) read as the recipe they trained with, noisy's last phase drawing G from 1."""
    path = SHIPPED / f"pad_cpu_cube-single-{name}.pt"
    assert load_raw(path)["format"] == "pad_mini/2" and FORMAT == "pad_mini/3"
    cfg, model, idm, norm, ck = load_models(path)
    assert cfg == preset(f"cpu-{name}")
    assert cfg.train.phases[-1].goal_min == (1 if name == "noisy" else None)


def test_a_config_from_before_phases_only_keeps_its_training():
    """A format-2 config without ``phases`` becomes its one phase; a model-wide ``goal_min`` moves
    into the phases that left G's lower end to the model; those files exempted eta from decay."""
    old = preset("tiny").to_dict()
    old["model"]["goal_min"] = 3
    old["train"].pop("decay_exempt")
    old["train"].update(steps=40, lr=2e-3, lr_min=2e-4, first_weight=2.0, goal_weight=1.0, phases=[])
    cfg = PaDConfig.from_dict(old)
    assert cfg.train.phases == (Phase(40, 2e-3, 2e-4, first_weight=2.0, goal_min=3),)
    assert cfg.train.decay_exempt
    old["train"]["phases"] = [dict(steps=30, lr=1e-3, lr_min=1e-4, first_weight=1.0, goal_weight=1.0, goal_min=None),
                              dict(steps=10, lr=1e-4, lr_min=1e-5, first_weight=1.0, goal_weight=1.0, goal_min=1)]
    cfg = PaDConfig.from_dict(old)
    assert [p.goal_min for p in cfg.train.phases] == [3, 1] and cfg.train.steps == 40
    old["model"]["idm_gap"] = 2
    with pytest.raises(ValueError, match=r"ModelConfig.idm_gap = 2 is unknown"):
        PaDConfig.from_dict(old)
