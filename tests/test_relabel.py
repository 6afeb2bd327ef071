"""Hindsight relabeling (Sec. 4.3): the sampler's distributions and its episode boundaries."""
import math

import numpy as np
import torch
from scipy import stats

from pad_mini.config import preset
from pad_mini.relabel import WindowSampler, arccos_sample, corrupt, goal_index, past_lengths


def test_arccos_sampler_matches_its_density():
    r = arccos_sample(20_000, torch.Generator().manual_seed(0)).numpy()
    cdf = lambda x: (2 / math.pi) * np.arcsin(np.clip(x, 0, 1))  # integral of 2/pi (1-r^2)^-1/2
    assert stats.kstest(r, cdf).pvalue > 0.01
    assert stats.kstest(r, "uniform").pvalue < 1e-6  # and it is not uniform: biased to long pasts


def test_past_lengths_and_goal_indices_in_range():
    g = torch.Generator().manual_seed(0)
    P = past_lengths(5000, 16, g)
    assert P.min() >= 1 and P.max() == 16
    assert (P == 16).float().mean() > (P == 1).float().mean()  # more long pasts than short
    lam = torch.rand(5000, generator=g)
    G = goal_index(lam, 16, 80)
    assert G.min() >= 16 and G.max() <= 80
    assert goal_index(torch.tensor([0.0, 1.0]), 16, 80).tolist() == [16, 80]


def fake_episodes(lengths):
    """obs[:, 0] = episode id, obs[:, 1] = row inside the episode."""
    rows = []
    for e, L in enumerate(lengths):
        o = np.zeros((L, 28), np.float32)
        o[:, 0], o[:, 1] = e, np.arange(L)
        rows.append(o)
    obs = np.concatenate(rows)
    ends = np.cumsum(lengths)
    bounds = np.stack([ends - np.array(lengths), ends], 1)
    return obs, np.zeros((len(obs), 5), np.float32), bounds


def test_windows_never_cross_episode_ends():
    cfg = preset("cpu-play").model  # stride 4, P_max 4, H 24: a window spans 109 rows
    obs, act, bounds = fake_episodes([120, 200, 50, 150])  # the 50-row episode is too short
    w = WindowSampler(obs, act, bounds, cfg).sample(4000, torch.Generator().manual_seed(0))
    ep = w.future[:, :, 0]
    assert (w.past[:, :, 0] == ep[:, :1]).all() and (ep == ep[:, :1]).all()
    assert (w.goal[:, 0] == ep[:, 0]).all()
    assert not (ep == 2).any()  # never drawn from an episode shorter than a window
    t = w.past[:, -1, 1]  # the current row
    s = cfg.stride
    np.testing.assert_array_equal(w.future[:, :, 1], t[:, None] + s * torch.arange(1, cfg.horizon + 1))
    lengths = torch.tensor([120, 200, 50, 150], dtype=torch.float32)
    assert (w.future[:, -1, 1] < lengths[ep[:, 0].long()]).all()  # the future ends inside the episode
    assert (w.past[:, :, 1] >= 0).all()
    # real past states are strided; padded ones repeat the earliest real one
    P = w.past_len
    k = torch.arange(cfg.max_past)
    gaps = torch.diff(w.past[:, :, 1], dim=1)
    real = k[None, :-1] >= (cfg.max_past - P)[:, None]  # gap i is real when slot i is
    assert (gaps[real] == s).all() and (gaps[~real] == 0).all()
    # the goal lies G in [P_max, H] latents ahead, as lambda says
    G = (w.goal[:, 1] - t) / s
    assert (G == goal_index(w.lam, cfg.max_past, cfg.horizon)).all()


def test_corruption_mean_and_variance():
    g = torch.Generator().manual_seed(0)
    z = torch.full((20_000, 2, 3), 2.0)
    torch.manual_seed(0)
    beta_fixed = 0.36

    z0, beta = corrupt(z, g)
    # per-sample: z0 = sqrt(beta) z + sqrt(1 - beta) eps, so (z0 - sqrt(beta) z) / sqrt(1 - beta) ~ N(0, 1)
    eps = (z0 - beta.sqrt()[:, None, None] * z) / (1 - beta).sqrt()[:, None, None]
    assert abs(eps.mean().item()) < 0.02 and abs(eps.var().item() - 1) < 0.03
    assert stats.kstest(beta.numpy(), "uniform").pvalue > 0.01
    # at a given beta: mean sqrt(beta) z, variance 1 - beta
    near = (beta - beta_fixed).abs() < 0.01
    sel = z0[near]
    assert abs(sel.mean().item() - math.sqrt(beta_fixed) * 2.0) < 0.05
    assert abs(sel.var().item() - (1 - beta_fixed)) < 0.06
