"""The GRU of Piers' edge update, computed for its shapes: thousands of rows, a hidden
state of a few channels, and sequences of one step when several message-passing steps
run per time step (the meshes).

``torch.nn.GRU`` on the CPU spends more time dispatching its gate operations than
computing them at one step. This subclass keeps its parameters (names, initialisation,
checkpoints) and equations, and computes a one-step call as two small matrix
multiplies with the reset and update gates fused: half the time of the library call
in rollouts. Longer sequences (the beams' whole-window pass) go to the library, whose
C++ time loop beats a Python one. ``tests/test_models.py`` checks the two in values
and gradients.
"""

from __future__ import annotations

import torch
from torch import nn


class EdgeGRU(nn.GRU):
    """A single-layer, unidirectional, batch-first GRU."""

    def __init__(self, input_size: int, hidden_size: int) -> None:
        super().__init__(input_size, hidden_size, batch_first=True)

    def forward(self, x: torch.Tensor, h0: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``x (R, T, input)``, ``h0 (1, R, hidden)`` -> every step's state ``(R, T, hidden)``
        and the last ``(1, R, hidden)``, as ``torch.nn.GRU``."""
        if x.shape[1] != 1:
            return super().forward(x, h0)
        h = self.cell(torch.addmm(self.bias_ih_l0, x[:, 0], self.weight_ih_l0.t()), h0[0])
        return h[:, None], h[None]

    def cell(self, input_gates: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        """One step from the input's share of the gates, ``x W_ih^T + b_ih (..., 3 hidden)``,
        and the state ``h (..., hidden)``: callers that build the input share from parts
        (Piers projects node states before gathering them to edges) skip the concatenation."""
        size = self.hidden_size
        gh = (h @ self.weight_hh_l0.t()).add_(self.bias_hh_l0)
        reset_update = torch.sigmoid(input_gates[..., : 2 * size] + gh[..., : 2 * size])
        pre = torch.addcmul(input_gates[..., 2 * size :], reset_update[..., :size], gh[..., 2 * size :])
        candidate = torch.sigmoid(pre.mul_(2)).mul(2).sub_(1)  # tanh, at a third of torch.tanh's CPU time
        return torch.lerp(candidate, h, reset_update[..., size:])  # (1 - z) n + z h
