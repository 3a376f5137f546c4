"""A toy network, to show what a new model needs (docs/adding_a_model.md): this file (in
src/models/ for a real one), its config (model/toy.yaml: conf/model/ for a real one) and
its test (tests/test_adding_a_model.py). Nothing else in the harness changes.

One linear map from a node's inputs and the sum of its incoming edges' inputs to its
output: one message-passing step without hidden layers or memory.
"""

from __future__ import annotations

import torch
from torch import nn

from src.models.graph_inputs import StepInputs, flatten_time


class LinearMessagePassing(nn.Module):
    hidden_size = 0  # no recurrent state

    def __init__(self, node_in: int, force_in: int, edge_in: int, global_in: int, out: int) -> None:
        super().__init__()
        self.linear = nn.Linear(node_in + force_in + global_in + edge_in, out)

    def step(self, x: StepInputs, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        glob = x.globals[:, None, :].expand(*x.node.shape[:2], x.globals.shape[-1])
        inputs = torch.cat([x.node, x.force, glob, x.edges.aggregate(x.edge)], dim=-1)
        return self.linear(inputs), hidden

    def unroll(self, x: StepInputs, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        b, w = x.node.shape[:2]
        out, _ = self.step(flatten_time(x), hidden.repeat_interleave(w, 0))
        return out.reshape(b, w, *out.shape[1:]), hidden
