"""The multilayer perceptron every network here is built from."""

from __future__ import annotations

from torch import nn


def mlp(inputs: int, width: int, layers: int, outputs: int, layer_norm: bool = False) -> nn.Sequential:
    """``layers`` hidden ReLU layers of ``width``, then a linear output (optionally
    layer-normalised, as in MeshGraphNets' encoders and processor)."""
    sizes = [inputs] + [width] * layers
    modules: list[nn.Module] = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        modules += [nn.Linear(a, b), nn.ReLU(inplace=True)]  # in place: no second activation-sized buffer
    modules.append(nn.Linear(sizes[-1], outputs))
    if layer_norm:
        modules.append(nn.LayerNorm(outputs))
    return nn.Sequential(*modules)
