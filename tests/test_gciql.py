"""GCIQL (and GCBC's OGBench goals): the losses against their formulas, the value and critics against
the closed-form values of a chain, the goal sampler's statistics, resume, snapshots and the CLI."""
import json
import math
import os
import signal
from dataclasses import replace

import numpy as np
import pytest
import torch

from pad_mini.baselines import main as baselines_main
from pad_mini.gcbc import GCBCConfig, GCBCRun
from pad_mini.gcdataset import GoalMix, GoalSampler
from pad_mini.gciql import (GCActor, GCIQLConfig, GCIQLNets, GCIQLRun, actor_loss, expectile_loss, gciql_update,
                            load_gciql_agent, train_gciql)
from pad_mini.runfiles import snapshot_dir

EPISODES, ROWS = 4, 1001
TINY = dict(actor_hidden=(32,), value_hidden=(32, 32), batch_size=16, log_every=1)


@pytest.fixture(scope="module")
def index_dataset(tmp_path_factory):
    """A synthetic cube-single-shaped split (4 episodes of 1001 rows) whose observation 0 is the row
    index / 1000, so a goal's row can be read back from the goal; no simulator needed."""
    rng = np.random.default_rng(0)
    n = EPISODES * ROWS
    obs = rng.normal(size=(n, 28)).astype(np.float32)
    obs[:, 0] = np.arange(n) / 1000
    terminals = np.zeros(n, bool)
    terminals[ROWS - 1::ROWS] = True
    path = tmp_path_factory.mktemp("idx") / "cube-single-play-v0.npz"
    np.savez(path, observations=obs, actions=rng.uniform(-1, 1, (n, 5)).astype(np.float32), terminals=terminals)
    return path


