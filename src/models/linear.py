"""The linear oracle: the floor a learned simulator must clear (every table's row).

Ridge regression, solved in closed form on the training windows, from the standardised
inputs a one-step message-passing model sees (a node's features, its loads, the global
attributes and the sum of its incoming edges' features: one hop of sum aggregation) to
the same standardised targets the networks learn (accelerations on the free degrees of
freedom, extra node targets such as the plate's stress). It has no hidden layer and no
memory; it rolls out through the same code as the networks.
"""

from __future__ import annotations

from collections.abc import Iterable

import torch
from torch import nn

from src.models.dense import Linear
from src.models.graph_inputs import StepInputs, flatten_time


class LinearOracle(nn.Module):
    hidden_size = 0  # no recurrent state
    closed_form = True  # solved by ``fit``, not trained (src/run.py)

    def __init__(self, node_in: int, force_in: int, edge_in: int, global_in: int, out: int, ridge: float) -> None:
        super().__init__()
        self.linear = Linear(node_in + force_in + global_in + edge_in, out)
        self.ridge = float(ridge)

    def features(self, x: StepInputs) -> torch.Tensor:
        """Each node's regressors ``(..., N, F)``, with or without a time axis."""
        glob = x.globals[..., None, :].expand(*x.node.shape[:-1], x.globals.shape[-1])
        return torch.cat([x.node, x.force, glob, x.edges.aggregate(x.edge)], dim=-1)

    def step(self, x: StepInputs, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.linear(self.features(x)), hidden

    def unroll(self, x: StepInputs, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        b, w = x.node.shape[:2]
        out, _ = self.step(flatten_time(x), hidden.repeat_interleave(w, 0))
        return out.reshape(b, w, *out.shape[1:]), hidden

    @torch.no_grad()
    def fit(self, rows: Iterable[tuple[torch.Tensor, torch.Tensor, torch.Tensor]]) -> None:
        """Solve for the weights from batches of ``(features (..., F), targets (..., K),
        mask (..., K))``: each output on the rows its mask selects (a fixed degree of
        freedom has no acceleration to learn), with a ridge of ``ridge`` x the mean of each
        normal matrix's diagonal, in float64 with an intercept."""
        gram = moment = None
        for x, y, mask in rows:
            x = torch.cat([x.reshape(-1, x.shape[-1]), torch.ones(x[..., :1].numel(), 1)], -1).double()
            y, mask = y.reshape(-1, y.shape[-1]).double(), mask.reshape(-1, mask.shape[-1]).double()
            weighted = mask.t()[:, :, None] * x[None]  # (K, R, F+1): each output's rows
            gram = (0 if gram is None else gram) + torch.einsum("krf,rg->kfg", weighted, x)
            moment = (0 if moment is None else moment) + torch.einsum("krf,rk->kf", weighted, y)
        scale = torch.diagonal(gram, dim1=1, dim2=2).mean(-1).clamp_min(1e-300)
        eye = torch.eye(gram.shape[-1], dtype=gram.dtype)
        solution = torch.linalg.solve(gram + self.ridge * scale[:, None, None] * eye, moment[..., None])[..., 0]
        self.linear.weight.copy_(solution[:, :-1])
        self.linear.bias.copy_(solution[:, -1])
