"""Standardisation with statistics from the training split, kept as module buffers
so that they travel inside every checkpoint."""

from __future__ import annotations

import torch
from torch import nn


class Normalizer(nn.Module):
    """Per-channel ``(x - mean) / std``. A channel that never varies in the training
    data is scaled by its magnitude instead (or left alone if it is always zero), so a
    constant input such as g arrives as 1 rather than vanishing."""

    def __init__(self, size: int) -> None:
        super().__init__()
        self.register_buffer("mean", torch.zeros(size, dtype=torch.float64))
        self.register_buffer("std", torch.ones(size, dtype=torch.float64))

    def fit(self, mean: torch.Tensor, std: torch.Tensor, rel_floor: float = 1e-8) -> None:
        mean, std = torch.as_tensor(mean, dtype=torch.float64), torch.as_tensor(std, dtype=torch.float64)
        constant = std <= rel_floor * mean.abs().clamp_min(1e-30)
        scale = torch.where(mean.abs() > 0, mean.abs(), torch.ones_like(mean))
        self.mean.copy_(torch.where(constant, torch.zeros_like(mean), mean))
        self.std.copy_(torch.where(constant, scale, std))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return ((x - self.mean.to(x.dtype)) / self.std.to(x.dtype)).float()

    def inverse(self, y: torch.Tensor) -> torch.Tensor:
        return y.to(self.std.dtype) * self.std + self.mean
