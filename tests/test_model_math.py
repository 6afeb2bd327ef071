"""The math first: second order through explicit attention, descent on a known energy."""
import math
from dataclasses import replace

import pytest
import torch

import pad_mini.loss
import pad_mini.planner
import pad_mini.refine
import pad_mini.train
from pad_mini.config import Phase, one_phase, preset
from pad_mini.model import PaD
from pad_mini.refine import refine, refine_step


def tiny_model(dtype=torch.float32, **kw):
    cfg = preset("tiny")
    cfg = replace(cfg, model=replace(cfg.model, **kw))
    torch.manual_seed(0)
    return PaD(cfg).to(dtype), cfg.model


def inputs(mcfg, B=3, dtype=torch.float32):
    g = torch.Generator().manual_seed(1)
    z = torch.randn(B, mcfg.horizon, mcfg.latent_dim, generator=g, dtype=dtype)
    zp = torch.randn(B, mcfg.max_past, mcfg.latent_dim, generator=g, dtype=dtype)
    goal = torch.randn(B, mcfg.obs_dim, generator=g, dtype=dtype)
    lam = torch.rand(B, generator=g, dtype=dtype)
    return z, zp, goal, lam


def test_paper_preset_is_almost_6_5M_parameters():
    n = PaD(preset("paper")).num_parameters()
    print(f"paper preset: {n:,} parameters (f + E + p)")
    assert 6.0e6 < n < 7.0e6
    proj = PaD(preset("paper")).count_by_part()["projector p"]
    assert 120_000 < proj < 140_000  # "130K-parameter projector" (Fig. 2)


def test_noisy_recipe_widens_the_play_architecture_and_nothing_else(small_dataset, tmp_path):
    """The noisy preset: d 64, width 256, conv strides (2, 1); horizon, stride, batch and plan
    (T = 2, as in training) as play."""
    from pad_mini.train import Trainer

    play, noisy = preset("cpu-play"), preset("cpu-noisy")
    n_play, n_noisy = PaD(play).num_parameters(), PaD(noisy).num_parameters()
    assert 1.9e6 < n_noisy < 2.2e6 and n_play < 0.6e6  # "2.05M parameters against 0.52M"
    assert (noisy.model.latent_dim, noisy.model.width, noisy.model.conv_strides) == (64, 256, (2, 1))
    same = ("horizon", "max_past", "stride", "n_blocks", "n_heads", "goal_dims", "mlp_ratio")
    assert all(getattr(noisy.model, k) == getattr(play.model, k) for k in same)
    assert noisy.plan == play.plan and noisy.train.batch_size == play.train.batch_size
    short = replace(noisy.train, phases=(Phase(2, 1e-3, 1e-4),), batch_size=4, log_every=1)
    tr = Trainer(replace(noisy, train=short), small_dataset, tmp_path / "wide.pt")
    assert math.isfinite(tr.train_step()["loss"])


def test_energy_gradgradcheck_float64():
    """Second order works through the hand-written attention (fused kernels have no double backward)."""
    model, mcfg = tiny_model(torch.float64, horizon=4, max_past=2, latent_dim=3)
    z, zp, goal, lam = inputs(mcfg, B=2, dtype=torch.float64)
    z.requires_grad_(True)
    w = model.energy.head.weight  # a parameter: d/dw of grad_z E is what training needs

    def f(z_, w_):
        with torch.no_grad():
            model.energy.head.weight.copy_(w_.detach())
        return model.energy(z_, zp, goal, lam)

    assert torch.autograd.gradcheck(lambda z_: model.energy(z_, zp, goal, lam), (z,))
    assert torch.autograd.gradgradcheck(lambda z_: model.energy(z_, zp, goal, lam), (z,))
    # the mixed term: grad_theta (grad_z E) exists and is non-zero
    e = model.energy(z, zp, goal, lam).sum()
    (gz,) = torch.autograd.grad(e, z, create_graph=True)
    (gw,) = torch.autograd.grad(gz.pow(2).sum(), w)
    assert torch.isfinite(gw).all() and gw.abs().sum() > 0


def test_last_block_at_the_last_position_is_the_full_energy():
    """Energy.forward runs its last block at the read-out position only; running every block over
    every token gives the same energy, gradient and second-order gradient (float64)."""
    model, mcfg = tiny_model(torch.float64, n_blocks=2)
    z, zp, goal, lam = inputs(mcfg, B=4, dtype=torch.float64)
    z.requires_grad_(True)
    E = model.energy

    def full(z):
        x = E.tokens(z, zp, goal, lam)
        for block in E.blocks:
            x = block(x, E.mask)                                  # (B, L, W) at every block
        return E.head(E.ln_f(x[:, -1])).squeeze(-1)

    outs = []
    for energy in (E, lambda z, *rest: full(z)):
        e = energy(z, zp, goal, lam)
        (g,) = torch.autograd.grad(e.sum(), z, create_graph=True)
        (gg,) = torch.autograd.grad(g.square().sum(), E.pos)      # reaches theta through grad_z E
        outs.append((e, g, gg))
    for a, b in zip(*outs):
        torch.testing.assert_close(a, b)