@pytest.fixture(autouse=True)
def one_thread():
    """One torch thread: the runs are small, and two threads on a busy 2-core machine wait on each other."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def row_of(x) -> np.ndarray:
    return np.rint(np.asarray(x)[:, 0] * 1000).astype(int)


# -- the losses --------------------------------------------------------------------------------
def test_expectile_loss_matches_its_formula():
    adv = torch.tensor([2.0, -1.0, 0.0, -0.5])
    # |tau - 1(u < 0)| u^2 with tau = 0.9: 0.9*4, 0.1*1, 0.9*0, 0.1*0.25
    assert torch.allclose(expectile_loss(adv, adv, 0.9), torch.tensor([3.6, 0.1, 0.0, 0.025]))
    # weights follow adv's sign, the square follows diff (OGBench passes both)
    assert torch.allclose(expectile_loss(adv, torch.ones(4), 0.7), torch.tensor([0.7, 0.3, 0.7, 0.3]))


def chain_batch(n: int) -> dict:
    """Every (s, a, g) of a chain 0..n-1 with actions -1/+1 (s' = clip(s + a)), one-hot states,
    OGBench's reward: r = 0, m = 0 where s = g, else r = -1, m = 1."""
    s, a, g = (x.ravel() for x in np.meshgrid(np.arange(n), [-1, 1], np.arange(n), indexing="ij"))
    s2 = np.clip(s + a, 0, n - 1)
    eye = torch.eye(n)
    hit = torch.as_tensor(s == g, dtype=torch.float32)
    return dict(observations=eye[s], next_observations=eye[s2], value_goals=eye[g], actor_goals=eye[g],
                actions=torch.as_tensor(a, dtype=torch.float32)[:, None], rewards=hit - 1, masks=1 - hit)


def expectile_fixed_point(n: int, gamma: float, tau: float) -> np.ndarray:
    """Tabular V_tau(s, g) = tau max_a Q + (1 - tau) min_a Q, Q = -1 + gamma V(s', g): the expectile of
    two equally likely Q values, what the expectile loss converges to on this data."""
    V = np.zeros((n, n))
    for _ in range(1000):                                             # 0.99^1000: converged
        for s in range(n):
            for g in range(n):
                q = sorted(-1 + gamma * V[np.clip(s + a, 0, n - 1), g] for a in (-1, 1))
                V[s, g] = 0.0 if s == g else tau * q[1] + (1 - tau) * q[0]
    return V


def test_value_and_critics_converge_to_the_chain_closed_form():
    n, gamma, tau = 6, 0.99, 0.99
    torch.manual_seed(0)
    cfg = GCIQLConfig(value_hidden=(64, 64), actor_hidden=(8,), expectile=tau, discount=gamma, tau=0.05, lr=1e-3,
                      alpha=1.0, batch_size=2 * n * n)
    nets = GCIQLNets(cfg, obs_dim=n, action_dim=1)
    opt = torch.optim.Adam(nets.trained_parameters(), lr=cfg.lr)
    batch = chain_batch(n)
    for _ in range(1200):
        gciql_update(nets, opt, batch, cfg)                           # the agent's own update
    with torch.no_grad():
        V = nets.value(batch["observations"], batch["value_goals"]).numpy()        # (2 n n,)
        Q = nets.critic(batch["observations"], batch["value_goals"], batch["actions"]).min(0).values.numpy()
    s, g = batch["observations"].argmax(1).numpy(), batch["value_goals"].argmax(1).numpy()
    s2 = batch["next_observations"].argmax(1).numpy()
    V_star = -(1 - gamma ** np.abs(s - g)) / (1 - gamma)             # V*(s, g) = -(1 - gamma^d) / (1 - gamma)
    Q_star = np.where(s == g, 0.0, -1 + gamma * -(1 - gamma ** np.abs(s2 - g)) / (1 - gamma))
    V_tau = expectile_fixed_point(n, gamma, tau)[s, g]
    assert np.abs(V - V_tau).max() < 0.02                             # the expectile the loss defines
    assert np.abs(V - V_star).max() < 0.1                             # V*, up to expectile 0.99's bias (0.087 here)
    assert np.abs(Q - Q_star).max() < 0.1
    toward = Q.reshape(n, 2, n)                                       # (s, a, g): a = -1, +1
    for si in range(n):
        for gi in range(n):
            if si != gi:
                assert toward[si, int(gi > si), gi] > toward[si, int(gi < si), gi]   # greedy action heads to g


def test_ddpg_bc_actor_loss_becomes_behaviour_cloning_as_alpha_grows():
    """L = -Q/sg(|Q|) - alpha log N(a; mu, I): its gradient over alpha tends to BC's (the log-likelihood of
    the dataset action, i.e. 0.5 x the squared error); alpha = 0 leaves the Q term alone; with a critic
    flat in the action it is alpha x BC exactly. (BC is the large-alpha end: alpha -> 0 is pure DDPG.)"""
    torch.manual_seed(0)
    cfg = GCIQLConfig(value_hidden=(16,), actor_hidden=(16,))
    nets = GCIQLNets(cfg, obs_dim=3, action_dim=2)
    B = 32
    batch = dict(observations=torch.randn(B, 3), actor_goals=torch.randn(B, 3), actions=torch.rand(B, 2) * 2 - 1)
    params = list(nets.actor.parameters())

    def grad(loss):
        return torch.cat([g.ravel() for g in torch.autograd.grad(loss, params, retain_graph=True)])

    mu = nets.actor(batch["observations"], batch["actor_goals"])
    g_bc = grad(0.5 * ((mu - batch["actions"]) ** 2).sum(-1).mean())
    gaps = []
    for alpha in (1e1, 1e3, 1e5):
        g = grad(actor_loss(nets.actor, nets.critic, batch, alpha)[0]) / alpha
        gaps.append(((g - g_bc).norm() / g_bc.norm()).item())
    assert gaps[0] > gaps[1] > gaps[2] and gaps[2] < 1e-3 and gaps[1] == pytest.approx(gaps[0] / 100, rel=0.05)

    class Flat(torch.nn.Module):   # Q(s, a, g) that ignores a
        def __init__(self):
            super().__init__()
            self.w = torch.nn.Parameter(torch.ones(1))

        def forward(self, s, g, a):
            return (s.sum(-1) * self.w - 10).expand(2, -1)

    assert torch.allclose(grad(actor_loss(nets.actor, Flat(), batch, 0.3)[0]), 0.3 * g_bc, atol=1e-6)
    q_only = grad(actor_loss(nets.actor, nets.critic, batch, 0.0)[0])
    q = nets.critic(batch["observations"], batch["actor_goals"], mu.clamp(-1, 1)).min(0).values
    assert torch.allclose(q_only, grad(-q.mean() / (q.abs().mean().detach() + 1e-6)), atol=1e-6)
    # the critic gets no gradient from the actor's loss (OGBench calls it without grad_params)
    actor_loss(nets.actor, nets.critic, batch, 1.0)[0].backward()
    assert all(p.grad is None for p in nets.critic.parameters())


def test_target_critics_average_the_critics_before_each_step():
    torch.manual_seed(0)
    cfg = GCIQLConfig(**TINY, tau=0.25)
    nets = GCIQLNets(cfg, obs_dim=4, action_dim=2)
    opt = torch.optim.Adam(nets.trained_parameters(), lr=1e-2)
    B = 8
    batch = dict(observations=torch.randn(B, 4), next_observations=torch.randn(B, 4), value_goals=torch.randn(B, 4),
                 actor_goals=torch.randn(B, 4), actions=torch.rand(B, 2), rewards=-torch.ones(B), masks=torch.ones(B))
    before = [p.clone() for p in nets.critic.parameters()]
    target = [p.clone() for p in nets.target_critic.parameters()]
    gciql_update(nets, opt, batch, cfg)
    for t_new, t_old, c_old, c_new in zip(nets.target_critic.parameters(), target, before, nets.critic.parameters()):
        assert torch.allclose(t_new, 0.25 * c_old + 0.75 * t_old)      # gciql.py target_update(self.network)
        assert not torch.equal(c_new, c_old)


def test_actor_init_matches_flax():
    """networks.py: variance scaling (fan_avg, uniform) kernels, zero biases, 1e-2 on the mean layer."""
    torch.manual_seed(0)
    actor = GCActor(28, 5, (512, 512, 512))
    w = actor.trunk.net[2].weight                                      # (512, 512)
    assert w.abs().max() <= math.sqrt(3 / 512) and w.std().item() == pytest.approx(math.sqrt(1 / 512), rel=0.02)
    assert actor.mean.weight.abs().max() <= math.sqrt(3 * 1e-2 / ((512 + 5) / 2)) and not actor.mean.bias.any()


# -- goal sampling -----------------------------------------------------------------------------
def test_goal_sampler_statistics(index_dataset):
    from pad_mini.data import load

    ds = load(index_dataset)
    sampler = GoalSampler(ds, discount=0.99, seed=0)
    b = sampler.sample(40_000, GoalMix(0.2, 0.5, 0.3, geom=True), GoalMix(0.0, 1.0, 0.0, geom=False))
    t, vg, ag = b["idxs"], b["value_goal_idxs"], b["actor_goal_idxs"]
    ep, last = t // ROWS, (t // ROWS) * ROWS + ROWS - 2                # the episode's last transition
    assert (t % ROWS).max() == ROWS - 2                               # never the episode's final row
    assert np.array_equal(row_of(b["next_observations"]), t + 1) and np.array_equal(row_of(b["value_goals"]), vg)
    cur = vg == t
    assert np.array_equal(b["rewards"], cur - 1.0) and np.array_equal(b["masks"], 1.0 - cur)   # 0 at the goal, -1 elsewhere
    assert cur.mean() == pytest.approx(0.2, abs=0.015)                # 0.2 current (+ the rare last-row future goal)
    same = (vg // ROWS == ep) & ~cur
    assert same.mean() == pytest.approx(0.5 + 0.3 / EPISODES, abs=0.02)   # future, plus random ones that land here
    geo = sampler.sample(40_000, GoalMix(0.0, 1.0, 0.0, geom=True), GoalMix(0.0, 1.0, 0.0, geom=False))
    far = (geo["idxs"] % ROWS) < ROWS - 600                            # rows the episode's end hardly clips
    off = (geo["value_goal_idxs"] - geo["idxs"])[far]
    assert off.min() >= 1 and np.median(off) == pytest.approx(math.log(2) / -math.log(0.99), rel=0.1)   # ~69
    # actor goals: uniform over (t, last]: anywhere later in the episode, never before
    assert (ag // ROWS == ep).all() and (ag >= np.minimum(t + 1, last)).all() and (ag <= last).all()
    frac = (ag - t)[t < last - 1] / (last - t)[t < last - 1]
    assert frac.mean() == pytest.approx(0.5, abs=0.01) and (ag - t > 96).mean() > 0.6   # expected 0.68


def test_gcbc_ogbench_goals_come_from_anywhere_later_in_the_episode(index_dataset, tmp_path):
    near = GCBCRun(GCBCConfig(hidden=(8,), batch_size=4000, windows="cpu-play"), index_dataset, tmp_path / "n.pt")
    og = GCBCRun(GCBCConfig(hidden=(8,), batch_size=4000, goals="ogbench"), index_dataset, tmp_path / "o.pt")
    (sn, gn, _), (so, go, _) = near.batch(), og.batch()
    d_near, d_og = row_of(gn) - row_of(sn), row_of(go) - row_of(so)
    assert d_near.min() >= 16 and d_near.max() <= 96                  # PaD's windows: 16-96 steps ahead
    assert ((d_og >= 1) | (row_of(so) % ROWS == ROWS - 2)).all()     # later, but at the last transition
    assert (d_og > 96).mean() > 0.6 and d_og.max() > 900               # P(> 96 steps) = 0.68
    assert (row_of(go) // ROWS == row_of(so) // ROWS).all()            # never another episode
    assert d_og.mean() == pytest.approx(250, rel=0.08)                # E[(D + 1) / 2], D uniform in 0..999


# -- a run: resume, signals, snapshots, the evaluator ------------------------------------------
def read_log(out):
    return [json.loads(l) for l in out.with_suffix(".log.jsonl").read_text().splitlines()]


def test_resume_after_an_interruption_gives_the_uninterrupted_losses(index_dataset, tmp_path):
    cfg = GCIQLConfig(**TINY, steps=12)
    whole = train_gciql(cfg, index_dataset, tmp_path / "whole.pt", seed=3, progress=False)

    cut = tmp_path / "cut.pt"
    def interrupt(row):
        if row["step"] == 5:
            os.kill(os.getpid(), signal.SIGINT)                      # as Ctrl-C: stop at the next boundary
    from pad_mini.runner import fit

    first = fit(GCIQLRun, cfg, index_dataset, cut, seed=3, progress=False, callback=interrupt)
    assert first.interrupted == signal.SIGINT and first.step == 5 and torch.load(cut, weights_only=False)["step"] == 5
    with cut.with_suffix(".log.jsonl").open("a") as f:                # a row the checkpoint never saw
        f.write(json.dumps({"step": 6, "value_loss": -1}) + "\n")
    resumed = train_gciql(cfg, index_dataset, cut, seed=3, resume=True, progress=False)
    a, b = read_log(tmp_path / "whole.pt"), read_log(cut)
    assert [r["step"] for r in b] == list(range(1, 13))
    for ra, rb in zip(a, b):
        assert {k: v for k, v in ra.items() if k != "wall_time_s"} == {k: v for k, v in rb.items() if k != "wall_time_s"}
    for k, v in whole.nets.state_dict().items():
        assert torch.equal(v, resumed.nets.state_dict()[k]), k
    with pytest.raises(ValueError, match="--seed 3"):
        train_gciql(replace(cfg, steps=20), index_dataset, cut, seed=4, resume=True, progress=False)
    with pytest.raises(ValueError, match="other settings"):
        train_gciql(replace(cfg, alpha=0.5, steps=20), index_dataset, cut, seed=3, resume=True, progress=False)


def test_cli_trains_snapshots_and_the_evaluator_reads_gciql(index_dataset, tmp_path, capsys):
    from pad_mini.evaluate import evaluate

    out = tmp_path / "runs" / "gciql.pt"
    args = ["--method", "gciql", "--dataset", str(index_dataset), "--out", str(out), "--steps", "4",
            "--batch-size", "8", "--snapshot-every", "2"]
    assert baselines_main(args) == 0
    snaps = sorted(snapshot_dir(out).glob("*.pt"))
    assert [p.name for p in snaps] == ["step0000002.pt", "step0000004.pt"]
    ck, snap = torch.load(out, weights_only=False), torch.load(snaps[0], weights_only=False)
    assert ck["format"] == snap["format"] == "pad_mini/gciql-1" and ck["config"]["alpha"] == 1.0   # play's alpha
    assert snap["step"] == 2 and 0 < snap["wall_time_s"] <= ck["wall_time_s"] and "optimizer" not in snap
    assert {"step", "wall_time_s", "value_loss", "critic_loss", "actor_loss", "q_mean"} <= set(read_log(out)[-1])
    res = evaluate(snaps[0], episodes=2, tasks=[2], n_envs=2, progress=False)
    assert res["planner"] == {"gciql": True} and res["train_step"] == 2 and len(res["per_task"]["2"]["episodes"]) == 2
    assert evaluate(out, episodes=1, tasks=[2], progress=False)["train_step"] == 4
    with pytest.raises(ValueError, match="no plan settings"):
        evaluate(out, episodes=1, tasks=[2], progress=False, top_k=3)
    agent = load_gciql_agent(out)
    agent.reset(np.zeros((2, 28)))
    assert agent.act(np.full((2, 28), 50.0)).__abs__().max() <= 1.0   # clipped to the action box
    bad = np.zeros((2, 28))
    bad[1, 3], bad[0, 7] = np.nan, np.inf
    with pytest.raises(ValueError, match=r"observations has 2 non-finite entries .* at \(0, 7\), \(1, 3\)"):
        agent.act(bad)
    with pytest.raises(ValueError, match=r"goals has 1 non-finite"):
        agent.reset(bad[1:])
    assert baselines_main(args[:-2] + ["--steps", "6", "--resume"]) == 0   # extend a finished run
    assert torch.load(out, weights_only=False)["step"] == 6 and [r["step"] for r in read_log(out)] == [4, 6]   # rows at each end (log_every 1000)


def test_gcbc_ogbench_goals_cli_snapshots(index_dataset, tmp_path):
    out = tmp_path / "gcbc.pt"
    assert baselines_main(["--dataset", str(index_dataset), "--out", str(out), "--goals", "ogbench",
                           "--steps", "3", "--batch-size", "8", "--snapshot-every", "3"]) == 0
    ck = torch.load(out, weights_only=False)
    assert ck["config"]["goals"] == "ogbench" and ck["format"] == "pad_mini/gcbc-1"
    assert torch.load(snapshot_dir(out) / "step0000003.pt", weights_only=False)["step"] == 3


def test_a_time_budget_stops_the_run_with_a_snapshot_at_the_budget(index_dataset, tmp_path, monkeypatch):
    """--minutes: the run stops once its training time reaches the budget (here, a clock that moves
    a minute per update) and keeps a last snapshot there, between the regular ones."""
    import pad_mini.runner as runner

    clock = iter(range(0, 10**6, 60))
    monkeypatch.setattr(runner.time, "time", lambda: float(next(clock)))
    out = tmp_path / "gcbc.pt"
    assert baselines_main(["--dataset", str(index_dataset), "--out", str(out), "--steps", "100",
                           "--batch-size", "8", "--snapshot-every", "4", "--minutes", "5"]) == 0
    step = torch.load(out, weights_only=False)["step"]
    assert 0 < step < 100
    names = sorted(p.name for p in snapshot_dir(out).glob("*.pt"))
    assert names[-1] == f"step{step:07d}.pt" and all(int(n[4:11]) % 4 == 0 for n in names[:-1])


@pytest.mark.parametrize("flags, says", [
    (["--minutes", "0"], "--minutes must be positive"),
    (["--steps", "0"], "must be positive"),
    (["--batch-size", "-2"], "must be positive"),
    (["--lr", "0"], "lr must be positive"),
    (["--alpha", "-0.1"], "alpha must be a finite number >= 0"),
    (["--seed", "-1"], "--seed must lie in [0, 2**63)"),
    (["--seed", str(2**63)], "--seed must lie in [0, 2**63)"),
    (["--snapshot-every", "0"], "--snapshot-every must be a positive integer"),
    (["--goals", "ogbench"], "--goals chooses GCBC's goals"),
    (["--resume"], "nothing to resume"),
])
def test_cli_refuses_bad_settings_with_one_line_and_writes_nothing(flags, says, index_dataset, tmp_path, capsys):
    out = tmp_path / "x" / "run.pt"
    assert baselines_main(["--method", "gciql", "--dataset", str(index_dataset), "--out", str(out)] + flags) == 2
    err = [l for l in capsys.readouterr().err.splitlines() if l.strip()]
    assert len(err) == 1 and err[0].startswith("error: ") and says in err[0], err
    assert not (tmp_path / "x").exists()


def test_cli_refuses_bad_paths(index_dataset, tmp_path, capsys):
    def refused(dataset, out, says, extra=()):
        assert baselines_main(["--method", "gciql", "--dataset", str(dataset), "--out", str(out), *extra]) == 2
        err = [l for l in capsys.readouterr().err.splitlines() if l.strip()]
        assert len(err) == 1 and says in err[0], err

    refused(tmp_path / "none.npz", tmp_path / "a.pt", "not found", ["--alpha", "1"])
    text = tmp_path / "cube-single-play-v0.npz"
    text.write_text("not a dataset\n")
    refused(text, tmp_path / "a.pt", "is not a dataset file")
    refused(tmp_path / "other.npz", tmp_path / "a.pt", "no OGBench alpha")        # unknown name: --alpha
    afile = tmp_path / "file"
    afile.write_text("keep")
    refused(index_dataset, afile / "sub" / "run.pt", "which is a file, not a folder")
    refused(index_dataset, afile, "exists: pass --resume")
    nan = tmp_path / "nan" / "cube-single-noisy-v0.npz"
    nan.parent.mkdir()
    with np.load(index_dataset) as f:
        arrays = dict(f)
    arrays["observations"][10, 4] = np.nan
    np.savez(nan, **arrays)
    refused(nan, tmp_path / "a.pt", "observations has 1 non-finite entries (NaN or inf) at (10, 4)")
    assert afile.read_text() == "keep" and not (tmp_path / "a.pt").exists() and not (tmp_path / "a.log.jsonl").exists()
