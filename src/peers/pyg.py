"""Piers and Baseline I on PyTorch Geometric: each batch of B graphs one disjoint graph of
B N nodes and B E edges (``edge_index`` offset per graph, as ``torch_geometric.data.Batch``
builds it), Baseline I's processor a ``MessagePassing`` layer per block (MeshGraphNets in
PyG), Piers' edge update ``nn.GRUCell`` on the edges with its sums by ``MessagePassing``'s
add aggregation. The same equations and parameters as ours."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn
from torch_geometric.nn import MessagePassing

from src.models.graph_inputs import StepInputs, step_by_step
from src.peers.plain import mlp


def batched_edge_index(x: StepInputs, graphs: int) -> torch.Tensor:
    """``(2, graphs E)``: each graph's (sender, receiver) pairs offset by its first node."""
    single = torch.stack([x.edges.senders, x.edges.receivers])
    offsets = torch.arange(graphs, device=single.device).repeat_interleave(single.shape[1]) * x.edges.n_nodes
    return single.repeat(1, graphs) + offsets


class SumAtReceivers(MessagePassing):
    """Edge features summed into their target nodes (``aggr="add"``, flow source -> target)."""

    def __init__(self) -> None:
        super().__init__(aggr="add")

    def forward(self, edge_index: torch.Tensor, values: torch.Tensor, n_nodes: int) -> torch.Tensor:
        return self.propagate(edge_index, values=values, size=(n_nodes, n_nodes))

    def message(self, values: torch.Tensor) -> torch.Tensor:
        return values


class ProcessorBlock(MessagePassing):
    """One MeshGraphNets block: the edge update from (edge, sender, receiver), residual, and
    the node update from (node, summed incoming edges), residual."""

    def __init__(self, latent: int, width: int, layers: int, layer_norm: bool) -> None:
        super().__init__(aggr="add")
        self.edge_mlp = mlp(3 * latent, width, layers, latent, layer_norm)
        self.node_mlp = mlp(2 * latent, width, layers, latent, layer_norm)

    def forward(self, v: torch.Tensor, e: torch.Tensor, edge_index: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        sender, receiver = edge_index
        e = e + self.edge_mlp(torch.cat([e, v[sender], v[receiver]], dim=-1))
        summed = self.propagate(edge_index, e=e, size=(v.shape[0], v.shape[0]))
        return v + self.node_mlp(torch.cat([v, summed], dim=-1)), e

    def message(self, e: torch.Tensor) -> torch.Tensor:
        return e


class PygEncodeProcessDecode(nn.Module):
    hidden_size = 0

    def __init__(self, node_in: int, force_in: int, edge_in: int, global_in: int, out: int, latent: int, width: int,
                 layers: int, message_passing: int, layer_norm: bool = True, **_: object) -> None:
        super().__init__()
        self.node_encoder = mlp(node_in + force_in + global_in, width, layers, latent, layer_norm)
        self.edge_encoder = mlp(edge_in, width, layers, latent, layer_norm)
        self.blocks = nn.ModuleList(ProcessorBlock(latent, width, layers, layer_norm) for _ in range(message_passing))
        self.decoder = mlp(latent, width, layers, out)

    def step(self, x: StepInputs, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        b, n = x.node.shape[:2]
        glob = x.globals[:, None, :].expand(b, n, x.globals.shape[-1])
        v = self.node_encoder(torch.cat([x.node, x.force, glob], dim=-1).reshape(b * n, -1))
        e = self.edge_encoder(x.edge.reshape(b * x.edges.n_edges, -1))
        edge_index = batched_edge_index(x, b)
        for block in self.blocks:
            v, e = block(v, e, edge_index)
        return self.decoder(v).reshape(b, n, -1), hidden

    def unroll(self, x: StepInputs, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return step_by_step(self.step, x, hidden)


class PygPiers(nn.Module):
    def __init__(self, node_in: int, force_in: int, edge_in: int, global_in: int, out: int, hidden_size: int,
                 node_size: int, width: int, layers: int, message_passing: int, frame: Sequence[int] = (),
                 **_: object) -> None:
        super().__init__()
        self.encode = nn.Identity() if node_in == node_size else nn.Linear(node_in, node_size)
        self.gru = nn.GRUCell(edge_in + 2 * node_size, hidden_size)
        self.frame = list(frame)
        self.node_update = mlp(node_size + force_in + hidden_size * (1 + len(self.frame)) + global_in, width, layers,
                               node_size)
        self.decoder = mlp(node_size, width, layers, out)
        self.sum = SumAtReceivers()
        self.hidden_size, self.message_passing = hidden_size, message_passing

    def step(self, x: StepInputs, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        b, n = x.node.shape[:2]
        edge_index = batched_edge_index(x, b)
        sender, receiver = edge_index
        z = self.encode(x.node.reshape(b * n, -1))
        force, edge = x.force.reshape(b * n, -1), x.edge.reshape(b * x.edges.n_edges, -1)
        glob = x.globals.repeat_interleave(n, 0)
        h = hidden.reshape(b * x.edges.n_edges, -1)
        for _ in range(self.message_passing):
            h = self.gru(torch.cat([edge, z[sender], z[receiver]], dim=-1), h)
            messages = torch.cat([h, (h[:, :, None] * edge[:, None, self.frame]).flatten(1)], dim=-1)
            z = self.node_update(torch.cat([z, force, self.sum(edge_index, messages, b * n), glob], dim=-1))
        return self.decoder(z).reshape(b, n, -1), h.reshape(b, x.edges.n_edges, -1)

    def unroll(self, x: StepInputs, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return step_by_step(self.step, x, hidden)
