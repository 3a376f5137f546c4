"""Piers and Baseline I in plain eager PyTorch: gathers by indexing, sums by ``index_add_``,
``nn.GRUCell`` one time step after another, ``nn.Sequential`` MLPs; no fused kernel, no
sparse incidence products, no batch grouping. The same equations and parameters as
``src/models/piers.py`` and ``src/models/mpnn.py``."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from src.models.graph_inputs import StepInputs, step_by_step


def mlp(inputs: int, width: int, layers: int, outputs: int, layer_norm: bool = False) -> nn.Sequential:
    sizes = [inputs] + [width] * layers
    modules: list[nn.Module] = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        modules += [nn.Linear(a, b), nn.ReLU()]
    modules.append(nn.Linear(sizes[-1], outputs))
    if layer_norm:
        modules.append(nn.LayerNorm(outputs))
    return nn.Sequential(*modules)


def sum_at_receivers(values: torch.Tensor, receivers: torch.Tensor, n_nodes: int) -> torch.Tensor:
    """Edge values ``(B, E, C)`` summed into their receiving nodes: ``(B, N, C)``."""
    return values.new_zeros(values.shape[0], n_nodes, values.shape[-1]).index_add_(1, receivers, values)


class PlainPiers(nn.Module):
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
        self.hidden_size, self.message_passing = hidden_size, message_passing

    def step(self, x: StepInputs, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        senders, receivers = x.edges.senders, x.edges.receivers
        z = self.encode(x.node)
        glob = x.globals[:, None, :].expand(*z.shape[:2], x.globals.shape[-1])
        b, e = hidden.shape[:2]
        for _ in range(self.message_passing):
            gru_in = torch.cat([x.edge, z[:, senders], z[:, receivers]], dim=-1)
            hidden = self.gru(gru_in.reshape(b * e, -1), hidden.reshape(b * e, -1)).reshape(b, e, -1)
            messages = torch.cat([hidden, (hidden[..., None] * x.edge[..., None, self.frame]).flatten(-2)], dim=-1)
            summed = sum_at_receivers(messages, receivers, z.shape[1])
            z = self.node_update(torch.cat([z, x.force, summed, glob], dim=-1))
        return self.decoder(z), hidden

    def unroll(self, x: StepInputs, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return step_by_step(self.step, x, hidden)


class PlainEncodeProcessDecode(nn.Module):
    hidden_size = 0

    def __init__(self, node_in: int, force_in: int, edge_in: int, global_in: int, out: int, latent: int, width: int,
                 layers: int, message_passing: int, layer_norm: bool = True, **_: object) -> None:
        super().__init__()
        self.node_encoder = mlp(node_in + force_in + global_in, width, layers, latent, layer_norm)
        self.edge_encoder = mlp(edge_in, width, layers, latent, layer_norm)
        self.edge_blocks = nn.ModuleList(mlp(3 * latent, width, layers, latent, layer_norm)
                                         for _ in range(message_passing))
        self.node_blocks = nn.ModuleList(mlp(2 * latent, width, layers, latent, layer_norm)
                                         for _ in range(message_passing))
        self.decoder = mlp(latent, width, layers, out)

    def step(self, x: StepInputs, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        senders, receivers = x.edges.senders, x.edges.receivers
        glob = x.globals[:, None, :].expand(*x.node.shape[:2], x.globals.shape[-1])
        v = self.node_encoder(torch.cat([x.node, x.force, glob], dim=-1))
        e = self.edge_encoder(x.edge)
        for edge_block, node_block in zip(self.edge_blocks, self.node_blocks):
            e = e + edge_block(torch.cat([e, v[:, senders], v[:, receivers]], dim=-1))
            v = v + node_block(torch.cat([v, sum_at_receivers(e, receivers, v.shape[1])], dim=-1))
        return self.decoder(v), hidden

    def unroll(self, x: StepInputs, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return step_by_step(self.step, x, hidden)
