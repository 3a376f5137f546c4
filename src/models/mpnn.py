"""Baseline I: the GNS / MeshGraphNets encode-process-decode network.

MLP encoders to a 128-wide latent, ``message_passing`` processor blocks with
unshared weights (edge update from the edge and its two nodes, node update from the
node and the sum of its incoming edges, both residual and layer-normalised), and an
MLP decoder to accelerations. It has no memory: ``step`` ignores and returns the
state, so rollouts treat it like Piers.
"""

from __future__ import annotations

import torch
from torch import nn

from src.models.dense import linear
from src.models.graph_inputs import StepInputs, flatten_time
from src.models.incidence import EdgeIndex, split_by_ends
from src.models.mlp import MLP, mlp


class EncodeProcessDecode(nn.Module):
    hidden_size = 0  # no recurrent state

    def __init__(
        self,
        node_in: int,
        force_in: int,
        edge_in: int,
        global_in: int,
        out: int,
        latent: int,
        width: int,
        layers: int,
        message_passing: int,
        layer_norm: bool = True,
    ) -> None:
        super().__init__()
        self.node_encoder = mlp(node_in + force_in + global_in, width, layers, latent, layer_norm=layer_norm)
        self.edge_encoder = mlp(edge_in, width, layers, latent, layer_norm=layer_norm)
        self.edge_blocks = nn.ModuleList(
            mlp(3 * latent, width, layers, latent, layer_norm=layer_norm) for _ in range(message_passing)
        )
        self.node_blocks = nn.ModuleList(
            mlp(2 * latent, width, layers, latent, layer_norm=layer_norm) for _ in range(message_passing)
        )
        self.decoder = mlp(latent, width, layers, out)
        self.widest = max(width, latent)

    def activation_size(self, n_nodes: int, n_edges: int, steps: int = 1) -> int:
        """Entries of one graph's largest activation in a pass over ``steps`` steps: a layer
        on every edge, for all steps at once (``unroll``)."""
        return steps * max(n_nodes, n_edges) * self.widest

    def step(self, x: StepInputs, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        b, n = x.node.shape[:2]
        glob = x.globals[:, None, :].expand(b, n, x.globals.shape[-1])
        v = self.node_encoder(torch.cat([x.node, x.force, glob], dim=-1))
        e = self.edge_encoder(x.edge)
        for edge_block, node_block in zip(self.edge_blocks, self.node_blocks):
            e = e + self._edge_update(edge_block, e, v, x.edges)
            v = v + node_block(torch.cat([v, x.edges.aggregate(e)], dim=-1))
        return self.decoder(v), hidden

    @staticmethod
    def _edge_update(block: MLP, e: torch.Tensor, v: torch.Tensor, edges: EdgeIndex) -> torch.Tensor:
        """``block`` on each edge's concatenated (edge, sender, receiver) latents, its first
        linear map applied in parts: the edge's share, and the end nodes' shares computed at
        the nodes (N rows, not E) and moved to the edges by one gather. The same sums,
        without the (E, 3 latent) copy and with a third of the first layer's edge FLOPs."""
        first = block[0]
        edge_w, ends_w = split_by_ends(first.weight, v.shape[-1])
        ends = linear(v, ends_w).unflatten(-1, (2, -1))  # (B, N, 2, width)
        rows = linear(e.flatten(0, -2), edge_w, first.bias)
        rows += edges.from_ends(ends).flatten(0, -2)
        return block.after_first(rows).unflatten(0, e.shape[:-1])

    def unroll(self, x: StepInputs, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Inputs with a time axis ``(B, W, ...)``: without memory, all steps at once."""
        b, w = x.node.shape[:2]
        accel, _ = self.step(flatten_time(x), hidden.repeat_interleave(w, 0))
        return accel.reshape(b, w, *accel.shape[1:]), hidden
