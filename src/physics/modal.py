"""Linearised dynamics of a structural model: stiffness, natural frequencies and the
stable step of the explicit central-difference scheme."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.linalg import eigh
from scipy.sparse.linalg import LinearOperator, eigsh

from src.common.errors import SolverError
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


def highest_frequency(model: Structure, step: float, tol: float = 1e-6) -> float:
    """Highest angular natural frequency (rad/s) of the free DOFs at the reference, by
    Lanczos on M^-1/2 K M^-1/2 with K v from central differences of the forces: no
    stiffness matrix is formed, so it serves meshes too large for ``natural_frequencies``."""
    free = np.flatnonzero(~model.fixed.ravel())
    scale = 1.0 / np.sqrt(model.mass.ravel()[free])
    state = model.initial_state(2)

    def k_times(v: np.ndarray) -> np.ndarray:
        u = np.zeros((2, model.mass.size))
        u[0, free] = step * scale * v.ravel()
        u[1] = -u[0]
        f, _, _ = model.internal_forces(u.reshape(2, *model.mass.shape), state)
        f = f.reshape(2, -1)[:, free]
        return -scale * (f[0] - f[1]) / (2.0 * step)

    op = LinearOperator((free.size, free.size), matvec=k_times, dtype=float)
    v0 = np.cos(np.arange(free.size))  # fixed start: the same estimate every run
    top = eigsh(op, k=1, which="LA", v0=v0, tol=tol, return_eigenvectors=False)[0]
    return math.sqrt(max(top, 0.0))


def stable_step(omega: np.ndarray, mass_damping: float, stiffness_damping: float) -> float:
    """Largest substep for which every mode of the damped scheme in
    ``src.physics.explicit`` stays bounded (spectral radius of its three-step
    recurrence <= 1), found by bisection below the undamped limit 2 / omega_max."""

    def stable(h: float) -> bool:
        for w in omega[omega > 0]:
            k, a, b = w * w, mass_damping * h / 2, stiffness_damping * h * w * w
            # x(n+1) = x(n) + [(1 - a)(x(n) - x(n-1)) - h^2 k x(n) - b (3/2 x(n) - 2 x(n-1) + 1/2 x(n-2))] / (1 + a)
            row = [1 + (1 - a - h * h * k - 1.5 * b) / (1 + a), (2 * b - 1 + a) / (1 + a), -0.5 * b / (1 + a)]
            if np.abs(np.linalg.eigvals(np.array([row, [1, 0, 0], [0, 1, 0]]))).max() > 1 + 1e-12:
                return False
        return True

    low, high = 0.0, 2.0 / omega.max()
    for _ in range(50):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if stable(mid) else (low, mid)
    return low


def rayleigh_coefficients(ratio: float, omega_i: float, omega_j: float) -> tuple[float, float]:
    """alpha, beta of C = alpha M + beta K giving damping ``ratio`` at both frequencies."""
    return 2 * ratio * omega_i * omega_j / (omega_i + omega_j), 2 * ratio / (omega_i + omega_j)


def choose_substep(dt: float, limit: float, courant: float, requested: float | None, label: str = "substep") -> int:
    """Number of substeps per data step ``dt`` under the stability ``limit``.

    ``requested`` (seconds) is honoured if stable and a divisor of ``dt``; otherwise
    the step is ``courant`` times the limit, rounded down to divide ``dt``.
    """
    if requested is None:
        return max(1, math.ceil(dt / (courant * limit) - 1e-9))
    if requested > limit:
        raise SolverError(
            f"{label}={requested:g} s is above the stable limit {limit:.3g} s of the explicit scheme "
            "for this stiffness and damping; use a smaller step or 'auto'"
        )
    k = dt / requested
    if abs(k - round(k)) > 1e-6 * k:
        raise SolverError(f"{label}={requested:g} s must divide the data step {dt:g} s")
    return int(round(k))
