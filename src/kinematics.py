"""Finite differences shared by every model: the one place that turns recorded
displacements into velocities and accelerations, and back.

The rollout integrator is d(n+1) = dt^2 a(n) + 2 d(n) - d(n-1) (Algorithm 1), so the
acceleration a model learns is the second difference of the recorded displacements
divided by dt^2, never the solver's instantaneous acceleration (which differs when
the solver substeps or damps).
"""

from __future__ import annotations

import torch


def velocity(previous: torch.Tensor, current: torch.Tensor, dt: float) -> torch.Tensor:
    """Backward difference (d(n) - d(n-1)) / dt."""
    return (current - previous) / dt


def acceleration(previous: torch.Tensor, current: torch.Tensor, following: torch.Tensor, dt: float) -> torch.Tensor:
    """Second difference (d(n+1) - 2 d(n) + d(n-1)) / dt^2."""
    return (following - 2.0 * current + previous) / (dt * dt)


def integrate(previous: torch.Tensor, current: torch.Tensor, accel: torch.Tensor, dt: float) -> torch.Tensor:
    """d(n+1) = dt^2 a(n) + 2 d(n) - d(n-1), the exact inverse of ``acceleration``."""
    return dt * dt * accel + 2.0 * current - previous
