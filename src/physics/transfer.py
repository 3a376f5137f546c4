"""Moving fields between two discretisations of the same body.

Piecewise-linear (P1) interpolation over a mesh of simplices (segments for a beam,
triangles for a plate or cloth): ``W`` maps the values at a mesh's vertices to any points
inside it, ``u(points) = W u(vertices)``, and its transpose lumps point loads onto the
vertices with the same virtual work, ``f(vertices) = W.T f(points)``. Between nested
meshes, the points that are also vertices get an identity row.
"""

from __future__ import annotations

import numpy as np

from src.common.errors import ConfigError

# Barycentric coordinates this far below zero still count as inside (round-off on shared edges).
_INSIDE = 1e-9


def interpolation_matrix(points: np.ndarray, vertices: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """``W (P, V)`` for ``points (P, d)``, mesh ``vertices (V, d)`` and ``cells (C, d + 1)``
    in the same coordinates; a point outside every cell is refused."""
    corner = vertices[cells]  # (C, d + 1, d)
    edges = corner[:, 1:] - corner[:, :1]  # (C, d, d): rows v_k - v_0
    to_local = np.linalg.inv(np.transpose(edges, (0, 2, 1)))  # x - v_0 = edges.T lambda
    local = np.einsum("cij,pcj->pci", to_local, points[:, None, :] - corner[None, :, 0, :])
    bary = np.concatenate([1.0 - local.sum(-1, keepdims=True), local], axis=-1)  # (P, C, d + 1)
    inside = (bary >= -_INSIDE).all(-1)
    outside = np.flatnonzero(~inside.any(1))
    if outside.size:
        raise ConfigError(f"points {outside.tolist()[:5]} lie outside the coarser mesh; it must cover the finer one")
    cell = inside.argmax(1)
    rows = np.arange(len(points))
    weights = np.zeros((len(points), len(vertices)))
    np.add.at(weights, (rows[:, None], cells[cell]), bary[rows, cell])
    return weights


def parametric_coordinates(reference: np.ndarray) -> np.ndarray:
    """The coordinates in which a structure's reference configuration spans its mesh:
    the axes along which it extends (x for a beam, x-y for a plate, x-z for the flag)."""
    return reference[:, np.ptp(reference, axis=0) > 0]
