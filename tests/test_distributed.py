"""Data-parallel training on CPU processes with gloo, as torchrun runs it on GPUs with NCCL.

Two processes training on halves of a batch take the update one process takes on the whole
batch; a two-process run stopped and resumed equals the uninterrupted one; the torchrun command
of the README trains, resumes and refuses another world size.
"""
import json
import os
import socket
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
import torch
import torch.multiprocessing as tmp

from pad_mini import distributed as dist_mod
from pad_mini.config import preset, one_phase
from pad_mini.relabel import Windows, mix_noise

from test_device import write_synthetic

ROOT = Path(__file__).parents[1]
B = 32   # the tiny preset's batch, 16 a process


def tiny(steps=8):
    cfg = preset("tiny")
    return replace(cfg, train=replace(one_phase(cfg.train, steps=steps), log_every=2, idm_final_steps=2, ema_decay=0.9))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def one_update(trainer, windows: Windows, beta, eps, part: slice) -> None:
    """``trainer.train_step`` on ``windows[part]`` corrupted by ``beta[part]``, ``eps[part]``: the
    same windows and noise whether one process takes the whole batch or two take halves."""
    import pad_mini.loss as loss_mod

    w = Windows(*(getattr(windows, f)[part] for f in Windows.__dataclass_fields__))
    trainer.sampler.sample = lambda *a, **k: w
    real = loss_mod.corrupt
    loss_mod.corrupt = lambda z, gen: (mix_noise(z, beta[part, None, None], eps[part]), beta[part])
    try:
        trainer.train_step()
    finally:
        loss_mod.corrupt = real


def _worker(rank: int, port: int, folder: str) -> None:
    from pad_mini.train import Trainer, train

    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
    torch.set_num_threads(1)
    world = dist_mod.World(rank, 2, rank)
    dist_mod.init(world, torch.device("cpu"))
    folder = Path(folder)
    data = folder / "cube-single-play-v0.npz"
    # 1. step 1 on this rank's half of the global batch
    windows, beta, eps = torch.load(folder / "batch.pt", weights_only=False)
    tr = Trainer(tiny(), data, folder / "unused.pt", world=world)
    half = slice(rank * B // 2, (rank + 1) * B // 2)
    one_update(tr, windows, beta, eps, half)
    if rank == 0:
        torch.save({"model": tr.model.state_dict(), "idm": tr.idm.state_dict()}, folder / "two.pt")
    # 2. an uninterrupted two-process run, and one stopped at step 4 and resumed
    train(tiny(), data, folder / "a.pt", progress=False, world=world)
    train(tiny(), data, folder / "b.pt", progress=False, stop_at=4, world=world)
    train(tiny(), data, folder / "b.pt", progress=False, resume=True, world=world)
    dist_mod.close(world)


@pytest.fixture(scope="module")
def two_processes(tmp_path_factory):
    """Run ``_worker`` on two gloo processes once; the folder holds what they wrote."""
    folder = tmp_path_factory.mktemp("ddp")
    write_synthetic(folder / "cube-single-play-v0.npz")
    from pad_mini import data as data_mod
    from pad_mini.relabel import WindowSampler

    cfg, ds = tiny(), data_mod.load(folder / "cube-single-play-v0.npz")
    m = cfg.model
    gen = torch.Generator().manual_seed(7)
    sampler = WindowSampler(ds["observations"], ds["actions"], data_mod.episode_bounds(ds), m)
    batch = (sampler.sample(B, gen), torch.rand(B, generator=gen),
             torch.randn(B, m.horizon, m.latent_dim, generator=gen))
    torch.save(batch, folder / "batch.pt")
    tmp.start_processes(_worker, args=(free_port(), str(folder)), nprocs=2, start_method="spawn", join=True)
    return folder, batch


def test_two_processes_take_the_update_of_one_with_the_global_batch(two_processes):
    from pad_mini.train import Trainer

    folder, (windows, beta, eps) = two_processes
    tr = Trainer(tiny(), folder / "cube-single-play-v0.npz", folder / "unused.pt")
    before = {k: v.clone() for k, v in tr.model.state_dict().items()}
    one_update(tr, windows, beta, eps, slice(0, B))
    two = torch.load(folder / "two.pt")
    moved = 0
    for k, v in tr.model.state_dict().items():
        assert torch.allclose(two["model"][k], v, rtol=1e-5, atol=1e-6), k   # float tolerance
        moved += not torch.equal(v, before[k])
    assert moved > 10                                                       # the update changed the weights
    for k, v in tr.idm.state_dict().items():
        assert torch.allclose(two["idm"][k], v, rtol=1e-5, atol=1e-6), k


def test_a_two_process_run_resumes_exactly(two_processes):
    from pad_mini.checkpoint import load_raw

    folder, _ = two_processes
    a, b = load_raw(folder / "a.pt"), load_raw(folder / "b.pt")
    assert a["world_size"] == b["world_size"] == 2 and len(b["rng"]) == 2 and b["rng"][0] != b["rng"][1]
    for k, v in a["model"].items():
        assert torch.equal(v, b["model"][k]), k
    def rows(path):   # the log without its clock
        lines = path.with_suffix(".log.jsonl").read_text().splitlines()
        return [{k: v for k, v in json.loads(l).items() if k != "wall_time_s"} for l in lines]

    assert rows(folder / "a.pt") == rows(folder / "b.pt")
    assert [(r["phase"], r["step"]) for r in rows(folder / "a.pt")] == [("pad", 2), ("pad", 4), ("pad", 6),
                                                                       ("pad", 8), ("idm", 2)]


def test_torchrun_trains_resumes_and_refuses_another_world_size(tmp_path):
    """The README's command on two CPU processes: ``torchrun --nproc_per_node=2 -m pad_mini.train``."""
    from pad_mini.checkpoint import load_raw
    from pad_mini.train_cli import main

    data = tmp_path / "cube-single-play-v0.npz"
    write_synthetic(data)
    out = tmp_path / "t.pt"
    args = ["--dataset", str(data), "--preset", "tiny", "--steps", "6", "--out", str(out), "--threads", "1",
            "--device", "cpu"]
    run = lambda extra: subprocess.run(
        [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2", "-m", "pad_mini.train",
         *args, *extra], cwd=ROOT, capture_output=True, text=True, env=dict(os.environ, OMP_NUM_THREADS="1"))
    first = run(["--stop-at", "3"])
    assert first.returncode == 0, first.stderr[-2000:]
    assert load_raw(out)["step"] == 3 and load_raw(out)["world_size"] == 2
    second = run(["--resume"])
    assert second.returncode == 0, second.stderr[-2000:]
    assert "on 2 processes" in second.stdout
    ck = load_raw(out)
    assert ck["step"] == 6 and ck["idm_step"] == preset("tiny").train.idm_final_steps
    assert main(args + ["--resume"]) == 2                                   # one process: refused, nothing lost
    assert load_raw(out)["step"] == 6
