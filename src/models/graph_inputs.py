"""What a simulator network receives at one time step: dense batched graphs."""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class StepInputs:
    """Standardised inputs of one step for ``B`` graphs of one fixed topology."""

    node: torch.Tensor  # (B, N, node features)
    force: torch.Tensor  # (B, N, force features): loads, known at every step
    edge: torch.Tensor  # (B, E, edge features)
    globals: torch.Tensor  # (B, global features), possibly (B, 0)
    senders: torch.Tensor  # (E,) node index of each directed edge's sender
    receivers: torch.Tensor  # (E,)


def aggregate(messages: torch.Tensor, receivers: torch.Tensor, n_nodes: int) -> torch.Tensor:
    """Sum edge messages ``(..., E, c)`` into their receivers: ``(..., N, c)``."""
    out = messages.new_zeros(*messages.shape[:-2], n_nodes, messages.shape[-1])
    return out.index_add_(messages.dim() - 2, receivers, messages)


def select_step(x: StepInputs, step: int) -> StepInputs:
    """The inputs of one time step from inputs with a time axis ``(B, W, ...)``."""
    return StepInputs(x.node[:, step], x.force[:, step], x.edge[:, step], x.globals[:, step], x.senders, x.receivers)


def flatten_time(x: StepInputs) -> StepInputs:
    """``(B, W, ...)`` -> ``(B * W, ...)``, for networks without memory."""
    return StepInputs(
        x.node.flatten(0, 1),
        x.force.flatten(0, 1),
        x.edge.flatten(0, 1),
        x.globals.flatten(0, 1),
        x.senders,
        x.receivers,
    )
