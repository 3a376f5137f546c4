"""The multilayer perceptron every network here is built from."""

from __future__ import annotations

import torch
from torch import nn


class ReLU(nn.Module):
    """In place where autograd records nothing (rollouts: no second activation-sized
    buffer), out of place where it does: a linear layer's output on batched inputs is a
    view of its 2-D product, and autograd undoes an in-place op on a view by cloning and
    copying the whole activation at every backward pass."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.relu(x) if torch.is_grad_enabled() and x.requires_grad else torch.relu_(x)


def mlp(inputs: int, width: int, layers: int, outputs: int, layer_norm: bool = False) -> nn.Sequential:
    """``layers`` hidden ReLU layers of ``width``, then a linear output (optionally
    layer-normalised, as in MeshGraphNets' encoders and processor)."""
    sizes = [inputs] + [width] * layers
    modules: list[nn.Module] = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        modules += [nn.Linear(a, b), ReLU()]
    modules.append(nn.Linear(sizes[-1], outputs))
    if layer_norm:
        modules.append(nn.LayerNorm(outputs))
    return nn.Sequential(*modules)
