"""Device work leaves CPU results alone: losses and a plan pinned to the values the code gave before
generators, windows and noise moved to the model's device (recorded on a synthetic dataset, so the
numbers do not depend on the simulator's floating point)."""
import json
from dataclasses import replace

import numpy as np
import pytest
import torch

from pad_mini.agent import load_batch_agent
from pad_mini.config import preset, one_phase
from pad_mini.data import save_npz
from pad_mini.planner import cpu_has_bf16
from pad_mini.train import train

# Recorded before the device work: tiny preset, seed 0, 6 updates (EMA 0.9), 2 steps of g on
# encoded and refined latents, on ``synthetic_dataset``; then one plan with seed 0.
PINNED_LOSS = [0.9337048530578613, 0.9085204601287842, 0.9180041551589966, 0.9137518405914307,
               0.8880004286766052, 0.8824666142463684]
PINNED_IDM = [0.24874258041381836, 0.2552025318145752, 0.24600715935230255, 0.2441120594739914,
              0.2548365592956543, 0.2480727732181549, 0.4672584533691406, 0.4946950674057007]
PINNED_PLAN = dict(chosen=[13, 8], lam=[[0.8637239933013916, 0.4470822215080261, 0.29018110036849976],
                                        [0.2525418996810913, 0.1869296431541443, 0.291236937046051]],
                   energy=[[0.6554416418075562, 0.5889853239059448, 0.5764743089675903],
                           [0.4764799177646637, 0.6597445011138916, 0.5302682518959045]],
                   action=[-0.14469487965106964, -0.02329171821475029, -0.12320555001497269,
                           0.06283635646104813, 0.05017201974987984])
REL = 1e-4   # other CPUs' kernels round differently; a changed random draw moves these by far more


def write_synthetic(path, episodes: int = 4, rows: int = 120) -> None:
    """Random-walk states and random actions in OGBench's layout, from numpy's seeded generator."""
    rng = np.random.default_rng(0)
    n = episodes * rows
    obs = np.cumsum(rng.normal(0, 0.05, (n, 28)), axis=0).astype(np.float32)
    act = np.clip(rng.normal(0, 0.5, (n, 5)), -1, 1).astype(np.float32)
    term = np.zeros(n, bool)
    term[rows - 1::rows] = True
    save_npz(path, dict(observations=obs, actions=act, terminals=term,
                        qpos=np.zeros((n, 21), np.float32), qvel=np.zeros((n, 20), np.float32)))


@pytest.fixture(scope="module")
def synthetic_dataset(tmp_path_factory):
    path = tmp_path_factory.mktemp("synthetic") / "cube-single-play-v0.npz"
    write_synthetic(path)
    return path


def pinned_cfg():
    cfg = preset("tiny")
    return replace(cfg, train=replace(one_phase(cfg.train, steps=6), log_every=1, idm_final_steps=2, ema_decay=0.9,
                                      idm_latents="refined"))


def test_cpu_losses_and_plans_are_unchanged(synthetic_dataset, tmp_path):
    tr = train(pinned_cfg(), synthetic_dataset, tmp_path / "t.pt", seed=0, progress=False)
    rows = [json.loads(l) for l in (tmp_path / "t.log.jsonl").read_text().splitlines()]
    assert [r["loss"] for r in rows if r["phase"] == "pad"] == pytest.approx(PINNED_LOSS, rel=REL)
    assert [r["idm_loss"] for r in rows] == pytest.approx(PINNED_IDM, rel=REL)
    assert tr.step == 6
    pl = load_batch_agent(tmp_path / "t.pt", seed=0).planner
    g = torch.Generator().manual_seed(5)
    past, goal = torch.randn(2, 2, 28, generator=g), torch.randn(2, 28, generator=g)
    p = pl.plan(past, goal)
    assert p.chosen.tolist() == PINNED_PLAN["chosen"]
    assert p.lam[:, :3].tolist() == PINNED_PLAN["lam"]                     # drawn, not computed: exact
    assert p.energy[:, :3].flatten().tolist() == pytest.approx(np.ravel(PINNED_PLAN["energy"]), rel=REL)
    assert p.actions[0, 0].tolist() == pytest.approx(PINNED_PLAN["action"], rel=REL, abs=1e-6)


