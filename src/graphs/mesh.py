"""Graph representation of a triangle mesh (paper Fig. 8a, Sec. 4.3-4.4): every mesh
edge as two directed edges; node features from the displacement history plus the
node type one-hot (MeshGraphNets' 9 types); edge features in mesh space
(u_ij, |u_ij|) and world space (x_ij, |x_ij|); the Piers hidden state starts from the
mesh-space edge features, the edges' rest state (Tables A2-A3). Serves the plate,
the cloth and FLAGSIMPLE alike.
"""
from __future__ import annotations

import functools
from collections.abc import Collection

import numpy as np
import torch

from src.graphs.fixed import FixedGraph
from src.graphs.history import KINEMATIC_FEATURES, kinematic_features
from src.kinematics import velocity

NODE_TYPES = 9  # size of MeshGraphNets' node-type one-hot
NODE_FEATURES = {  # loads: external_force or wind; rest_position: where on the mesh a node is (not in the paper)
    **KINEMATIC_FEATURES, "node_type": NODE_TYPES, "rest_position": 3, "external_force": 3, "wind": 3,
}
EDGE_FEATURES = {  # (u, |u|); (x, |x|) at n, n-1; d_j - d_i at n and its rate
    "mesh_edge": 3, "world_edge": 4, "prev_world_edge": 4, "edge_displacement": 3, "edge_velocity": 3,
}
GLOBAL_FEATURES = {"gravity": 1, "dt": 1}
HIDDEN_SIZE = 3  # (u_ij, |u_ij|)
OUTPUT_SIZE = 3  # node accelerations (x, y, z)
EXTRA_TARGETS = {"stress": 1}  # von Mises stress per node, where the data have it (the plate)


def mesh_edges(cells: np.ndarray) -> np.ndarray:
    """Unique undirected edges ``(U, 2)`` of triangles ``(C, 3)``, sorted."""
    pairs = np.concatenate([cells[:, [0, 1]], cells[:, [1, 2]], cells[:, [2, 0]]])
    return np.unique(np.sort(pairs, axis=1), axis=0)


class MeshGraph(FixedGraph):
    """Fixed topology and rest geometry of one mesh."""

    history = 3
    edge_forces = False  # forces act inside triangles, not along edges: no force loss

    def __init__(self, reference, mesh_pos, cells, node_type, boundary, dt: float, gravity: float, mass=None,
                 loads: str = "external_force") -> None:
        edges = torch.as_tensor(mesh_edges(np.asarray(cells)), dtype=torch.long)
        self.senders = torch.cat([edges[:, 0], edges[:, 1]])
        self.receivers = torch.cat([edges[:, 1], edges[:, 0]])
        self.reference = torch.as_tensor(reference, dtype=torch.float64)
        self.fixed = torch.as_tensor(boundary, dtype=torch.bool)
        self.node_type = torch.nn.functional.one_hot(torch.as_tensor(node_type, dtype=torch.long), NODE_TYPES)
        u = torch.as_tensor(mesh_pos, dtype=torch.float64)
        self.mesh_edge = self._with_norm(u[self.receivers] - u[self.senders])  # (2U, 3)
        self.dt = float(dt)
        self.gravity = float(gravity)
        self.mass = None if mass is None else torch.as_tensor(mass, dtype=torch.float64)  # (N, 3) lumped
        self.loads = loads  # nodal forces (plate), or the free-stream wind at every node (cloth)

    def node_features(
        self, history: torch.Tensor, force: torch.Tensor | None, names: Collection[str] | None = None
    ) -> dict[str, torch.Tensor]:
        make = kinematic_features(history, self.dt)
        lead = history.shape[:-3]
        make["node_type"] = lambda: self.node_type.to(history.dtype).expand(*lead, *self.node_type.shape)
        make["rest_position"] = lambda: self.reference.to(history.dtype).expand(*lead, *self.reference.shape)
        if force is not None:
            make[self.loads] = lambda: force
        return self.selected(names, make)

    def edge_features(self, history: torch.Tensor, names: Collection[str] | None = None) -> dict[str, torch.Tensor]:
        lead = history.shape[:-3]
        # d_j - d_i at n-1 and n, gathered once for every feature that reads it: with a
        # gather per feature the plate's inputs took 0.66 ms of a 4-5 ms rollout step (0.36 now)
        moved = functools.cache(lambda: self._relative(history[..., 1:, :, :]).unbind(-3))
        rest = functools.cache(lambda: self._relative(self.reference.to(history.dtype)))
        return self.selected(names, {
            "mesh_edge": lambda: self.mesh_edge.to(history.dtype).expand(*lead, *self.mesh_edge.shape),
            "world_edge": lambda: self._with_norm(rest() + moved()[1]),
            "prev_world_edge": lambda: self._with_norm(rest() + moved()[0]),
            # An edge's deformation on its own scale: in world_edge it is a part in 1e3-1e5
            # of the rest vector, below what standardisation and float32 leave readable.
            "edge_displacement": lambda: moved()[1],
            "edge_velocity": lambda: velocity(*moved(), self.dt),
        })

    def physical_hidden(self, internal_force: torch.Tensor | None, batch_shape: torch.Size | None = None):
        """The mesh-space edge features, the same for every window (Tables A2-A3)."""
        return self.mesh_edge.expand(*(batch_shape or ()), *self.mesh_edge.shape)

    def _relative(self, displacement: torch.Tensor) -> torch.Tensor:
        """``d_j - d_i`` per edge, ``(..., E, D)``, the leading axes gathered as one (on a
        4-D history torch's index_select took 3 x as long as on the same values in 3-D)."""
        flat = displacement.reshape(-1, *displacement.shape[-2:])
        moved = flat.index_select(1, self.receivers) - flat.index_select(1, self.senders)
        return moved.reshape(*displacement.shape[:-2], *moved.shape[-2:])

    @staticmethod
    def _with_norm(vec: torch.Tensor) -> torch.Tensor:
        return torch.cat([vec, torch.linalg.norm(vec, dim=-1, keepdim=True)], dim=-1)


GRAPH = MeshGraph  # what a checkpoint's graph is rebuilt as


def from_split(data) -> MeshGraph:
    """The graph of a mesh data set (a ``TrajectorySet``)."""
    gravity = np.linalg.norm(np.atleast_1d(np.asarray(data.attrs.get("gravity", 0.0), dtype=float)))
    return MeshGraph(
        data["reference_position"], data["mesh_pos"], data["cells"], data["node_type"], data["boundary"],
        data.attrs["dt"], float(gravity), data.arrays.get("mass"),
        "wind" if "wind" in data.arrays else "external_force",
    )
