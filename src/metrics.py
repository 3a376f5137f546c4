"""Error metrics, defined once for every model (paper Eq. 13)."""

from __future__ import annotations

import torch


def rmse(pred: torch.Tensor, truth: torch.Tensor) -> float:
    """Root mean square over every entry (steps, nodes, degrees of freedom)."""
    return float(torch.sqrt(torch.mean((pred.double() - truth.double()) ** 2)))


def divergence_step(pred: torch.Tensor, truth: torch.Tensor, threshold: float) -> int | None:
    """First rollout step (1-based) at which any trajectory is non-finite or off by
    more than ``threshold``; None if the rollout never diverges. ``(R, H, ...)``."""
    bad = ~torch.isfinite(pred) | ((pred - truth).abs() > threshold)
    per_step = bad.flatten(2).any(-1).any(0)
    hits = torch.nonzero(per_step)
    return None if hits.numel() == 0 else int(hits[0, 0]) + 1


def rollout_rmse(pred: torch.Tensor, truth: torch.Tensor, horizons: list[int], diverged_at: int | None) -> dict:
    """Eq. 13 at each horizon N: RMSE over rollout steps 1..N of all trajectories,
    nodes and degrees of freedom. A horizon at or past divergence has no RMSE."""
    out: dict[str, float | None] = {}
    for h in horizons:
        out[str(h)] = None if diverged_at is not None and diverged_at <= h else rmse(pred[:, :h], truth[:, :h])
    return out
