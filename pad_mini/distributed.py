"""Data-parallel training over processes started by ``torchrun``: one device per process, the
global batch split across them, gradients averaged, rank 0 alone writing files.

    torchrun --nproc_per_node=N -m pad_mini.train --preset paper --dataset ... --out ...

The process group comes from torchrun's environment (``RANK``, ``WORLD_SIZE``, ``LOCAL_RANK``,
``MASTER_ADDR``, ``MASTER_PORT``): NCCL between GPUs, gloo between CPU processes. ``LOCAL_RANK``
picks the GPU. Every rank builds the same initial weights (the same seed) and draws its own
windows and noise from its own generator (``rank_seed``); after every backward the gradients are
averaged, so all ranks take the same optimizer step on the gradient of the global batch's mean loss.

Averaging is one ``all_reduce`` of the flattened gradients after backward, not a
``DistributedDataParallel`` wrapper: refinement calls the energy directly and differentiates it
inside the loss, which DDP would see only through a wrapper module whose ``forward`` is the whole
loss, for an overlap of communication with backward that 26 MB of gradients hardly need
(``tests/benchmarks/train_throughput.py`` times this path on CPU processes).
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import torch
import torch.distributed as dist

from .seeding import derive_seed


@dataclass(frozen=True)
class World:
    """This process's place among the training processes (one process: rank 0 of 1)."""

    rank: int = 0          # RANK: 0 writes checkpoints and logs
    size: int = 1          # WORLD_SIZE: processes training together
    local_rank: int = 0    # LOCAL_RANK: this process's GPU on its machine

    @property
    def main(self) -> bool:
        return self.rank == 0


def from_env() -> World:
    """The world torchrun describes in the environment, or a single process."""
    if "WORLD_SIZE" not in os.environ:
        return World()
    try:
        w = World(int(os.environ["RANK"]), int(os.environ["WORLD_SIZE"]), int(os.environ.get("LOCAL_RANK", 0)))
    except (KeyError, ValueError) as e:
        raise ValueError(f"RANK, WORLD_SIZE and LOCAL_RANK must be integers (torchrun sets them): {e}") from None
    if not 0 <= w.rank < w.size:
        raise ValueError(f"RANK={w.rank} is outside WORLD_SIZE={w.size}")
    return w


def device_for(world: World, device=None) -> torch.device:
    """The device this process trains on: ``device`` (``cuda`` meaning this rank's GPU,
    ``cuda:LOCAL_RANK``), else this rank's GPU when CUDA is present, else the CPU."""
    if device is None:
        device = "cuda" if torch.cuda.is_available() else "cpu"
    dev = torch.device(device)
    if dev.type == "cuda" and dev.index is None:
        dev = torch.device("cuda", world.local_rank)                    # one process: cuda:0
    elif dev.type == "cuda" and world.size > 1 and dev.index != world.local_rank:
        raise ValueError(f"--device {device} under torchrun: give --device cuda, and LOCAL_RANK picks each "
                         "process's GPU")
    return dev


def init(world: World, device: torch.device) -> None:
    """Join torchrun's process group (NCCL on GPUs, gloo on CPUs); nothing for one process."""
    if world.size == 1 or dist.is_initialized():
        return
    if device.type == "cuda":
        torch.cuda.set_device(device)
    dist.init_process_group("nccl" if device.type == "cuda" else "gloo", rank=world.rank,
                            world_size=world.size, **({"device_id": device} if device.type == "cuda" else {}))


def close(world: World) -> None:
    if world.size > 1 and dist.is_initialized():
        dist.destroy_process_group()


def rank_seed(seed: int, world: World) -> int:
    """The seed of this rank's window and noise draws: the run's own seed in a single process
    (as before data parallelism), else one derived from (seed, world size, rank)."""
    return seed if world.size == 1 else derive_seed(seed, world.size, world.rank)


def average_gradients(params, world: World) -> None:
    """Replace each gradient by its mean over the ranks: one all_reduce of one flat buffer."""
    if world.size == 1:
        return
    grads = [p.grad for p in params if p.grad is not None]
    flat = torch.cat([g.reshape(-1) for g in grads])                   # (sum of numel,)
    dist.all_reduce(flat)                                              # SUM: gloo has no AVG
    flat /= world.size
    for g, new in zip(grads, flat.split([g.numel() for g in grads])):
        g.copy_(new.view_as(g))


def mean_over_ranks(values: dict, world: World, device) -> dict:
    """Floats averaged over the ranks (the log's losses of the global batch), in one all_reduce."""
    if world.size == 1 or not values:
        return values
    t = torch.tensor([float(v) for v in values.values()], dtype=torch.float64, device=device)
    dist.all_reduce(t)
    return dict(zip(values, (t / world.size).tolist()))


def any_rank(flags: list[bool], world: World, device) -> list[bool]:
    """Each flag true on some rank (a signal one process caught, a checkpoint one clock says is due)."""
    if world.size == 1:
        return flags
    t = torch.tensor(flags, dtype=torch.int32, device=device)
    dist.all_reduce(t, op=dist.ReduceOp.MAX)
    return [bool(x) for x in t.tolist()]


def min_over_ranks(value: torch.Tensor, world: World) -> torch.Tensor:
    if world.size > 1:
        value = value.clone()
        dist.all_reduce(value, op=dist.ReduceOp.MIN)
    return value


def gather(obj, world: World) -> list:
    """``obj`` of every rank, in rank order, on every rank (checkpoint entries such as generator states)."""
    if world.size == 1:
        return [obj]
    out = [None] * world.size
    dist.all_gather_object(out, obj)
    return out


def on_main(fn, world: World):
    """Run ``fn`` on rank 0 alone (file checks, the run lock) and raise its error on every rank,
    so that no rank waits at a collective for a rank that stopped."""
    err = None
    if world.main:
        try:
            fn()
        except (FileNotFoundError, FileExistsError, ValueError) as e:
            err = e
    if world.size > 1:
        box = [None if err is None else (type(err).__name__, str(err))]
        dist.broadcast_object_list(box, src=0)
        if box[0] is not None and err is None:
            err = {"FileNotFoundError": FileNotFoundError, "FileExistsError": FileExistsError}.get(
                box[0][0], ValueError)(box[0][1])
    if err is not None:
        raise err
