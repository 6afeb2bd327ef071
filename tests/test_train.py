"""The pipeline: a short real training run learns; checkpoints round-trip and resume exactly."""
import json
from dataclasses import replace

import numpy as np
import pytest
import torch

from pad_mini.checkpoint import load_models, load_raw
from pad_mini.config import preset
from pad_mini.refine import refine
from pad_mini.relabel import corrupt
from pad_mini.train import encode_windows, finetune_idm, main, train


def test_a_few_hundred_steps_learn_to_denoise_and_rank(tiny_checkpoint):
    path, tr = tiny_checkpoint
    cfg, model, _, norm, _ = load_models(path)
    gen = torch.Generator().manual_seed(123)
    w = tr.sampler.sample(2048, gen)
    z_past, z_clean, goal, lam = encode_windows(model, norm, w, "cpu")
    z0, _ = corrupt(z_clean, gen)
    ref = refine(model, z0, z_past.detach(), goal, lam, cfg.train.refine_steps, create_graph=False)
    loss_refined = torch.nn.functional.smooth_l1_loss(ref.latents[-1], z_clean).item()
    loss_identity = torch.nn.functional.smooth_l1_loss(z0, z_clean).item()
    print(f"denoising loss {loss_refined:.4f} vs returning the corrupted input {loss_identity:.4f}")
    assert loss_refined < 0.8 * loss_identity
    with torch.no_grad():
        e_true = model.energy(z_clean, z_past, goal, lam)
        e_wrong = model.energy(z_clean.roll(1, dims=0), z_past, goal, lam)  # another window's future
    frac = (e_true < e_wrong).float().mean().item()
    print(f"true future ranked below a mismatched one in {frac:.0%} of windows")
    assert frac > 0.55  # an untrained model scores ~0.5; the paper-size model far more (README)


def test_log_file_has_the_promised_fields(tiny_checkpoint):
    path, _ = tiny_checkpoint
    rows = [json.loads(l) for l in path.with_suffix(".log.jsonl").read_text().splitlines()]
    pad = [r for r in rows if r["phase"] == "pad"]
    for key in ("loss_step1", "loss_step2", "energy_gap", "eta", "lr", "loss", "idm_loss", "wall_time_s"):
        assert key in pad[-1], key
    assert pad[-1]["step"] == 300 and any(r["phase"] == "idm" for r in rows)


def test_checkpoint_round_trip(tiny_checkpoint):
    path, tr = tiny_checkpoint
    cfg, model, idm, norm, ck = load_models(path)
    assert cfg == tr.cfg and ck["step"] == 300
    for (k, a), b in zip(model.state_dict().items(), tr.model.state_dict().values()):
        assert torch.equal(a, b), k
    assert torch.equal(norm.mean, tr.norm.mean)


