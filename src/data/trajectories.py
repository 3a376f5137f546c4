"""Whole trajectories of one split as tensors: what rollouts and evaluations read
(without the data module, which also finds or generates the files)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from src.data.h5 import TrajectorySet

FIRST_START = 2  # a rollout needs the two recorded steps before its start


@dataclass
class Trajectories:
    """Whole trajectories of one split as tensors (float64 displacements, so that
    second differences keep their precision). Fields a scene does not record are None
    or absent: loads (cloth), element forces (meshes), extra node targets (beams)."""

    displacement: torch.Tensor  # (R, T, N, D)
    external_force: torch.Tensor | None  # (R, T, N, D): the loads, or the cloth's wind at every node
    internal_force: torch.Tensor | None  # (R, T, E, k), where the scene has edge forces
    targets: dict[str, torch.Tensor] = field(default_factory=dict)  # name -> (R, T, N, k), e.g. stress

    @classmethod
    def from_split(cls, data: TrajectorySet, targets: tuple[str, ...] = ()) -> "Trajectories":
        def tensor(name: str) -> torch.Tensor | None:
            value = data.arrays.get(name)
            return None if value is None else torch.from_numpy(value.astype(np.float64))

        extra = {}
        for name in targets:
            value = tensor(name)
            if value is not None:
                extra[name] = value if value.dim() == 4 else value[..., None]
        loads, wind = tensor("external_force"), tensor("wind")
        if loads is None and wind is not None:  # the cloth's free stream (R, T, 3), prescribed as the
            # plate's loads are: the same vector at every node (MeshGraph.loads = "wind")
            loads = wind[:, :, None].expand(-1, -1, data["mesh_pos"].shape[0], -1).contiguous()
        return cls(tensor("displacement"), loads, tensor("internal_force"), extra)

    @property
    def steps(self) -> int:
        return self.displacement.shape[1]

    def map(self, fn) -> "Trajectories":
        """The same trajectories with ``fn`` applied to every time series."""
        keep = lambda x: None if x is None else fn(x)  # noqa: E731
        return Trajectories(
            fn(self.displacement), keep(self.external_force), keep(self.internal_force),
            {k: fn(v) for k, v in self.targets.items()},
        )

    def to(self, device: torch.device) -> "Trajectories":
        return self.map(lambda x: x.to(device))

    def windows(self, starts: list[int], horizon: int) -> "Trajectories":
        """Every trajectory cut at every start into a window beginning two steps before it
        (so each window's rollout starts at FIRST_START), stacked start by start along the
        trajectory axis, so that one batched rollout covers all."""
        if min(starts) < FIRST_START or max(starts) + horizon >= self.steps:
            raise ValueError(f"rollouts of {horizon} steps from {starts} do not fit trajectories of {self.steps} steps")
        return self.map(lambda x: torch.cat([x[:, s - FIRST_START : s + horizon + 1] for s in starts]))
