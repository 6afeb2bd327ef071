"""The pipeline: a short real training run learns; checkpoints round-trip and resume exactly."""
import json
from dataclasses import replace

import numpy as np
import pytest
import torch

from pad_mini.checkpoint import config_of, load_models, load_raw
from pad_mini.config import Phase, one_phase, preset
from pad_mini.refine import refine
from pad_mini.relabel import corrupt
from pad_mini.loss import encode_windows
from pad_mini.train import train
from pad_mini.train_cli import main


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
    """A staged run (two phases, the second with its own weights and goals) stopped inside its
    second phase and resumed gives the uninterrupted run's losses and weights; a plan setting
    changed in between is stored (it does not change training)."""
    cfg = preset("tiny")
    phases = (Phase(15, 1e-3, 1e-4), Phase(25, 5e-4, 5e-5, first_weight=4.0, goal_weight=3.0, goal_min=1))
    cfg = replace(cfg, train=replace(cfg.train, log_every=5, idm_final_steps=10, phases=phases))
    a = train(cfg, small_dataset, tmp_path / "a.pt", progress=False)
    train(cfg, small_dataset, tmp_path / "b.pt", progress=False, stop_at=20)   # interrupted...
    replanned = replace(cfg, plan=replace(cfg.plan, refine_steps=3))
    b = train(replanned, small_dataset, tmp_path / "b.pt", progress=False, resume=True)  # ...and resumed
    assert config_of(load_raw(tmp_path / "b.pt")).plan == replanned.plan
    la = [json.loads(l) for l in (tmp_path / "a.log.jsonl").read_text().splitlines()]
    lb = [json.loads(l) for l in (tmp_path / "b.log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in la] == [r["step"] for r in lb]
    for ra, rb in zip(la, lb):
        for k in ("loss", "loss_step1", "idm_loss"):
            if k in ra:
                assert ra[k] == rb[k], (ra["step"], k)
    for x, y in zip(a.model.parameters(), b.model.parameters()):
        assert torch.equal(x, y)
    lr = {r["step"]: r["lr"] for r in la if r["phase"] == "pad"}
    assert lr[5] < 1e-3 and lr[15] == pytest.approx(1e-4, rel=0.1) and lr[20] > lr[15]   # restart at 15


def test_phases_set_the_schedule_the_weights_and_the_goal_range():
    """Cosine per phase, restarted at each phase's own peak; a phase's goal_min reaches the sampler."""
    cfg = preset("cpu-noisy").train
    starts = np.cumsum([0] + [p.steps for p in cfg.phases])[:-1]
    for ph, s0 in zip(cfg.phases, starts):
        assert cfg.lr_at(int(s0)) == pytest.approx(ph.lr)
        assert cfg.lr_at(int(s0) + ph.steps // 2) == pytest.approx((ph.lr + ph.lr_min) / 2)
        assert cfg.phase_at(int(s0))[0] is ph
    assert cfg.steps == 36_000 and cfg.phase_at(35_999)[0].goal_min == 1
    assert preset("paper").train.phases == (Phase(200_000, 3e-4, 3e-5),)     # App. B: one cosine
    with pytest.raises(ValueError, match="beyond the horizon"):
        c = preset("tiny")
        replace(c, train=replace(c.train, phases=(Phase(5, 1e-3, 1e-4, goal_min=99),)))


def test_sampler_draws_goals_from_the_phase_goal_range(small_dataset):
    from pad_mini import data as data_mod
    from pad_mini.relabel import WindowSampler, goal_index

    cfg = preset("tiny").model
    ds = data_mod.load(small_dataset)
    sampler = WindowSampler(ds["observations"], ds["actions"], data_mod.episode_bounds(ds), cfg)
    gen = torch.Generator().manual_seed(0)
    for goal_min, lo in ((1, 1), (None, cfg.max_past)):
        w = sampler.sample(2000, gen, goal_min)
        G = goal_index(w.lam, lo, cfg.horizon)                                  # (B,) latents ahead
        assert torch.equal(w.G, G) and int(G.min()) == lo and int(G.max()) == cfg.horizon
        assert torch.equal(w.goal, torch.as_tensor(ds["observations"])[w.index + G * cfg.stride])



def test_existing_checkpoint_is_never_overwritten(tiny_checkpoint, small_dataset, capsys):
    path, _ = tiny_checkpoint
    before = path.read_bytes()
    assert main(["--dataset", str(small_dataset), "--preset", "tiny", "--steps", "5", "--out", str(path)]) == 2
    assert "--resume" in capsys.readouterr().err
    assert path.read_bytes() == before



def test_nan_loss_stops_with_the_step_and_keeps_the_checkpoint(small_dataset, tmp_path):
    from pad_mini.train import Trainer

    cfg = preset("tiny")
    cfg = replace(cfg, train=one_phase(cfg.train, steps=10))
    tr = Trainer(cfg, small_dataset, tmp_path / "n.pt")
    tr.run(stop_at=5, progress=False)
    before = (tmp_path / "n.pt").read_bytes()
    with torch.no_grad():  # a NaN in the projector makes the refined latents, hence the loss, NaN
        tr.model.projector.net[-1].bias.fill_(float("nan"))
    with pytest.raises(FloatingPointError, match="step 6"):
        tr.run(progress=False)
    assert (tmp_path / "n.pt").read_bytes() == before



def test_first_weight_weighs_the_first_future_latent(capsys):
    """first_weight=1 is the paper's plain smooth-L1 mean; w > 1 moves the loss toward position 1."""
    from pad_mini.loss import latent_loss

    z_clean = torch.zeros(2, 4, 3)                                           # (B, H, D)
    z = torch.zeros(2, 4, 3)
    z[:, 0] = 0.5                                                            # error only at the first latent
    plain = torch.nn.functional.smooth_l1_loss(z, z_clean)
    assert torch.allclose(latent_loss(z, z_clean), plain)
    assert torch.allclose(latent_loss(z, z_clean, first_weight=1.0 + 1e-12), plain)
    per_pos_first = 0.5 * 0.5 ** 2                                           # smooth-L1 below beta=1
    assert torch.allclose(latent_loss(z, z_clean, first_weight=5.0), torch.tensor(5 * per_pos_first / 8))
    with pytest.raises(ValueError, match="loss weights must be positive"):
        Phase(10, 1e-3, 1e-4, first_weight=0.0)



def test_goal_weight_weighs_each_windows_goal_latent(small_dataset, capsys):
    """goal_weight w weighs, per window, the latent at its goal's position (G - 1, Sec. 4.3) w times
    each other one; the position pad_loss gives is where the sampler put the goal state."""
    from pad_mini.relabel import goal_index
    from pad_mini.loss import latent_loss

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
    from pad_mini import data as data_mod
    from pad_mini.relabel import WindowSampler, goal_index

    cfg = preset("tiny")
    ds = data_mod.load(small_dataset)
    sampler = WindowSampler(ds["observations"], ds["actions"], data_mod.episode_bounds(ds), cfg.model)
    w = sampler.sample(64, torch.Generator().manual_seed(0))
    pos = w.G - 1                                                            # (B,) as pad_loss reads it
    assert torch.equal(pos + 1, goal_index(w.lam, cfg.model.max_past, cfg.model.horizon))
    assert torch.equal(w.future[torch.arange(64), pos], w.goal)
    with pytest.raises(ValueError, match="loss weights must be positive"):
        Phase(10, 1e-3, 1e-4, goal_weight=-1.0)



def test_resume_refuses_other_settings_a_weights_only_file_and_another_split(tiny_checkpoint, small_dataset,
                                                                           tmp_path, capsys):
    from pad_mini.data import generate, save_npz

    path, _ = tiny_checkpoint
    copy = tmp_path / "copy.pt"
    copy.write_bytes(path.read_bytes())
    assert main(["--dataset", str(small_dataset), "--preset", "cpu-play", "--out", str(copy), "--resume"]) == 2
    assert "preset 'tiny'" in capsys.readouterr().err
    assert main(["--dataset", str(small_dataset), "--preset", "tiny", "--steps", "300", "--seed", "3",
                 "--out", str(copy), "--resume"]) == 2
    assert "--seed 0" in capsys.readouterr().err
    other = tmp_path / "other" / small_dataset.name
    save_npz(other, generate("play", episodes=6, seed=1, rows=400, progress=False)[0])
    assert main(["--dataset", str(other), "--preset", "tiny", "--steps", "300", "--out", str(copy), "--resume"]) == 2
    assert "fingerprint" in capsys.readouterr().err
    ck = load_raw(copy)
    for k in ("optimizer", "idm_optimizer", "rng"):
        del ck[k]
    torch.save(ck, copy)
    assert main(["--dataset", str(small_dataset), "--preset", "tiny", "--steps", "300", "--out", str(copy), "--resume"]) == 2
    assert "weights only" in capsys.readouterr().err


def test_a_checkpoint_with_a_setting_this_version_lacks_fails_naming_it(tiny_checkpoint, tmp_path):
    """A file carrying a setting this version does not know (one removed since) fails to load,
    naming the field and the format that wrote it."""
    src, _ = tiny_checkpoint
    ck = load_raw(src)
    ck["config"]["plan"]["warm_start"] = 8
    old = tmp_path / "old.pt"
    torch.save(ck, old)
    with pytest.raises(ValueError, match=r"PlanConfig.warm_start = 8 is unknown .* format pad_mini/3"):
        load_models(old)


def _rows(path):
    return [json.loads(l) for l in path.read_text().splitlines()]


def _ema_cfg(steps=40):
    cfg = preset("tiny")
    return replace(cfg, train=replace(one_phase(cfg.train, steps=steps), log_every=5, idm_final_steps=10, ema_decay=0.9))


def test_ema_plans_and_ships_and_resumes_exactly(small_dataset, tmp_path):
    """With an EMA the checkpoint's planning weights are the average, the trained ones sit in
    ``raw``; snapshots keep both; a run stopped and resumed equals the uninterrupted one."""
    cfg = _ema_cfg()
    a = train(cfg, small_dataset, tmp_path / "a.pt", progress=False, snapshot_every=10)
    train(cfg, small_dataset, tmp_path / "b.pt", progress=False, stop_at=15, snapshot_every=10)
    ck = load_raw(tmp_path / "b.pt")
    assert ck["step"] == 15 and ck["ema_updates"] == 15 and "raw" in ck
    assert not torch.equal(ck["model"]["eta_raw"], ck["raw"]["model"]["eta_raw"])   # the average differs
    b = train(cfg, small_dataset, tmp_path / "b.pt", progress=False, resume=True, snapshot_every=10)
    for x, y in zip(a.model.parameters(), b.model.parameters()):
        assert torch.equal(x, y)
    assert [r.get("loss") for r in _rows(tmp_path / "a.log.jsonl")] == [r.get("loss") for r in _rows(tmp_path / "b.log.jsonl")]
    names = sorted(p.name for p in (tmp_path / "a.snapshots").iterdir())
    assert names == [f"step{n:07d}{s}.pt" for n in (10, 20, 30, 40) for s in ("-raw", "")]
    snap = load_raw(tmp_path / "a.snapshots" / "step0000040.pt")
    final = load_raw(tmp_path / "a.pt")
    assert "raw" not in final and "optimizer" not in snap and snap["weights"] == "ema"
    for k, v in snap["model"].items():   # g's final steps ran on the averaged encoder, which now plans
        assert torch.equal(v, final["model"][k]), k


def test_ctrl_c_saves_and_resume_gives_the_same_losses(small_dataset, tmp_path, capsys):
    """SIGINT stops training at the next step boundary with a checkpoint and one line; rerun with
    --resume, the losses are the uninterrupted run's."""
    import os
    import signal

    from pad_mini.train import Interrupted

    cfg = _ema_cfg(30)
    train(cfg, small_dataset, tmp_path / "a.pt", progress=False)

    def ctrl_c(row):
        if row["step"] == 10:
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(Interrupted, match="--resume"):
        train(cfg, small_dataset, tmp_path / "b.pt", progress=False, callback=ctrl_c)
    assert load_raw(tmp_path / "b.pt")["step"] == 10
    assert not (tmp_path / "b.pt.lock").exists()
    train(cfg, small_dataset, tmp_path / "b.pt", progress=False, resume=True)
    assert [r.get("loss") for r in _rows(tmp_path / "a.log.jsonl")] == [r.get("loss") for r in _rows(tmp_path / "b.log.jsonl")]


def test_a_fresh_run_refuses_old_records_and_a_second_run(small_dataset, tmp_path, capsys):
    """A log left without a checkpoint is not appended to; a lock held by a live process refuses a
    second run on the same --out; --overwrite replaces the old records."""
    import os

    out = tmp_path / "r.pt"
    log = out.with_suffix(".log.jsonl")
    log.write_text('{"phase": "pad", "step": 5}\n')
    args = ["--dataset", str(small_dataset), "--preset", "tiny", "--steps", "5", "--out", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--overwrite" in err and log.read_text().count("\n") == 1
    lock = out.with_name(out.name + ".lock")
    lock.write_text(str(os.getppid()))                                  # a live process holds it
    assert main(args + ["--overwrite"]) == 2 and "another run" in capsys.readouterr().err
    lock.write_text("999999999")                                       # a dead one: taken over
    assert main(args + ["--overwrite"]) == 0 and not lock.exists()
    assert [r["step"] for r in _rows(log) if r["phase"] == "pad"] == [5]
    assert main(args + ["--resume", "--overwrite"]) == 2
    assert main(args + ["--seed", str(2**64)]) == 2 and "--seed" in capsys.readouterr().err
