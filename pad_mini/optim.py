"""How an update changes the weights: the optimizers (App. B), the weights' moving average that
plans, and the precision a training forward runs in."""
from __future__ import annotations

from contextlib import nullcontext

import torch

from .config import PaDConfig
from .model import InverseDynamics, PaD


def make_optimizers(model: PaD, idm: InverseDynamics, cfg: PaDConfig):
    """AdamW on f, E, p and eta (App. B) with ``TrainConfig.weight_decay``; with ``decay_exempt`` (the cpu
    presets, not App. B) eta, biases, norm gains and E's positional table sit in a group without decay.
    The learning rate is set before every update from ``TrainConfig.lr_at`` (cosine per phase). g: Adam."""
    tc = cfg.train
    decay, no_decay = [], []
    for name, p in model.named_parameters():
        exempt = tc.decay_exempt and (p.ndim < 2 or name == "energy.pos")
        (no_decay if exempt else decay).append(p)
    groups = [{"params": decay, "weight_decay": tc.weight_decay}]
    if no_decay:
        groups.append({"params": no_decay, "weight_decay": 0.0})
    opt = torch.optim.AdamW(groups, lr=tc.phases[0].lr)
    return opt, torch.optim.Adam(idm.parameters(), lr=tc.idm_lr)


def ema_of(module: torch.nn.Module) -> torch.optim.swa_utils.AveragedModel:
    """A copy of ``module`` that ``ema_update`` averages (torch's ``AveragedModel``: the copy and
    its count ``n_averaged``, kept on the CPU)."""
    return torch.optim.swa_utils.AveragedModel(module)


@torch.no_grad()
def ema_update(ema: torch.optim.swa_utils.AveragedModel, module: torch.nn.Module, decay: float) -> None:
    """An exponential moving average, warmed up so that early copies do not remember the
    initialisation: the first update copies, the one after n updates takes
    avg <- d avg + (1 - d) current with d = min(decay, (1 + n) / (10 + n)). What
    ``AveragedModel.update_parameters`` does with that average, with n read on the host: its own
    reads of a count kept beside the weights wait for the GPU at every update."""
    n = int(ema.n_averaged)                                             # a CPU tensor: no device sync
    avg, cur = list(ema.module.parameters()), [p.detach() for p in module.parameters()]
    if n == 0:
        torch._foreach_copy_(avg, cur)
    else:
        torch._foreach_lerp_(avg, cur, 1 - min(decay, (1 + float(n)) / (10 + float(n))))
    for b_avg, b in zip(ema.module.buffers(), module.buffers()):        # buffers follow the model
        b_avg.copy_(b)
    ema.n_averaged += 1


def resolve_precision(precision: str, device: torch.device) -> str:
    """``TrainConfig.precision`` as this device runs it: 'auto' is 'bfloat16' where bfloat16 matmuls
    are native (a CUDA device that supports them, a CPU with AVX512-BF16 or AMX), else 'float32'."""
    if precision != "auto":
        return precision
    from .planner import cpu_has_bf16

    native = torch.cuda.is_bf16_supported() if device.type == "cuda" else cpu_has_bf16()
    return "bfloat16" if native else "float32"


def precision_context(precision: str, device: torch.device):
    """The autocast context a training forward runs in: bfloat16 (``TrainConfig.precision``, or
    'auto' where native), else none. TF32 matmuls ('tf32', and 'bfloat16' for what autocast leaves
    in float32) are set process-wide."""
    precision = resolve_precision(precision, device)
    if precision != "float32" and device.type == "cuda":
        torch.backends.cuda.matmul.allow_tf32 = torch.backends.cudnn.allow_tf32 = True
    if precision == "tf32" and device.type != "cuda":
        raise ValueError(f"precision 'tf32' sets CUDA's TF32 matmuls; on {device} train in float32 or bfloat16")
    if precision == "bfloat16":
        from .planner import cpu_has_bf16

        if device.type == "cpu" and not cpu_has_bf16():
            raise ValueError("this CPU has no native bfloat16 matmuls (AVX512-BF16 or AMX): autocast would "
                             "emulate them, slower than float32; train with --precision float32")
        return lambda: torch.autocast(device.type, dtype=torch.bfloat16)
    return nullcontext