def short_cfg(steps=6):
    """The tiny preset as ``--preset tiny --steps 6`` trains it."""
    cfg = preset("tiny")
    return replace(cfg, train=one_phase(cfg.train, steps=steps))


def test_the_generator_state_loads_whatever_map_location_is(synthetic_dataset, tmp_path, capsys):
    """The sampler's generator is stored as bytes, which map_location leaves alone (a CUDA device
    once made it a CUDA tensor that Generator.set_state refused); files holding the old tensor
    resume too; a state that cannot be restored is one line and exit status 2."""
    from pad_mini.checkpoint import load_raw
    from pad_mini.seeding import rng_state
    from pad_mini.train import Trainer
    from pad_mini.train_cli import main

    out = tmp_path / "r.pt"
    tr = train(short_cfg(), synthetic_dataset, out, progress=False, stop_at=3)
    want = tr.gen.get_state()
    ck = load_raw(out, map_location="meta")                              # every tensor on the meta device
    assert next(iter(ck["model"].values())).is_meta
    assert ck["world_size"] == 1 and ck["rng_device"] == "cpu"
    assert torch.equal(rng_state(ck["rng"][0]), want) and rng_state(ck["rng"][0]).device.type == "cpu"
    fresh = Trainer(short_cfg(), synthetic_dataset, out)
    fresh.load(out)
    assert torch.equal(fresh.gen.get_state(), want) and fresh.step == 3

    old = load_raw(out)                                                  # the layout before: one tensor
    old["rng"] = want.clone()
    del old["rng_device"], old["world_size"]
    torch.save(old, out)
    fresh = Trainer(short_cfg(), synthetic_dataset, out)
    fresh.load(out)
    assert torch.equal(fresh.gen.get_state(), want)

    old["rng"] = [b"not a generator state"]
    torch.save(old, out)
    args = ["--dataset", str(synthetic_dataset), "--preset", "tiny", "--steps", "6", "--out", str(out), "--resume"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot be resumed" in err


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_a_cpu_checkpoint_resumes_on_cuda(synthetic_dataset, tmp_path):
    out = tmp_path / "c.pt"
    train(short_cfg(), synthetic_dataset, out, progress=False, stop_at=3, device="cpu")
    with pytest.warns(UserWarning, match="drawn on cpu"):
        tr = train(short_cfg(), synthetic_dataset, out, progress=False, resume=True, device="cuda")
    assert tr.step == 6 and tr.gen.device.type == "cuda"
    assert next(tr.model.parameters()).device.type == "cuda"


def test_bfloat16_second_order_gradients_match_float32():
    """pad_loss's gradient (through grad_z E, second order) under bfloat16 autocast against float32,
    on the tiny model with fixed windows and noise. Measured on a CPU: 0.3 % relative error over
    all parameters, 1.3 % over the energy's (whose gradient reaches them only through grad_z E),
    2.4 % on the worst single tensor. Tolerances: 2 %, 5 %, 10 %."""
    from pad_mini.model import PaD
    from pad_mini.normalize import Normalizer
    from pad_mini.relabel import Windows
    from pad_mini.loss import pad_loss

    cfg = preset("tiny")
    m = cfg.model
    torch.manual_seed(0)
    model = PaD(cfg)
    B, g = 64, torch.Generator().manual_seed(0)
    w = Windows(past=torch.randn(B, m.max_past, m.obs_dim, generator=g),
                future=torch.randn(B, m.horizon, m.obs_dim, generator=g),
                goal=torch.randn(B, m.obs_dim, generator=g), lam=torch.rand(B, generator=g),
                actions=torch.zeros(B, m.horizon, m.stride, m.action_dim), past_len=torch.ones(B),
                index=torch.zeros(B), G=torch.full((B,), m.horizon))
    norm = Normalizer(torch.zeros(m.obs_dim), torch.ones(m.obs_dim))

    def grads(dtype):
        model.zero_grad()
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=dtype is torch.bfloat16):
            loss = pad_loss(model, norm, w, torch.Generator().manual_seed(1), 2).loss
        loss.backward()
        return {n: p.grad.clone() for n, p in model.named_parameters() if p.grad is not None}

    g32, g16 = grads(torch.float32), grads(torch.bfloat16)
    assert g32.keys() == g16.keys()

    def rel(keys):
        a = torch.cat([g32[k].flatten() for k in keys])
        b = torch.cat([g16[k].flatten() for k in keys])
        return float((b - a).norm() / a.norm())

    energy = [k for k in g32 if k.startswith("energy.")]
    assert all(g32[k].norm() > 0 for k in energy)                       # second order reaches E
    assert rel(list(g32)) < 0.02 and rel(energy) < 0.05
    assert max(rel([k]) for k in g32 if g32[k].norm() > 0) < 0.10


