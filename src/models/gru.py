"""The GRU of Piers' edge update, computed for its shapes: thousands of rows, a hidden
state of a few channels, and sequences of one step when several message-passing steps
run per time step (the meshes).

``torch.nn.GRU`` on the CPU spends more time dispatching its gate operations than
computing them at one step. This subclass keeps its parameters (names, initialisation,
checkpoints) and equations, and computes a one-step call itself: by the C kernel of
``fused_gru`` where it covers the tensors (float32 on the CPU), else as torch
operations with the reset and update gates fused (half the library call's time in
rollouts). Longer sequences (the beams' whole-window pass) go to the library, whose
C++ time loop beats a Python one. ``tests/test_models.py`` checks the paths against
each other and the library in values and gradients.
"""

from __future__ import annotations

import torch
from torch import nn

from src.models import fused_gru
from src.models.dense import linear
from src.models.incidence import EdgeIndex


class EdgeGRU(nn.GRU):
    """A single-layer, unidirectional, batch-first GRU."""

    def __init__(self, input_size: int, hidden_size: int, fused: bool = True) -> None:
        super().__init__(input_size, hidden_size, batch_first=True)
        self.fused = fused

    def forward(self, x: torch.Tensor, h0: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``x (R, T, input)``, ``h0 (1, R, hidden)`` -> every step's state ``(R, T, hidden)``
        and the last ``(1, R, hidden)``, as ``torch.nn.GRU``."""
        kernel = self._kernel(x, h0)
        if kernel is None and x.shape[1] != 1:
            return super().forward(x, h0)
        gates = linear(x.flatten(0, 1), self.weight_ih_l0, self.bias_ih_l0).unflatten(0, x.shape[:2])
        out = self._fused(kernel, gates, h0[0]) if kernel is not None else self.torch_cell(gates[:, 0], h0[0])[:, None]
        return out, out[:, -1][None]

    def cell(self, input_gates: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        """One step from the input's share of the gates, ``x W_ih^T + b_ih (..., 3 hidden)``,
        and the state ``h (..., hidden)``: callers that build the input share from parts
        (Piers projects node states before gathering them to edges) skip the concatenation."""
        kernel = self._kernel(input_gates, h)
        if kernel is None or input_gates.shape[:-1] != h.shape[:-1]:
            return self.torch_cell(input_gates, h)
        rows = h.numel() // self.hidden_size
        return self._fused(kernel, input_gates.reshape(rows, 1, -1), h.reshape(rows, -1)).view_as(h)

    def edge_step(
        self, edge_gates: torch.Tensor, ends: torch.Tensor, h: torch.Tensor, edges: EdgeIndex,
        frame: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``cell`` on graph edges whose gate share is their own ``edge_gates (B, E, 3
        hidden)`` plus their end nodes' ``ends (B, N, 2, 3 hidden)`` (``EdgeIndex.from_ends``):
        the new states ``h (B, E, hidden)`` and ``receiver_sums`` of them and ``frame``."""
        kernel = self._kernel(edge_gates, ends, h, *(() if frame is None else (frame,)))
        if kernel is None or h.dim() != 3 or edge_gates.shape[:-1] != h.shape[:-1]:
            new = self.cell(edge_gates + edges.from_ends(ends), h)
            return new, receiver_sums(edges, new, frame)
        return fused_gru.edge_step(kernel, edges, edge_gates, ends, h, self.weight_hh_l0, self.bias_hh_l0, frame)

    def _kernel(self, *tensors: torch.Tensor) -> fused_gru.Kernel | None:
        covered = self.fused and fused_gru.covers(*tensors, self.weight_hh_l0)
        return fused_gru.library(self.hidden_size) if covered else None

    def _fused(self, kernel: fused_gru.Kernel, gates: torch.Tensor, h0: torch.Tensor) -> torch.Tensor:
        return fused_gru.sequence(kernel, gates, h0, self.weight_hh_l0, self.bias_hh_l0)

    def torch_cell(self, input_gates: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        """``cell`` as torch operations: on any device and dtype, and the fused kernel's reference."""
        size = self.hidden_size
        gh = linear(h, self.weight_hh_l0, self.bias_hh_l0)
        reset_update = torch.sigmoid(input_gates[..., : 2 * size] + gh[..., : 2 * size])
        pre = torch.addcmul(input_gates[..., 2 * size :], reset_update[..., :size], gh[..., 2 * size :])
        candidate = torch.sigmoid(pre.mul_(2)).mul(2).sub_(1)  # tanh, at a third of torch.tanh's CPU time
        return torch.lerp(candidate, h, reset_update[..., size:])  # (1 - z) n + z h


def receiver_sums(edges: EdgeIndex, h: torch.Tensor, frame: torch.Tensor | None = None) -> torch.Tensor:
    """The edge states ``h (..., E, H)`` summed at the receivers, ``(..., N, H)``; with
    ``frame (..., E, F)``, then the sums of the states times each of its columns, channel
    k's at H + k F + f: ``(..., N, H (1 + F))``, in one sum (a second sum and a
    concatenation cost the beam's training 5 % more). What Piers' node update receives."""
    if frame is None:
        return edges.aggregate(h)
    return edges.aggregate(torch.cat([h, (h[..., None] * frame[..., None, :]).flatten(-2)], dim=-1))
