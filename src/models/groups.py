"""Batches run in groups of graphs on the CPU, in rollouts and in training alike.

glibc serves blocks above its largest dynamic mmap threshold (32 MiB on 64-bit) by a
fresh mapping at every allocation and unmaps them when freed, so activations above it
are faulted in page by page at every step: Baseline I on a 7,938-node plate took 57 us
per node and step with four trajectories at once, 30 us with one at a time, and its
training iteration on eight windows 11.0 s at once, 6.2 s one window at a time. A GPU's
caching allocator keeps its blocks, so there everything runs at once.
"""
from __future__ import annotations

import sys
from collections.abc import Callable

import torch

REUSED_BLOCK_BYTES = 32 << 20


def graphs_per_block(module, steps: int = 1) -> int:
    """How many graphs (trajectories, or training windows of ``steps`` steps) one pass may
    take at once on the CPU for the network's largest activation (its ``activation_size``)
    to stay within ``REUSED_BLOCK_BYTES``; on other devices, all."""
    net = module.net
    if module.device.type != "cpu" or not hasattr(net, "activation_size"):  # (or the tests' stand-ins)
        return sys.maxsize
    floats = net.activation_size(module.edges.n_nodes, module.edges.n_edges, steps)
    return max(1, REUSED_BLOCK_BYTES // (floats * next(net.parameters()).element_size()))


def losses_in_groups(
    losses_of: Callable[[slice], dict[str, torch.Tensor]], total: int, group: int, params: list[torch.Tensor]
) -> dict[str, torch.Tensor]:
    """A batch's mean losses from ``losses_of(rows)`` on groups of at most ``group`` of its
    ``total`` rows, each weighted by its share of the rows. Under autograd the gradients of
    each group's ``loss`` are taken as soon as it is computed, so that one group's
    activations are alive at a time; the returned ``loss`` hands their sum to ``params``
    when it is differentiated, as the whole batch's loss would."""
    taking = torch.is_grad_enabled() and bool(params)
    sums: dict[str, torch.Tensor] = {}
    grads: list[torch.Tensor | None] = [None] * len(params)
    for first in range(0, total, group):
        rows = slice(first, min(first + group, total))
        share = (rows.stop - rows.start) / total
        losses = losses_of(rows)
        if taking:
            parts = torch.autograd.grad(losses["loss"] * share, params, allow_unused=True)
            grads = [old if new is None else new if old is None else old + new for old, new in zip(grads, parts)]
        for name, value in losses.items():
            sums[name] = sums.get(name, 0.0) + value.detach() * share
    if taking:
        sums["loss"] = _TakenGradients.apply(sums["loss"], grads, *params)
    return sums


class _TakenGradients(torch.autograd.Function):
    """``loss`` as it is, whose backward hands the gradients already taken to ``params``
    (times the incoming gradient); a parameter without one gets none, as in autograd."""

    @staticmethod
    def forward(ctx, loss: torch.Tensor, grads: list[torch.Tensor | None], *params: torch.Tensor) -> torch.Tensor:
        ctx.grads = grads
        return loss.clone()

    @staticmethod
    def backward(ctx, upstream: torch.Tensor):
        return None, None, *(None if g is None else upstream * g for g in ctx.grads)
