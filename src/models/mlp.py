"""The multilayer perceptron every network here is built from."""

from __future__ import annotations

from itertools import islice

import torch
from torch import nn

from src.models.dense import Linear


class MLP(nn.Sequential):
    """Applied to the rows of its input flattened to 2-D, so that every linear layer's
    output is a tensor of its own, not a view of a 2-D product: the ReLU after it then
    runs in place under autograd too (the product's backward does not read its output),
    with no second activation-sized buffer. On a view, autograd would undo an in-place
    op by cloning and copying the whole activation at every backward pass."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.after_first(self[0](x.flatten(0, -2))).unflatten(0, x.shape[:-1])

    def after_first(self, rows: torch.Tensor) -> torch.Tensor:
        """The layers after the first linear one, on its output ``rows (R, width)`` (a
        tensor of its own, for the in-place ReLU): for callers that compute the first
        product in parts."""
        for module in islice(self, 1, None):
            rows = module(rows)
        return rows


def mlp(inputs: int, width: int, layers: int, outputs: int, layer_norm: bool = False) -> MLP:
    """``layers`` hidden ReLU layers of ``width``, then a linear output (optionally
    layer-normalised, as in MeshGraphNets' encoders and processor)."""
    sizes = [inputs] + [width] * layers
    modules: list[nn.Module] = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        modules += [Linear(a, b), nn.ReLU(inplace=True)]
    modules.append(Linear(sizes[-1], outputs))
    if layer_norm:
        modules.append(nn.LayerNorm(outputs))
    return MLP(*modules)