def test_energy_does_not_mix_samples():
    model, mcfg = tiny_model()
    z, zp, goal, lam = inputs(mcfg, B=4)
    z.requires_grad_(True)
    e = model.energy(z, zp, goal, lam)
    (g0,) = torch.autograd.grad(e[0], z)
    assert g0[1:].abs().max() == 0  # sample 0's energy does not depend on the others


class Quadratic(torch.nn.Module):
    """E(z) = 1/2 ||z - c||^2 with the identity projector: the minimum is c."""

    def __init__(self, c, eta):
        super().__init__()
        self.c, self.eta = c, torch.tensor(eta)
        self.projector = torch.nn.Identity()

    def energy(self, z, z_past, goal, lam):
        return 0.5 * (z - self.c).pow(2).flatten(1).sum(1)


def test_refinement_converges_on_a_quadratic_energy():
    c = torch.randn(2, 5, 3)
    q = Quadratic(c, eta=0.5)
    z0 = torch.zeros_like(c)
    ref = refine(q, z0, None, None, None, steps=20, create_graph=False)
    # z_{t+1} - c = (1 - eta)(z_t - c): the error halves every step
    err = [(z - c).norm().item() for z in ref.latents]
    assert err[-1] < 1e-5 * err[0]
    assert math.isclose(err[1] / err[0], 0.5, rel_tol=1e-5)
    # energies go down monotonically
    es = [e.sum().item() for e in ref.energies]
    assert all(a > b for a, b in zip(es, es[1:]))


def test_loss_at_step_two_does_not_backprop_through_step_one():
    model, mcfg = tiny_model()
    z, zp, goal, lam = inputs(mcfg)
    z0 = z.clone().requires_grad_(True)
    ref = refine(model, z0, zp, goal, lam, steps=2, create_graph=True)
    (to_z0,) = torch.autograd.grad(ref.latents[2].sum(), z0, allow_unused=True, retain_graph=True)
    assert to_z0 is None  # stop-gradient between steps (Alg. 1, line 13)
    # ...but it reaches theta (second order, through grad_z E)
    grads = torch.autograd.grad(ref.latents[2].sum(), list(model.energy.parameters()), allow_unused=True)
    assert any(g is not None and g.abs().sum() > 0 for g in grads)


def test_planning_step_keeps_no_graph():
    model, mcfg = tiny_model()
    z, zp, goal, lam = inputs(mcfg)
    with torch.no_grad():  # planning must work under no_grad (enable_grad inside)
        z1, e = refine_step(model, z, zp, goal, lam, create_graph=False)
    assert not z1.requires_grad and not e.requires_grad and z1.shape == z.shape


def test_same_refinement_function_in_training_and_planning(monkeypatch, tiny_checkpoint, small_dataset, tmp_path):
    assert pad_mini.loss.refine is pad_mini.refine.refine is pad_mini.planner.refine
    calls = []
    original = pad_mini.refine.refine_step

    def counting(model, z, zp, goal, lam, create_graph):
        calls.append(create_graph)
        return original(model, z, zp, goal, lam, create_graph)

    monkeypatch.setattr(pad_mini.refine, "refine_step", counting)
    tr = pad_mini.train.Trainer(preset("tiny"), small_dataset, tmp_path / "t.pt")  # not the shared fixture's
    tr.train_step()
    from pad_mini.agent import load_batch_agent

    agent = load_batch_agent(tiny_checkpoint[0])
    agent.planner.plan(torch.zeros(1, 1, 28), torch.zeros(1, 28))
    assert calls == [True, True, False, False]  # T=2 second-order steps, then T=2 first-order ones


def test_eta_is_positive_and_learnable():
    model, _ = tiny_model()
    assert math.isclose(model.eta.item(), 2.5, rel_tol=1e-6)
    assert model.eta_raw.requires_grad


def test_paper_preset_trains_a_few_steps_on_cpu(small_dataset, tmp_path):
    from pad_mini.train import Trainer

    cfg = preset("paper")
    cfg = replace(cfg, train=replace(one_phase(cfg.train, steps=2), batch_size=2, log_every=1))
    tr = Trainer(cfg, small_dataset, tmp_path / "paper.pt")
    s1, s2 = tr.train_step(), tr.train_step(with_stats=True)
    assert all(math.isfinite(s[k]) for s in (s1, s2) for k in ("loss", "idm_loss", "eta"))
    assert tr.device.type in ("cpu", "cuda")