def test_resume_gives_the_same_losses(small_dataset, tmp_path):
    cfg = preset("tiny")
    cfg = replace(cfg, train=replace(cfg.train, steps=40, log_every=10, idm_final_steps=10))
    a = train(cfg, small_dataset, tmp_path / "a.pt", progress=False)
    train(cfg, small_dataset, tmp_path / "b.pt", progress=False, stop_at=20)   # interrupted...
    b = train(cfg, small_dataset, tmp_path / "b.pt", progress=False, resume=True)  # ...and resumed
    la = [json.loads(l) for l in (tmp_path / "a.log.jsonl").read_text().splitlines()]
    lb = [json.loads(l) for l in (tmp_path / "b.log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in la] == [r["step"] for r in lb]
    for ra, rb in zip(la, lb):
        for k in ("loss", "loss_step1", "idm_loss"):
            if k in ra:
                assert ra[k] == rb[k], (ra["step"], k)
    for x, y in zip(a.model.parameters(), b.model.parameters()):
        assert torch.equal(x, y)


def test_resuming_on_another_split_warns_and_names_the_split(small_dataset, tmp_path, capsys):
    """A split regenerated on another kind of CPU holds other transitions: the run goes on, says so on
    stderr, and the new cycle's log row names the split it trained on."""
    from pad_mini.data import fingerprint, generate, load, save_atomic

    cfg = preset("tiny")
    cfg = replace(cfg, train=replace(cfg.train, steps=20, log_every=10, idm_final_steps=5))
    out = tmp_path / "run.pt"
    train(cfg, small_dataset, out, progress=False)
    first = fingerprint(load(small_dataset))
    assert torch.load(out, weights_only=False)["dataset_fingerprint"] == first
    longer = replace(cfg, train=replace(cfg.train, steps=30))
    train(longer, small_dataset, out, progress=False, resume=True)          # the same split: silent
    assert "warning" not in capsys.readouterr().err
    other = tmp_path / "other" / small_dataset.name
    other.parent.mkdir()
    arrays, _ = generate("play", episodes=6, seed=1, rows=400, progress=False)
    save_atomic(other, arrays)
    second = fingerprint(load(other))
    longest = replace(cfg, train=replace(cfg.train, steps=40))
    tr = train(longest, other, out, progress=False, resume=True)
    err = capsys.readouterr().err
    assert f"fingerprint {first}" in err and f"has {second}" in err and tr.step == 40
    rows = [json.loads(l) for l in out.with_suffix(".log.jsonl").read_text().splitlines()]
    assert [r["dataset_fingerprint"] for r in rows if r["phase"] == "extend"] == [first, second]
    assert torch.load(out, weights_only=False)["dataset_fingerprint"] == second


def test_existing_checkpoint_is_never_overwritten(tiny_checkpoint, small_dataset, capsys):
    path, _ = tiny_checkpoint
    before = path.read_bytes()
    assert main(["--dataset", str(small_dataset), "--preset", "tiny", "--steps", "5", "--out", str(path)]) == 2
    assert "--resume" in capsys.readouterr().err
    assert path.read_bytes() == before


def test_resuming_a_finished_run_leaves_its_file_as_it_was(tiny_checkpoint, small_dataset, tmp_path, capsys):
    """A resume script reruns finished stages (data/logs/strides_noisy_twelfth.sh): nothing to do, nothing written."""
    src, _ = tiny_checkpoint
    path = tmp_path / "done.pt"
    path.write_bytes(src.read_bytes())
    cfg = replace(preset("tiny"), train=replace(preset("tiny").train, steps=300))  # the fixture's run, finished
    tr = train(cfg, small_dataset, path, progress=False, resume=True)
    assert tr.step == 300 and path.read_bytes() == src.read_bytes()
    # the CLI says so, instead of "saved" (logs/wide_noisy_sixteenth.out said "saved" of a file it had not written)
    assert main(["--dataset", str(small_dataset), "--preset", "tiny", "--steps", "300", "--out", str(path),
                 "--resume"]) == 0
    assert "nothing left to train: unchanged" in capsys.readouterr().out and path.read_bytes() == src.read_bytes()


def test_bad_inputs_give_clear_errors(tiny_checkpoint, small_dataset, tmp_path, capsys):
    path, _ = tiny_checkpoint
    # a dataset of another dimension
    bad = tmp_path / "other.npz"
    np.savez(bad, observations=np.zeros((50, 30), np.float32), actions=np.zeros((50, 5), np.float32),
             terminals=np.zeros(50))
    assert main(["--dataset", str(bad), "--preset", "tiny", "--out", str(tmp_path / "x.pt")]) == 2
    assert "expected (N, 28)" in capsys.readouterr().err
    # resuming a checkpoint with another preset
    copy = tmp_path / "copy.pt"
    copy.write_bytes(path.read_bytes())
    assert main(["--dataset", str(small_dataset), "--preset", "cpu", "--out", str(copy), "--resume"]) == 2
    assert "preset 'tiny'" in capsys.readouterr().err
    # a schedule that would rise
    assert main(["--dataset", str(small_dataset), "--preset", "tiny", "--lr", "1e-4", "--lr-min", "1e-3",
                 "--out", str(tmp_path / "y.pt")]) == 2
    assert "--lr-min 0.001 is above" in capsys.readouterr().err and not (tmp_path / "y.pt").exists()
    # a truncated checkpoint
    trunc = tmp_path / "trunc.pt"
    trunc.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(ValueError, match="truncated"):
        load_raw(trunc)
    torch.save({"weights": 1}, tmp_path / "foreign.pt")
    with pytest.raises(ValueError, match="not a pad_mini checkpoint"):
        load_raw(tmp_path / "foreign.pt")


def test_nan_loss_stops_with_the_step_and_keeps_the_checkpoint(small_dataset, tmp_path):
    from pad_mini.train import Trainer

    cfg = preset("tiny")
    cfg = replace(cfg, train=replace(cfg.train, steps=10))
    tr = Trainer(cfg, small_dataset, tmp_path / "n.pt")
    tr.run(stop_at=5, progress=False)
    before = (tmp_path / "n.pt").read_bytes()
    with torch.no_grad():  # a NaN in the projector makes the refined latents, hence the loss, NaN
        tr.model.projector.net[-1].bias.fill_(float("nan"))
    with pytest.raises(FloatingPointError, match="step 6"):
        tr.run(progress=False)
    assert (tmp_path / "n.pt").read_bytes() == before


def _log(path):
    return [json.loads(l) for l in path.with_suffix(".log.jsonl").read_text().splitlines()]


def test_a_finished_run_extends_with_a_second_cosine_cycle(small_dataset, tmp_path):
    """--resume --steps N past the end: a warm restart to lr_min over the added steps, g fine-tuned again."""
    cfg = preset("tiny")
    cfg = replace(cfg, train=replace(cfg.train, steps=20, log_every=10, idm_final_steps=10))
    out = tmp_path / "run.pt"
    train(cfg, small_dataset, out, progress=False)
    longer = replace(cfg, train=replace(cfg.train, steps=40, lr=5e-4, lr_min=2e-5))  # --lr-min
    tr = train(longer, small_dataset, out, progress=False, resume=True)
    assert tr.step == 40 and tr.idm_step == 10
    rows = _log(out)
    ext = [r for r in rows if r["phase"] == "extend"]
    assert len(ext) == 1 and ext[0]["step"] == 20 and ext[0]["to_steps"] == 40
    pad = [r for r in rows if r["phase"] == "pad"]
    assert [r["step"] for r in pad] == [10, 20, 30, 40]
    assert pad[2]["lr"] < 5e-4 and abs(pad[3]["lr"] - 2e-5) < 1e-9   # the new cycle ends at its own lr_min
    assert pad[1]["lr"] == pytest.approx(cfg.train.lr_min)       # the first cycle had ended
    idm = [r for r in rows if r["phase"] == "idm"]
    assert sorted({r["after_step"] for r in idm}) == [20, 40]     # both fine-tunes are in the log


def test_a_new_seed_replicates_a_cycle_and_is_refused_mid_cycle(small_dataset, tmp_path):
    """--resume --steps N --seed S: the same state, the new cycle's windows drawn anew (a replicate)."""
    import shutil

    cfg = preset("tiny")
    cfg = replace(cfg, train=replace(cfg.train, steps=20, log_every=10, idm_final_steps=10))
    src = tmp_path / "src.pt"
    train(cfg, small_dataset, src, progress=False)
    longer = replace(cfg, train=replace(cfg.train, steps=40))
    runs = {}
    for name, seed in (("same", None), ("same0", 0), ("other", 1)):
        out = tmp_path / f"{name}.pt"
        shutil.copyfile(src, out)
        shutil.copyfile(src.with_suffix(".log.jsonl"), out.with_suffix(".log.jsonl"))
        runs[name] = train(longer, small_dataset, out, seed=seed, progress=False, resume=True)
    loss = {k: [r["loss"] for r in _log(tmp_path / f"{k}.pt") if r["phase"] == "pad"] for k in runs}
    assert loss["same"] == loss["same0"]                  # no --seed = the checkpoint's seed
    assert loss["other"][:2] == loss["same"][:2]          # the first cycle is shared...
    assert loss["other"][2:] != loss["same"][2:]          # ...the new one draws other windows
    assert [r["seed"] for r in _log(tmp_path / "other.pt") if r["phase"] == "extend"] == [1]
    assert runs["other"].seed == 1 and torch.load(tmp_path / "other.pt", weights_only=False)["seed"] == 1
    # a different seed in the middle of a cycle would mix two draws: refused, the file untouched
    part = tmp_path / "part.pt"
    train(cfg, small_dataset, part, progress=False, stop_at=10)
    before, log_before = part.read_bytes(), part.with_suffix(".log.jsonl").read_bytes()
    with pytest.raises(ValueError, match="trained with seed 0"):
        train(cfg, small_dataset, part, seed=3, progress=False, resume=True)
    assert part.read_bytes() == before and part.with_suffix(".log.jsonl").read_bytes() == log_before


def test_idm_finetune_on_refined_latents(tiny_checkpoint, small_dataset, tmp_path):
    """g fine-tuned on plans refined from noise, into a new file; f, E, p untouched, source kept."""
    src, _ = tiny_checkpoint
    before = src.read_bytes()
    out = tmp_path / "refined.pt"
    tr = finetune_idm(src, small_dataset, out, latents="refined", steps=20, progress=False)
    assert src.read_bytes() == before
    _, model_a, idm_a, _, _ = load_models(src)
    cfg, model_b, idm_b, _, _ = load_models(out)
    assert cfg.train.idm_latents == "refined" and tr.idm_step == 20
    for a, b in zip(model_a.parameters(), model_b.parameters()):
        assert torch.equal(a, b)
    assert any(not torch.equal(a, b) for a, b in zip(idm_a.parameters(), idm_b.parameters()))
    assert any(r["phase"] == "idm" and r["after_step"] == 300 and r["step"] == 20 for r in _log(out))
    with pytest.raises(FileExistsError):
        finetune_idm(src, small_dataset, out, steps=5, progress=False)


def _two_tiny_runs_and_their_average(dataset, tmp_path):
    """Two 20-update tiny runs (seeds 0, 1) and their `checkpoint average` -> (cfg, a, b, soup)."""
    from pad_mini.checkpoint import average_weights

    cfg = preset("tiny")
    cfg = replace(cfg, train=replace(cfg.train, steps=20, log_every=10, idm_final_steps=10))
    a, b, soup = tmp_path / "a.pt", tmp_path / "b.pt", tmp_path / "soup.pt"
    train(cfg, dataset, a, seed=0, progress=False)
    train(cfg, dataset, b, seed=1, progress=False)
    average_weights([a, b], soup)
    return cfg, a, b, soup


def test_idm_finetune_from_an_average(small_dataset, tmp_path):
    """g fine-tuned on a `checkpoint average`: f, E, p stay the average's, g moves, the source is kept,
    and the result is still an average (it plans, it cannot be resumed)."""
    cfg, a, b, soup = _two_tiny_runs_and_their_average(small_dataset, tmp_path)
    before = soup.read_bytes()
    out = tmp_path / "soup-idmref.pt"
    tr = finetune_idm(soup, small_dataset, out, latents="refined", steps=5, progress=False)
    assert soup.read_bytes() == before and tr.idm_step == 5
    s, o = load_raw(soup), load_raw(out)
    assert o["averaged_from"] == s["averaged_from"] and o["wall_time_s"] > s["wall_time_s"]
    assert all(torch.equal(s["model"][k], o["model"][k]) for k in s["model"])
    assert any(not torch.equal(s["idm"][k], o["idm"][k]) for k in s["idm"])
    written = out.read_bytes()
    with pytest.raises(ValueError, match="is an average of 2"):
        train(replace(cfg, train=replace(cfg.train, steps=30)), small_dataset, out, progress=False, resume=True)
    assert out.read_bytes() == written


def test_l1_inverse_dynamics_fits_the_median_action():
    """idm_loss='l1' fits the median of the recorded actions, so 10 % random actions barely move it;
    'mse' fits their mean. One latent pair, many recorded actions: the clean action 0.8 with 10 %
    replaced by uniform draws in [-1, 1] (the noisy dataset's recipe)."""
    from pad_mini.config import ModelConfig
    from pad_mini.model import InverseDynamics
    from pad_mini.train import idm_loss

    torch.manual_seed(0)
    mc = ModelConfig(latent_dim=4, idm_hidden=16, stride=1, action_dim=1, horizon=1)
    z_past, z_clean = torch.zeros(512, 1, 4), torch.ones(512, 1, 4)          # (B, 1, D)
    actions = torch.full((512, 1, 1, 1), 0.8)                                # (B, H, s, A)
    rand = torch.rand(512) < 0.1
    actions[rand, 0, 0, 0] = torch.rand(int(rand.sum())) * 2 - 1
    fits = {}
    for kind in ("mse", "l1"):
        idm = InverseDynamics(mc)
        opt = torch.optim.Adam(idm.parameters(), lr=1e-2)
        for _ in range(400):
            opt.zero_grad()
            idm_loss(idm, z_past, z_clean, actions, kind).backward()
            opt.step()
        fits[kind] = idm(z_past[0, -1], z_clean[0, 0]).item()
    assert abs(fits["l1"] - 0.8) < 0.02                                      # the median: the clean action
    assert abs(fits["mse"] - actions.mean().item()) < 0.02 and fits["mse"] < 0.78
    with pytest.raises(ValueError, match="idm_loss"):
        idm_loss(idm, z_past, z_clean, actions, "huber")


def test_idm_finetune_with_l1_loss_is_recorded(tiny_checkpoint, small_dataset, tmp_path):
    src, _ = tiny_checkpoint
    out = tmp_path / "l1.pt"
    finetune_idm(src, small_dataset, out, latents="encoded", steps=5, progress=False, loss="l1")
    cfg, *_ = load_models(out)
    assert cfg.train.idm_loss == "l1" and cfg.train.idm_latents == "encoded"
    with pytest.raises(ValueError, match="idm_loss"):
        finetune_idm(src, small_dataset, tmp_path / "bad.pt", steps=5, progress=False, loss="huber")
    assert not (tmp_path / "bad.pt").exists()


class _ReadsSecondInput(torch.nn.Module):
    """A stand-in for g that returns its second input: shows which planned latent g is given."""

    def __init__(self, gap: int):
        super().__init__()
        self.gap = gap

    def forward(self, z_t, z_next):
        return z_next[..., None, :1]                                         # (..., s=1, A=1)


@pytest.mark.parametrize("gap", [1, 3])
def test_idm_gap_pairs_z_t_with_the_latent_gap_ahead(gap):
    """g(z_t, z_{t+gap}) is trained on the s actions right after z_t, and decodes them from the plan
    latent gap-1 (the plan starts at z_{t+1}): training and planning read the same pair."""
    from pad_mini.planner import Planner
    from pad_mini.train import idm_loss

    H = 6
    z = torch.arange(H + 1, dtype=torch.float32)[None, :, None]              # (1, H+1, 1): z_t = t
    actions = (torch.arange(H, dtype=torch.float32) + gap)[None, :, None, None]  # after z_j: the index j+gap
    g = _ReadsSecondInput(gap)
    assert idm_loss(g, z[:, :1], z[:, 1:], actions).item() == 0.0            # every pair matched
    wrong = _ReadsSecondInput(gap)
    wrong.gap = gap + 1
    assert idm_loss(wrong, z[:, :1], z[:, 1:], actions).item() > 0.5
    planner = Planner.__new__(Planner)
    planner.idm = g
    a = planner.decode(z[:, 0], z[:, 1:], n=2)                               # (1, 2*s, A)
    assert a.flatten().tolist() == [min(gap, 1.0), min(gap + 1, 1.0)]        # clipped to [-1, 1]
    assert torch.equal(planner.decode(z[:, 0] / 10, z[:, 1:] / 10, n=1).flatten(), torch.tensor([gap / 10]))


def test_idm_finetune_with_another_gap_trains_a_fresh_g(tiny_checkpoint, small_dataset, tmp_path):
    """--idm-gap k: a new g on (z_t, z_{t+k}) into a new file; f, E, p and the source untouched;
    the agent plans with it; a gap outside [1, H] is refused before anything is written."""
    from pad_mini.agent import load_batch_agent

    src, _ = tiny_checkpoint
    before = src.read_bytes()
    out = tmp_path / "gap2.pt"
    finetune_idm(src, small_dataset, out, latents="encoded", steps=10, progress=False, gap=2)
    assert src.read_bytes() == before
    cfg_a, model_a, _, _, _ = load_models(src)
    cfg, model_b, idm_b, _, _ = load_models(out)
    assert cfg.model.idm_gap == 2 and idm_b.gap == 2 and cfg_a.model.idm_gap == 1
    for a, b in zip(model_a.parameters(), model_b.parameters()):
        assert torch.equal(a, b)
    assert any(r["phase"] == "idm_reset" and r["idm_gap"] == 2 for r in _log(out))
    agent = load_batch_agent(out, num_candidates=4)
    obs = np.zeros((2, cfg.model.obs_dim), np.float32)
    agent.reset(obs)
    assert agent.act(obs).shape == (2, cfg.model.action_dim)
    for bad in (0, cfg.model.horizon + 1):
        with pytest.raises(ValueError, match="idm-gap"):
            finetune_idm(src, small_dataset, tmp_path / "bad.pt", steps=5, progress=False, gap=bad)
        assert not (tmp_path / "bad.pt").exists() and not (tmp_path / "bad.log.jsonl").exists()


def test_a_checkpoint_from_before_a_new_config_field_still_resumes(tiny_checkpoint, small_dataset, tmp_path):
    """Checkpoints written before ``idm_gap`` existed lack it: they load and resume with its default."""
    src, _ = tiny_checkpoint
    ck = load_raw(src)
    del ck["config"]["model"]["idm_gap"]
    old = tmp_path / "old.pt"
    torch.save(ck, old)
    cfg, *_ = load_models(old)
    assert cfg.model.idm_gap == 1
    cfg = replace(cfg, train=replace(cfg.train, steps=ck["step"] + 5, idm_final_steps=0))
    tr = train(cfg, small_dataset, old, progress=False, resume=True)
    assert tr.step == ck["step"] + 5


def test_first_weight_weighs_the_first_future_latent(capsys):
    """first_weight=1 is the paper's plain smooth-L1 mean; w > 1 moves the loss toward position 1."""
    from pad_mini.train import latent_loss

    z_clean = torch.zeros(2, 4, 3)                                           # (B, H, D)
    z = torch.zeros(2, 4, 3)
    z[:, 0] = 0.5                                                            # error only at the first latent
    plain = torch.nn.functional.smooth_l1_loss(z, z_clean)
    assert torch.allclose(latent_loss(z, z_clean), plain)
    assert torch.allclose(latent_loss(z, z_clean, first_weight=1.0 + 1e-12), plain)
    per_pos_first = 0.5 * 0.5 ** 2                                           # smooth-L1 below beta=1
    assert torch.allclose(latent_loss(z, z_clean, first_weight=5.0), torch.tensor(5 * per_pos_first / 8))
    assert main(["--dataset", "x.npz", "--out", "y.pt", "--first-weight", "0"]) == 2
    assert "--first-weight 0 must be positive" in capsys.readouterr().err


def test_goal_weight_weighs_each_windows_goal_latent(small_dataset, capsys):
    """goal_weight w weighs, per window, the latent at its goal's position (G - 1, Sec. 4.3) w times
    each other one; the position pad_loss gives is where the sampler put the goal state."""
    from pad_mini.relabel import goal_index
    from pad_mini.train import latent_loss

    z_clean = torch.zeros(2, 4, 3)                                           # (B, H, D)
    z = torch.zeros(2, 4, 3)
    z[0, 2] = 0.5                                                            # window 0: error at position 2
    z[1, 1] = 0.5                                                            # window 1: error at position 1
    per = 0.5 * 0.5 ** 2                                                     # smooth-L1 below beta=1, per (b, h)
    plain = torch.nn.functional.smooth_l1_loss(z, z_clean)
    assert torch.allclose(latent_loss(z, z_clean, goal_weight=1.0, goal_pos=torch.tensor([2, 3])), plain)
    # window 0's goal at its error (weight 5), window 1's elsewhere: (5 per + per) / (2 * (5 + 3))
    assert torch.allclose(latent_loss(z, z_clean, goal_weight=5.0, goal_pos=torch.tensor([2, 3])),
                          torch.tensor(6 * per / 16))
    # with first_weight 4 too: both windows' errors sit on their goal latents, weights 4 + 5 + 1 + 1 each
    assert torch.allclose(latent_loss(z, z_clean, first_weight=4.0, goal_weight=5.0, goal_pos=torch.tensor([2, 1])),
                          torch.tensor(10 * per / (2 * (4 + 5 + 2))))
    with pytest.raises(ValueError, match="goal_pos"):
        latent_loss(z, z_clean, goal_weight=5.0)
    from pad_mini import data as data_mod
    from pad_mini.relabel import WindowSampler

    cfg = preset("tiny")
    ds = data_mod.load(small_dataset)
    sampler = WindowSampler(ds["observations"], ds["actions"], data_mod.episode_bounds(ds), cfg.model)
    w = sampler.sample(64, torch.Generator().manual_seed(0))
    pos = goal_index(w.lam, cfg.model.goal_lo, cfg.model.horizon) - 1        # (B,) as pad_loss computes it
    assert torch.equal(w.future[torch.arange(64), pos], w.goal)
    assert main(["--dataset", "x.npz", "--out", "y.pt", "--goal-weight", "-1"]) == 2
    assert "--goal-weight -1 must be positive" in capsys.readouterr().err


def test_a_run_mid_cycle_keeps_its_first_weight(small_dataset, tmp_path):
    """Resuming a stopped run with another --first-weight is refused before anything is written."""
    cfg = preset("tiny")
    cfg = replace(cfg, train=replace(cfg.train, steps=20, log_every=10, idm_final_steps=0, first_weight=4.0))
    part = tmp_path / "w4.pt"
    train(cfg, small_dataset, part, seed=0, progress=False, stop_at=10)
    before, log_before = part.read_bytes(), part.with_suffix(".log.jsonl").read_bytes()
    plain = replace(cfg, train=replace(cfg.train, first_weight=1.0))
    with pytest.raises(ValueError, match="first-weight 4"):
        train(plain, small_dataset, part, progress=False, resume=True)
    assert part.read_bytes() == before and part.with_suffix(".log.jsonl").read_bytes() == log_before
    tr = train(cfg, small_dataset, part, progress=False, resume=True)
    assert tr.step == 20


def _finished_and_stopped(small_dataset, tmp_path):
    """The tiny preset, 20 steps: one run finished (run.pt) and one stopped mid-cycle at 10 (part.pt),
    with part's bytes and log as they were: (cfg, out, part, before, log_before)."""
    cfg = preset("tiny")
    cfg = replace(cfg, train=replace(cfg.train, steps=20, log_every=10, idm_final_steps=0))
    out = tmp_path / "run.pt"
    train(cfg, small_dataset, out, progress=False)
    part = tmp_path / "part.pt"
    train(cfg, small_dataset, part, progress=False, stop_at=10)
    return cfg, out, part, part.read_bytes(), part.with_suffix(".log.jsonl").read_bytes()


def test_a_new_cycle_can_train_with_more_refinement_steps(small_dataset, tmp_path, capsys):
    """--resume --steps N --refine-steps 4: the new cycle's loss sums 4 steps (Alg. 1), the plan setting
    follows (Sec. 5); another T mid-cycle is refused before anything is written; T < 1 is an error."""
    cfg, out, part, before, log_before = _finished_and_stopped(small_dataset, tmp_path)
    t4 = replace(cfg, train=replace(cfg.train, refine_steps=4))
    with pytest.raises(ValueError, match="refine-steps 2"):
        train(t4, small_dataset, part, progress=False, resume=True)
    assert part.read_bytes() == before and part.with_suffix(".log.jsonl").read_bytes() == log_before
    assert main(["--dataset", str(small_dataset), "--preset", "tiny", "--steps", "40", "--resume",
                 "--refine-steps", "4", "--out", str(out)]) == 0
    ck = torch.load(out, weights_only=False)
    assert ck["config"]["train"]["refine_steps"] == 4 and ck["config"]["plan"]["refine_steps"] == 4
    pad = [r for r in _log(out) if r["phase"] == "pad"]
    assert "loss_step3" not in pad[1] and "loss_step4" in pad[2]     # T=2 in the first cycle, 4 in the new one
    assert [r["refine_steps"] for r in _log(out) if r["phase"] == "extend"] == [4]
    capsys.readouterr()
    assert main(["--dataset", "x.npz", "--out", "y.pt", "--refine-steps", "0"]) == 2
    assert "--refine-steps 0 must be at least 1" in capsys.readouterr().err


def test_a_new_cycle_can_name_nearer_goals(small_dataset, tmp_path, capsys):
    """--goal-min 1 (a deviation): windows name goals from one latent ahead (G in [P_max, H] in the
    paper, Sec. 4.3), and lambda's steps follow; it can start only a new cycle, extended or
    --init-from (a run mid-cycle keeps its own, refused before anything is written; P_max spelled
    out is the same range), and a value outside [1, H] is an error."""
    from pad_mini import analysis as an
    from pad_mini import data as data_mod
    from pad_mini.relabel import WindowSampler, goal_index

    cfg = preset("tiny")                                                       # P_max 2, H 8, stride 2
    near = replace(cfg.model, goal_min=1)
    ds = data_mod.load(small_dataset)
    sampler = WindowSampler(ds["observations"], ds["actions"], data_mod.episode_bounds(ds), near)
    w = sampler.sample(2000, torch.Generator().manual_seed(0))
    G = goal_index(w.lam, near.goal_lo, near.horizon)                          # (B,)
    assert G.min() == 1 and G.max() == near.horizon and (G < cfg.model.max_past).any()
    assert torch.equal(w.future[torch.arange(2000), G - 1], w.goal)            # the goal state is G latents ahead
    assert an.lambda_to_steps(0.0, near) == near.stride and an.lambda_to_steps(0.0, cfg.model) == 2 * cfg.model.stride
    cfg, out, part, before, log_before = _finished_and_stopped(small_dataset, tmp_path)
    with pytest.raises(ValueError, match="mid-cycle with --goal-min 2"):
        train(replace(cfg, model=near), small_dataset, part, progress=False, resume=True)
    assert part.read_bytes() == before and part.with_suffix(".log.jsonl").read_bytes() == log_before
    same = replace(cfg, model=replace(cfg.model, goal_min=cfg.model.max_past))  # the paper's range, spelled out
    assert train(same, small_dataset, part, progress=False, resume=True).step == 20
    assert main(["--dataset", str(small_dataset), "--preset", "tiny", "--steps", "30", "--init-from", str(part),
                 "--goal-min", "1", "--out", str(tmp_path / "near.pt")]) == 0      # a new run from its weights
    assert main(["--dataset", str(small_dataset), "--preset", "tiny", "--steps", "40", "--resume",
                 "--goal-min", "1", "--out", str(out)]) == 0
    ck = torch.load(out, weights_only=False)
    assert ck["config"]["model"]["goal_min"] == 1 and ck["step"] == 40
    assert [r["goal_lo"] for r in _log(out) if r["phase"] == "extend"] == [1]
    capsys.readouterr()
    assert main(["--dataset", "x.npz", "--preset", "tiny", "--out", "y.pt", "--goal-min", "0"]) == 2
    assert "--goal-min 0 must be in [1, H=8]" in capsys.readouterr().err


def test_a_new_run_starts_from_an_average_of_siblings(small_dataset, tmp_path, capsys):
    """--init-from SOUP: the soup's weights, fresh optimizers, one cycle from its step; the sources untouched."""
    cfg, a, b, soup = _two_tiny_runs_and_their_average(small_dataset, tmp_path)
    before = {p: p.read_bytes() for p in (a, b, soup)}
    out = tmp_path / "tuned.pt"
    cycle = replace(cfg, train=replace(cfg.train, steps=30, lr=2e-4, lr_min=2e-5))
    tr = train(cycle, small_dataset, out, seed=3, progress=False, init_from=soup)
    assert tr.step == 30 and tr.idm_step == 10
    rows = _log(out)
    start = [r for r in rows if r["phase"] == "init_from"]
    assert len(start) == 1 and start[0]["step"] == 20 and start[0]["source"] == str(soup)
    assert [s["path"] for s in start[0]["averaged_from"]] == [str(a), str(b)]
    pad = [r for r in rows if r["phase"] == "pad"]
    assert [r["step"] for r in pad] == [30] and pad[0]["lr"] == pytest.approx(2e-5)
    assert load_raw(out)["wall_time_s"] > load_raw(soup)["wall_time_s"]   # the soup's training time carried on
    assert all(p.read_bytes() == before[p] for p in before)
    # the soup's weights are where the new run started: 0 steps of training reproduce them
    same = replace(cfg, train=replace(cfg.train, steps=21, lr=1e-12, lr_min=1e-12, idm_final_steps=0))
    z = train(same, small_dataset, tmp_path / "zero.pt", progress=False, init_from=soup).model.state_dict()
    src = load_raw(soup)["model"]
    assert all(torch.allclose(z[k].float(), src[k].float(), atol=1e-6) for k in src)
    for argv, msg in (([], "must be above it"), (["--resume"], "not both")):
        code = main(["--dataset", str(small_dataset), "--preset", "tiny", "--steps", "20", "--init-from",
                     str(soup), "--out", str(tmp_path / "bad.pt"), *argv])
        assert code == 2 and msg in capsys.readouterr().err
    assert not (tmp_path / "bad.pt").exists()


def test_conv_strides_flag_trains_and_must_match_on_resume(small_dataset, tmp_path, capsys):
    """--conv-strides S1 S2 sets E's temporal strides; resuming without them is refused, file kept."""
    out = tmp_path / "s21.pt"
    base = ["--dataset", str(small_dataset), "--preset", "tiny", "--out", str(out)]
    assert main(base + ["--steps", "10", "--conv-strides", "2", "1"]) == 0
    assert tuple(load_raw(out)["config"]["model"]["conv_strides"]) == (2, 1)
    written = out.read_bytes()
    assert main(base + ["--steps", "20", "--resume"]) == 2
    assert "another model config" in capsys.readouterr().err and out.read_bytes() == written
    assert main(base + ["--steps", "20", "--resume", "--conv-strides", "2", "1"]) == 0
    assert load_raw(out)["step"] == 20
    assert main(["--dataset", str(small_dataset), "--preset", "tiny", "--out", str(tmp_path / "bad.pt"),
                 "--conv-strides", "0", "1"]) == 2
    assert "must be positive" in capsys.readouterr().err and not (tmp_path / "bad.pt").exists()