@pytest.mark.skipif(not cpu_has_bf16(), reason="needs a CPU with native bfloat16 matmuls")
def test_a_bfloat16_run_trains_g_beside_and_after_in_float32(synthetic_dataset, tmp_path):
    """The whole loop under bfloat16 autocast: the planner's update, g's step beside it on the
    (bfloat16) latents it hands over, and g's final steps; g's weights stay float32."""
    cfg = short_cfg()
    cfg = replace(cfg, train=replace(cfg.train, precision="bfloat16", idm_final_steps=3, ema_decay=0.9))
    tr = train(cfg, synthetic_dataset, tmp_path / "b.pt", progress=False, device="cpu")
    assert tr.step == 6 and tr.idm_step == 3
    assert all(p.dtype == torch.float32 and torch.isfinite(p).all() for p in tr.idm.parameters())
    rows = [json.loads(line) for line in (tmp_path / "b.log.jsonl").read_text().splitlines()]
    assert all(np.isfinite(r[k]) for r in rows for k in ("loss", "idm_loss") if k in r)


def test_auto_precision_is_bfloat16_only_where_native_and_a_checkpoint_says_which(synthetic_dataset, tmp_path,
                                                                                  monkeypatch):
    """'auto' (the lecture preset's) trains in float32 on a CPU without native bfloat16, so a laptop
    runs it; the checkpoint records the precision its updates ran in, and resuming elsewhere warns."""
    import pad_mini.planner
    from pad_mini.checkpoint import load_raw

    cfg = short_cfg()
    cfg = replace(cfg, train=replace(cfg.train, precision="auto"))
    out = tmp_path / "a.pt"
    monkeypatch.setattr(pad_mini.planner, "cpu_has_bf16", lambda: False)
    tr = train(cfg, synthetic_dataset, out, progress=False, device="cpu", stop_at=3)
    assert tr.precision == "float32" and load_raw(out)["precision"] == "float32"
    monkeypatch.setattr(pad_mini.planner, "cpu_has_bf16", lambda: True)
    with pytest.warns(UserWarning, match="trained in float32 so far; this machine continues it in bfloat16"):
        tr = train(cfg, synthetic_dataset, out, progress=False, device="cpu", resume=True)
    assert tr.step == 6 and load_raw(out)["precision"] == "bfloat16"


def test_precision_is_a_setting_checked_before_any_work(synthetic_dataset, tmp_path, capsys):
    from pad_mini.train_cli import main

    with pytest.raises(ValueError, match="precision must be one of"):
        replace(preset("tiny").train, precision="fp16")
    out = tmp_path / "p.pt"
    args = ["--dataset", str(synthetic_dataset), "--preset", "tiny", "--steps", "2", "--out", str(out)]
    assert main(args + ["--precision", "tf32", "--device", "cpu"]) == 2
    assert "tf32" in capsys.readouterr().err and not out.exists()


def test_evaluation_workers_share_the_gpus_round_robin_and_a_bad_device_is_refused(tmp_path, capsys):
    from pad_mini.cores import worker_devices
    from pad_mini.evaluate import main as evaluate_main

    assert worker_devices("cuda", 5, gpus=2) == ["cuda:0", "cuda:1", "cuda:0", "cuda:1", "cuda:0"]
    assert worker_devices("cuda", 3, gpus=1) == ["cuda"] * 3
    assert worker_devices("cuda:1", 2, gpus=4) == ["cuda:1"] * 2                 # a named GPU is every worker's
    assert worker_devices("cpu", 2, gpus=4) == ["cpu", "cpu"]
    out = tmp_path / "r.json"
    for device, words in (("tpu9", "is not a torch device"), ("cuda:7", "CUDA GPU(s)")):
        if device == "cuda:7" and torch.cuda.device_count() > 7:
            continue
        assert evaluate_main(["--checkpoint", str(tmp_path / "none.pt"), "--out", str(out), "--device", device]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and words in err and not out.exists()
