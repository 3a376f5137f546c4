"""What the beam and mesh graphs share: one fixed topology with its reference geometry,
whose tensors move between devices together."""

from __future__ import annotations

import copy
from collections.abc import Callable, Collection

import torch


class FixedGraph:
    """Directed edges ``senders[e] -> receivers[e]`` over ``reference (N, dims)`` nodes,
    with the time step and gravity every scene's global features hold."""

    senders: torch.Tensor
    receivers: torch.Tensor
    reference: torch.Tensor
    dt: float
    gravity: float
    mass: torch.Tensor | None  # (N, D) lumped mass per degree of freedom, where the data record it
    loads: str = "external_force"  # what the prescribed per-node input is: nodal forces, or the wind

    @property
    def loads_are_forces(self) -> bool:
        """Whether M^-1 times the loads is an acceleration (``load_acceleration``)."""
        return self.loads == "external_force" and self.mass is not None

    def load_acceleration(self, force: torch.Tensor) -> torch.Tensor:
        """What the loads alone accelerate, M^-1 F(n), ``(..., N, D)``: with a lumped mass
        the part of a(n) = M^-1 (F(n) - internal and damping forces) that needs no learning
        (exact for the explicit scheme at one substep per recorded step)."""
        mass = self.mass.to(force.dtype)
        return torch.where(mass > 0, force / mass.clamp_min(torch.finfo(force.dtype).tiny), torch.zeros_like(force))

    @property
    def n_nodes(self) -> int:
        return self.reference.shape[0]

    @property
    def n_edges(self) -> int:
        return self.senders.shape[0]

    @property
    def device(self) -> torch.device:
        return self.reference.device

    def to(self, device: torch.device | str) -> "FixedGraph":
        """A copy with every tensor on ``device``; this graph, which the data module
        shares, stays where it is."""
        moved = copy.copy(self)
        for name, value in vars(self).items():
            if isinstance(value, torch.Tensor):
                setattr(moved, name, value.to(device))
        return moved

    def state(self) -> dict[str, torch.Tensor | float]:
        """Everything the graph holds, tensors and numbers, as a checkpoint stores it."""
        return dict(vars(self))

    @classmethod
    def from_state(cls, state: dict[str, torch.Tensor | float]) -> "FixedGraph":
        """The graph ``state`` was taken from."""
        graph = cls.__new__(cls)
        vars(graph).update(state)
        return graph

    @staticmethod
    def selected(names: Collection[str] | None, make: dict[str, Callable[[], torch.Tensor]]) -> dict[str, torch.Tensor]:
        """The features ``names`` (all where None), each made only when asked for: every one
        costs work over all nodes or edges at every step, and a model reads only some."""
        return {name: fn() for name, fn in make.items() if names is None or name in names}

    def global_features(self, batch_shape: torch.Size, dtype: torch.dtype) -> dict[str, torch.Tensor]:
        return {
            name: torch.full((*batch_shape, 1), value, dtype=dtype, device=self.device)
            for name, value in (("gravity", self.gravity), ("dt", self.dt))
        }
