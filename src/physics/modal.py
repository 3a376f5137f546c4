"""Linearised dynamics of a structural model: stiffness, natural frequencies and the
stable step of the explicit central-difference scheme."""
from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.linalg import eigh

from src.errors import SolverError
from src.physics.structure import Structure


def tangent_stiffness(model: Structure, displacement: np.ndarray, state: Any, step: float) -> np.ndarray:
    """Stiffness of the free DOFs at one configuration by central differences.

    ``displacement`` is ``(N, D)`` and ``state`` a single-trajectory (B = 1) element
    state; all 2 x n_free perturbed configurations go through one batched call.
    """
    free = np.flatnonzero(~model.fixed.ravel())
    n = free.size
    q = np.repeat(displacement.reshape(1, -1), 2 * n, axis=0)
    q[np.arange(n), free] += step
    q[n + np.arange(n), free] -= step
    batch_state = state.repeat(2 * n)
    force, _, _ = model.internal_forces(q.reshape(2 * n, *displacement.shape), batch_state)
    force = force.reshape(2 * n, -1)[:, free]
    k = -(force[:n] - force[n:]).T / (2 * step)
    return 0.5 * (k + k.T)


def natural_frequencies(model: Structure, displacement: np.ndarray, state: Any, step: float) -> np.ndarray:
    """Angular natural frequencies (rad/s, ascending) of the lumped-mass system."""
    k = tangent_stiffness(model, displacement, state, step)
    m = model.mass.ravel()[~model.fixed.ravel()]
    eig = eigh(k, np.diag(m), eigvals_only=True)
    return np.sqrt(np.clip(eig, 0.0, None))


def choose_substep(
    dt: float, omega_max: float, courant: float, requested: float | None, label: str = "substep"
) -> int:
    """Number of substeps per data step ``dt``.

    Central difference is stable for omega * h <= 2 (mass-proportional damping
    included). ``requested`` (seconds) is honoured if stable and a divisor of ``dt``;
    otherwise the step is ``courant`` times the limit, rounded down to divide ``dt``.
    """
    limit = 2.0 / omega_max
    if requested is None:
        return max(1, math.ceil(dt / (courant * limit) - 1e-9))
    if requested > limit:
        raise SolverError(
            f"{label}={requested:g} s is above the stable limit {limit:.3g} s "
            f"(2 / omega_max, omega_max = {omega_max:.4g} rad/s); use a smaller step or 'auto'"
        )
    k = dt / requested
    if abs(k - round(k)) > 1e-6 * k:
        raise SolverError(f"{label}={requested:g} s must divide the data step {dt:g} s")
    return int(round(k))
