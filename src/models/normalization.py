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


class RunningMoments:
    """Mean and standard deviation per channel over many arrays, in float64."""

    def __init__(self) -> None:
        self.count = 0
        self.total: torch.Tensor | None = None
        self.squares: torch.Tensor | None = None

    def add(self, x: torch.Tensor, mask: torch.Tensor | None = None) -> None:
        """Accumulate ``x (..., c)``; ``mask`` (broadcastable to x) selects entries."""
        x = x.to(torch.float64)
        weight = torch.ones_like(x) if mask is None else mask.to(torch.float64).expand_as(x)
        flat_x, flat_w = x.reshape(-1, x.shape[-1]), weight.reshape(-1, x.shape[-1])
        total, squares = (flat_x * flat_w).sum(0), (flat_x * flat_x * flat_w).sum(0)
        counts = flat_w.sum(0)
        if self.total is None:
            self.total, self.squares, self.count = total, squares, counts
        else:
            self.total, self.squares, self.count = self.total + total, self.squares + squares, self.count + counts

    def result(self) -> tuple[torch.Tensor, torch.Tensor]:
        count = torch.as_tensor(self.count).clamp_min(1)
        mean = self.total / count
        var = (self.squares / count - mean * mean).clamp_min(0)
        return mean, var.sqrt()
