"""Graph representation of a beam (paper Sec. 3.2.1): each element is a pair of
opposite directed edges; node, edge, global and hidden-state features are computed
here from displacement histories, so the networks never see the scene's physics.

All features are functions of a displacement history ``(..., 3, N, 3)`` holding
steps (n-2, n-1, n), and of the loads at n, so training windows and rollouts share
one code path.
"""

from __future__ import annotations

from collections.abc import Collection

import torch

from src.graphs.fixed import FixedGraph
from src.graphs.history import KINEMATIC_FEATURES, kinematic_features

# Feature name -> channels.
NODE_FEATURES = {
    **KINEMATIC_FEATURES,
    "boundary": 3,  # fixed flags b, Eq. 5 (Vd)
    "external_force": 3,  # Ve, Eq. 5
}
EDGE_FEATURES = {"chord": 3, "prev_chord": 3}  # (cos beta, sin beta, delta l) at n and n-1, Eq. 6
GLOBAL_FEATURES = {"gravity": 1, "dt": 1}  # u, Eq. 4
HIDDEN_SIZE = 6  # element end forces on sender and receiver, Eq. 7
OUTPUT_SIZE = 3  # node accelerations (x, y, rotation)
EXTRA_TARGETS: dict[str, int] = {}  # node outputs besides accelerations


class BeamGraph(FixedGraph):
    """Fixed topology and reference geometry of one beam; tensors on one device."""

    history = 3  # steps of displacement every feature set may use: n-2, n-1, n
    edge_forces = True  # element end forces are recorded: the force loss is defined

    def __init__(self, reference, elements, boundary, dt: float, gravity: float, mass=None) -> None:
        as_tensor = lambda a, dtype: torch.as_tensor(a, dtype=dtype)  # noqa: E731
        self.reference = as_tensor(reference, torch.float64)  # (N, 2)
        elements = as_tensor(elements, torch.long)  # (E, 2) sender, receiver
        self.elements = elements
        self.senders = torch.cat([elements[:, 0], elements[:, 1]])  # (2E,)
        self.receivers = torch.cat([elements[:, 1], elements[:, 0]])
        self.fixed = as_tensor(boundary, torch.bool)  # (N, 3)
        chord = self.reference[self.receivers] - self.reference[self.senders]
        self.rest_length = torch.linalg.norm(chord, dim=-1)
        self.dt = float(dt)
        self.gravity = float(gravity)
        self.mass = None if mass is None else as_tensor(mass, torch.float64)  # (N, 3) lumped, per dof

    def node_features(
        self, history: torch.Tensor, force: torch.Tensor | None, names: Collection[str] | None = None
    ) -> dict[str, torch.Tensor]:
        """``history (..., 3, N, 3)``, ``force (..., N, 3)`` -> named ``(..., N, c)``."""
        make = kinematic_features(history, self.dt)
        make["boundary"] = lambda: self.fixed.to(history.dtype).expand(*history.shape[:-3], *self.fixed.shape)
        if force is not None:
            make["external_force"] = lambda: force
        return self.selected(names, make)

    def edge_features(self, history: torch.Tensor, names: Collection[str] | None = None) -> dict[str, torch.Tensor]:
        return self.selected(names, {
            "chord": lambda: self._chord(history[..., 2, :, :]),
            "prev_chord": lambda: self._chord(history[..., 1, :, :]),
        })

    def physical_hidden(self, internal_force: torch.Tensor, batch_shape: torch.Size | None = None) -> torch.Tensor:
        """Eq. 7: element end forces ``(..., E, 6)`` -> per directed edge ``(..., 2E, 6)``,
        forward edges as stored, reverse edges with sender and receiver halves swapped.
        The same map gives the force-loss target (Eq. 12)."""
        swapped = torch.cat([internal_force[..., 3:], internal_force[..., :3]], dim=-1)
        return torch.cat([internal_force, swapped], dim=-2)

    def _chord(self, displacement: torch.Tensor) -> torch.Tensor:
        pos = self.reference.to(displacement.dtype) + displacement[..., :2]
        vec = pos.index_select(-2, self.receivers) - pos.index_select(-2, self.senders)
        length = torch.linalg.norm(vec, dim=-1, keepdim=True)
        return torch.cat([vec / length, length - self.rest_length.to(displacement.dtype)[:, None]], dim=-1)


GRAPH = BeamGraph  # what a checkpoint's graph is rebuilt as


def from_split(data) -> BeamGraph:
    """The graph of a beam data set (a ``TrajectorySet``)."""
    return BeamGraph(
        data["reference_position"], data["elements"], data["boundary"], data.attrs["dt"], data.attrs["gravity"],
        data.arrays.get("mass"),
    )
