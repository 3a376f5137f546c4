"""Piers: the physics-informed edge recurrent cell (paper Eq. 8-11, Algorithm 1).

Per message-passing step a GRU updates every edge's hidden state (the element's
internal forces, standardised) from the edge input and the states of its sender
and receiver (Eq. 9; loads are left out there), the updated hidden states are summed
at the receivers, and an MLP updates each node from its state, its loads, that sum
and the global attributes (Eq. 10). After the last step an MLP decodes node
accelerations (Eq. 11). The hidden state carries over to the next time step. With
``frame`` columns of the edge input (the beam's chord), the node update also gets the
sums of the hidden states times each of them (``_frame``): not in the paper.

The raw edge input E(n) enters every message-passing step (Eq. 9); Algorithm 1's
overwrite of E by the GRU output would feed the hidden state in twice.

With one message-passing step and teacher forcing, the GRU's inputs at every step of
a window are known in advance and nothing feeds back into them but the hidden state,
so ``unroll`` runs the GRU over the whole window in one call and the node update and
decoder over all steps at once; with more steps only the message passing loops over time.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from src.models.dense import Linear, linear
from src.models.graph_inputs import StepInputs, select_step
from src.models.gru import EdgeGRU, receiver_sums
from src.models.incidence import split_by_ends
from src.models.mlp import mlp


class Piers(nn.Module):
    def __init__(
        self,
        node_in: int,
        force_in: int,
        edge_in: int,
        global_in: int,
        out: int,
        hidden_size: int,
        node_size: int,
        width: int,
        layers: int,
        message_passing: int,
        fused_gru: bool = True,
        frame: Sequence[int] = (),
    ) -> None:
        super().__init__()
        # The node update outputs node_size channels that replace the node state; when
        # the raw node input has another size a linear map brings it to node_size.
        self.encode = nn.Identity() if node_in == node_size else Linear(node_in, node_size)
        self.gru = EdgeGRU(edge_in + 2 * node_size, hidden_size, fused_gru)
        self.frame = list(frame)
        messages = hidden_size * (1 + len(self.frame))
        self.node_update = mlp(node_size + force_in + messages + global_in, width, layers, node_size)
        self.decoder = mlp(node_size, width, layers, out)
        self.hidden_size = hidden_size
        self.node_size = node_size
        self.width = width
        self.message_passing = message_passing

    def activation_size(self, n_nodes: int, n_edges: int, steps: int = 1) -> int:
        """Entries of one graph's largest activation in a pass over ``steps`` steps: the
        MLPs' widest layer on the nodes, or on the edges the GRU's gates or the states
        times the frame columns, for all steps at once (``unroll`` encodes, decodes and,
        with one message-passing step, updates the nodes over the whole window)."""
        return max(n_nodes * self.width, n_edges * max(3, 1 + len(self.frame)) * self.hidden_size) * steps

    def step(self, x: StepInputs, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One time step: ``hidden (B, E, hidden_size)`` -> accelerations, new hidden."""
        edge_gates, ends_map = self._edge_gates(x.edge)
        z, hidden = self._message_passing(x, self.encode(x.node), edge_gates, ends_map, hidden)
        return self.decoder(z), hidden

    def unroll(self, x: StepInputs, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Teacher-forced pass over inputs with a time axis ``(B, W, ...)``. What does not
        depend on the hidden state (the node encoding, the edge inputs' gate share, the
        decoder) runs over all steps at once; only the message passing loops over time,
        and with one step not even that."""
        z = self.encode(x.node)
        if self.message_passing == 1:
            sequence = self._edge_sequence(x, z, hidden)  # (B, W, E, hidden)
            z = self._node_update(x, z, receiver_sums(x.edges, sequence, self._frame(x)))
            return self.decoder(z), sequence[:, -1]
        edge_gates, ends_map = self._edge_gates(x.edge.transpose(0, 1))  # time first: each step's is contiguous
        states = []
        # unbind, not indexing: its backward stacks the steps' gradients once, where each
        # index's would write a zero tensor of the whole window
        for k, (z_k, gates_k) in enumerate(zip(z.unbind(1), edge_gates.unbind(0))):
            z_k, hidden = self._message_passing(select_step(x, k), z_k, gates_k, ends_map, hidden)
            states.append(z_k)
        return self.decoder(torch.stack(states, 1)), hidden

    def _edge_gates(self, edge: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The GRU input's linear map in parts: the edge input's share ``(..., E, 3 hidden)``
        (with the bias), computed once per time step, and the end nodes' map, applied at
        the nodes (N rows, not E) and moved to the edges by one gather: the same gates as
        the concatenated input's."""
        edge_w, ends_w = split_by_ends(self.gru.weight_ih_l0, self.node_size)
        # The ends' map as (node_size, 2 x 3 hidden) rows, handed to ``linear`` as its
        # transpose (a view): the backward product of the node states' gradient then reads it
        # column-major, which at a few node channels MKL runs 3-4 x faster than row-major (a
        # Piers training iteration on the beam 4-9 % faster)
        return linear(edge, edge_w, self.gru.bias_ih_l0), ends_w.t().contiguous()

    def _message_passing(
        self, x: StepInputs, z: torch.Tensor, edge_gates: torch.Tensor, ends_map: torch.Tensor, hidden: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Eq. 9-10 ``message_passing`` times within one time step: node states, hidden."""
        frame = self._frame(x)
        for _ in range(self.message_passing):
            ends = linear(z, ends_map.t()).unflatten(-1, (2, -1))  # (B, N, 2, 3 hidden)
            hidden, summed = self.gru.edge_step(edge_gates, ends, hidden, x.edges, frame)
            z = self._node_update(x, z, summed)
        return z, hidden

    def _frame(self, x: StepInputs) -> torch.Tensor | None:
        """The edge input's frame columns. An element's forces are in its own frame and the
        node's acceleration in the world's: a sum of plain states cannot turn each
        element's forces by its chord before adding them, the sums of the states times the
        chord's (cos, sin) give the node update's first layer what it needs to (N cos - V
        sin, ...)."""
        return x.edge[..., self.frame] if self.frame else None

    def _edge_sequence(self, x: StepInputs, z: torch.Tensor, hidden: torch.Tensor) -> torch.Tensor:
        """Eq. 9 over a window, ``(B, W, E, .)`` inputs, by the library GRU's time loop: the
        hidden state of every edge after each step, ``(B, W, E, hidden)``, starting from
        ``hidden (B, E, hidden)``."""
        b, w, e = x.edge.shape[:3]
        gru_in = torch.cat([x.edge, x.edges.gather(z, "senders"), x.edges.gather(z, "receivers")], dim=-1)
        gru_in = gru_in.transpose(1, 2).reshape(b * e, w, -1)
        out, _ = self.gru(gru_in, hidden.reshape(1, b * e, -1))
        return out.reshape(b, e, w, -1).transpose(1, 2)

    def _node_update(self, x: StepInputs, z: torch.Tensor, summed: torch.Tensor) -> torch.Tensor:
        """Eq. 10: the new node state from the old, the loads, the messages summed at each
        node and the global attributes; works with or without a time axis."""
        glob = x.globals[..., None, :].expand(*z.shape[:-1], x.globals.shape[-1])
        return self.node_update(torch.cat([z, x.force, summed, glob], dim=-1))
