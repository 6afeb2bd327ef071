"""Per-dimension observation normalisation, stored in every checkpoint.

(s - mean) / max(std, floor): some cube-single dimensions are almost constant
(joint 5: std ~0.001), so the std is floored.
"""
from __future__ import annotations

import numpy as np
import torch


class Normalizer:
    def __init__(self, mean, std):
        self.mean = torch.as_tensor(np.asarray(mean), dtype=torch.float32)  # (S,)
        self.std = torch.as_tensor(np.asarray(std), dtype=torch.float32)    # (S,) already floored

    @classmethod
    def fit(cls, obs: np.ndarray, floor: float) -> "Normalizer":
        return cls(obs.mean(0), np.maximum(obs.std(0), floor))

    def __call__(self, s: torch.Tensor) -> torch.Tensor:
        return (s - self.mean.to(s.device)) / self.std.to(s.device)

    def to(self, device) -> "Normalizer":
        """The same normaliser with its statistics on ``device`` (no copy per call there)."""
        out = Normalizer.__new__(Normalizer)
        out.mean, out.std = self.mean.to(device), self.std.to(device)
        return out

    def state_dict(self) -> dict:
        return {"mean": self.mean.tolist(), "std": self.std.tolist()}

    @classmethod
    def from_state_dict(cls, d: dict) -> "Normalizer":
        return cls(d["mean"], d["std"])
