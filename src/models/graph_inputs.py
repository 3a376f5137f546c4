"""What a simulator network receives at one time step: dense batched graphs."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from src.models.incidence import EdgeIndex


@dataclass
class StepInputs:
    """Standardised inputs of one step for ``B`` graphs of one fixed topology."""

    node: torch.Tensor  # (B, N, node features)
    force: torch.Tensor  # (B, N, force features): loads, known at every step
    edge: torch.Tensor  # (B, E, edge features)
    globals: torch.Tensor  # (B, global features), possibly (B, 0)
    edges: EdgeIndex  # the directed edges, with the gathers and sums between nodes and edges


def select_step(x: StepInputs, step: int) -> StepInputs:
    """The inputs of one time step from inputs with a time axis ``(B, W, ...)``."""
    return StepInputs(x.node[:, step], x.force[:, step], x.edge[:, step], x.globals[:, step], x.edges)


def step_by_step(step, x: StepInputs, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``step(inputs, hidden) -> (outputs, hidden)`` over inputs with a time axis
    ``(B, W, ...)``, one step after another: the outputs ``(B, W, ...)`` and the last hidden."""
    outputs = []
    for k in range(x.node.shape[1]):
        out, hidden = step(select_step(x, k), hidden)
        outputs.append(out)
    return torch.stack(outputs, 1), hidden


def flatten_time(x: StepInputs) -> StepInputs:
    """``(B, W, ...)`` -> ``(B * W, ...)``, for networks without memory."""
    return StepInputs(
        x.node.flatten(0, 1),
        x.force.flatten(0, 1),
        x.edge.flatten(0, 1),
        x.globals.flatten(0, 1),
        x.edges,
    )
