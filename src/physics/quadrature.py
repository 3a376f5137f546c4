"""Gauss-Lobatto quadrature: end points included, so fibre stresses are sampled at
the section surfaces and element ends where yielding starts."""

from __future__ import annotations

import numpy as np
from numpy.polynomial import legendre


def gauss_lobatto(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Points and weights on [0, 1] for n >= 2 points (exact to degree 2n - 3)."""
    if n < 2:
        raise ValueError(f"Gauss-Lobatto needs at least 2 points, got {n}")
    p = legendre.Legendre.basis(n - 1)
    interior = np.sort(p.deriv().roots().real) if n > 2 else np.array([])
    x = np.concatenate([[-1.0], interior, [1.0]])
    w = 2.0 / (n * (n - 1) * p(x) ** 2)
    return (x + 1.0) / 2.0, w / 2.0
