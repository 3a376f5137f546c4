"""Per-feature statistics of a training split, for standardisation."""

from __future__ import annotations

from collections import defaultdict

import torch

from src.kinematics import acceleration

Statistics = dict[str, tuple[torch.Tensor, torch.Tensor]]


class RunningMoments:
    """Mean and standard deviation per channel over many arrays, in float64."""

    def __init__(self) -> None:
        self.count = 0
        self.total: torch.Tensor | None = None
        self.squares: torch.Tensor | None = None

    def add(self, x: torch.Tensor, mask: torch.Tensor | None = None) -> None:
        """Accumulate ``x (..., c)``; ``mask`` (broadcastable to x) selects entries."""
        x = x.to(torch.float64)
        weight = torch.ones_like(x) if mask is None else mask.to(torch.float64).expand_as(x)
        flat_x, flat_w = x.reshape(-1, x.shape[-1]), weight.reshape(-1, x.shape[-1])
        total, squares = (flat_x * flat_w).sum(0), (flat_x * flat_x * flat_w).sum(0)
        counts = flat_w.sum(0)
        if self.total is None:
            self.total, self.squares, self.count = total, squares, counts
        else:
            self.total, self.squares, self.count = self.total + total, self.squares + squares, self.count + counts

    def result(self) -> tuple[torch.Tensor, torch.Tensor]:
        count = torch.as_tensor(self.count).clamp_min(1)
        mean = self.total / count
        var = (self.squares / count - mean * mean).clamp_min(0)
        return mean, var.sqrt()


def feature_statistics(graph, trajectories) -> Statistics:
    """Mean and std of every node, edge and global feature the graph offers, of the
    target accelerations (free degrees of freedom only; and, where the graph knows its
    masses and there are loads, of the accelerations less M^-1 F), of the physical hidden states
    and of any extra targets, over all predicted steps n = 2 .. T-2 of every training
    trajectory."""
    moments: dict[str, RunningMoments] = defaultdict(RunningMoments)
    free = ~graph.fixed
    steps = trajectories.steps
    loads = trajectories.external_force
    for i in range(trajectories.displacement.shape[0]):
        d = trajectories.displacement[i]
        history = torch.stack([d[0 : steps - 3], d[1 : steps - 2], d[2 : steps - 1]], dim=1)
        force = None if loads is None else loads[i, 2 : steps - 1]
        for name, x in {**graph.node_features(history, force), **graph.edge_features(history)}.items():
            moments[name].add(x)
        accel = acceleration(d[1 : steps - 2], d[2 : steps - 1], d[3:steps], graph.dt)
        moments["acceleration"].add(accel, free)
        if force is not None and graph.loads_are_forces:  # what is left to learn when the loads go through M^-1
            moments["acceleration_less_loads"].add(accel - graph.load_acceleration(force), free)
        forces = None if trajectories.internal_force is None else trajectories.internal_force[i]
        moments["hidden"].add(graph.physical_hidden(forces, torch.Size([1])))
        for name, values in trajectories.targets.items():
            moments[name].add(values[i, 3:])
    stats = {name: m.result() for name, m in moments.items()}
    for name, value in graph.global_features(torch.Size([1]), torch.float64).items():
        stats[name] = (value[0], torch.zeros_like(value[0]))
    return stats
