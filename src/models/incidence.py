"""Gathers from nodes to edges and sums from edges to nodes.

A message-passing step moves values between a graph's nodes and its directed edges
several times. The leading axes are flattened into one block-diagonal graph, so that
each move is one call on 2-D rows. A gather reads, per edge row, the node rows of a
fixed index: one end by ``index_select``, or a sender's and a receiver's channels
summed by ``embedding_bag``. A sum into the receivers is the product with a fixed 0/1
matrix in CSR form. Each is the other's backward pass. The CSR product beats
``index_add_`` 3-7 x for the few channels Piers moves; as a gather it copies its
operands and was 1.9-4.9 x slower for one end, 1.0-4.5 x for both, most on Baseline I's
128 channels. Index and matrix are built once per number of graphs and dtype.
``tests/test_incidence.py`` checks every move against plain indexing in values and
gradients.
"""

from __future__ import annotations

import warnings

import torch
import torch.nn.functional as F


def _gathered(index: torch.Tensor, nodes: torch.Tensor) -> torch.Tensor:
    """Per row of ``index (R, k)``, the sum of those rows of ``nodes (M, C)``."""
    if index.shape[1] == 1:
        return nodes.index_select(0, index[:, 0])
    return F.embedding_bag(index, nodes.contiguous(), mode="sum")


class _Gather(torch.autograd.Function):
    """Per edge row, the sum of the node rows of ``index (R, k)``; the gradient is the
    product with ``sums``, the matrix adding each edge row into those node rows."""

    @staticmethod
    def forward(ctx, index: torch.Tensor, sums: torch.Tensor, nodes: torch.Tensor) -> torch.Tensor:
        ctx.sums = sums
        return _gathered(index, nodes)

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        return None, None, ctx.sums @ grad.contiguous()


class _Sum(torch.autograd.Function):
    """``sums @ edges``; the gradient is the gather by ``index``."""

    @staticmethod
    def forward(ctx, index: torch.Tensor, sums: torch.Tensor, edges: torch.Tensor) -> torch.Tensor:
        ctx.index = index
        return sums @ edges

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        return None, None, _gathered(ctx.index, grad)


def _csr(rows: torch.Tensor, cols: torch.Tensor, shape: tuple[int, int], dtype: torch.dtype) -> torch.Tensor:
    values = torch.ones(rows.shape[0], dtype=dtype, device=rows.device)
    coo = torch.sparse_coo_tensor(torch.stack([rows, cols]), values, shape, check_invariants=True).coalesce()
    with warnings.catch_warnings():  # the product used here is stable; the layout's API is "beta"
        warnings.filterwarnings("ignore", "Sparse CSR tensor support is in beta")
        return coo.to_sparse_csr()


class EdgeIndex:
    """The directed edges ``senders[e] -> receivers[e]`` of a graph of ``n_nodes``."""

    def __init__(self, senders: torch.Tensor, receivers: torch.Tensor, n_nodes: int) -> None:
        # contiguous int64, and in range on the CPU: the fused GRU kernel reads them as raw arrays
        senders, receivers = (i.to(torch.int64).contiguous() for i in (senders, receivers))
        for name, index in (("senders", senders), ("receivers", receivers)):
            cpu = index.device.type == "cpu"
            if cpu and index.numel() and not (0 <= int(index.min()) and int(index.max()) < n_nodes):
                raise ValueError(f"EdgeIndex: {name} outside 0..{n_nodes - 1}")
        self.senders, self.receivers, self.n_nodes = senders, receivers, n_nodes
        self.n_edges = senders.shape[0]
        # Per move: the node-space rows each edge row reads (several are summed) and the
        # node-space width; "ends" reads node rows interleaved as (sender, receiver).
        self._moves = {
            "senders": (senders[:, None], n_nodes),
            "receivers": (receivers[:, None], n_nodes),
            "ends": (torch.stack([2 * senders, 2 * receivers + 1], 1), 2 * n_nodes),
        }
        self._cache: dict[tuple, tuple[torch.Tensor, torch.Tensor]] = {}

    def _move(self, move: str, graphs: int, like: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The block-diagonal graph's node rows per edge row ``(graphs E, k)`` and the
        matrix summing edge rows into node rows ``(graphs width, graphs E)``."""
        key = (move, graphs, like.dtype, like.device)
        if key not in self._cache:
            cols, width = self._moves[move]
            offsets = torch.arange(graphs, device=like.device)[:, None, None] * width
            index = (offsets + cols.to(like.device)[None]).reshape(-1, cols.shape[1])
            rows = torch.arange(index.shape[0], device=like.device)[:, None].expand_as(index).reshape(-1)
            self._cache[key] = index, _csr(index.reshape(-1), rows, (graphs * width, index.shape[0]), like.dtype)
        return self._cache[key]

    def _edges_from(self, move: str, nodes: torch.Tensor, node_axes: int) -> torch.Tensor:
        lead = nodes.shape[: nodes.dim() - node_axes - 1]
        index, sums = self._move(move, lead.numel(), nodes)
        flat = nodes.reshape(-1, nodes.shape[-1])
        if torch.is_grad_enabled() and flat.requires_grad:
            out = _Gather.apply(index, sums, flat)
        else:  # rollouts: no autograd node to build
            out = _gathered(index, flat)
        return out.reshape(*lead, self.n_edges, nodes.shape[-1])

    def gather(self, nodes: torch.Tensor, end: str) -> torch.Tensor:
        """Node values ``(..., N, C)`` at each edge's ``end`` ("senders" or "receivers"): ``(..., E, C)``."""
        return self._edges_from(end, nodes, 1)

    def from_ends(self, nodes: torch.Tensor) -> torch.Tensor:
        """``nodes (..., N, 2, C)`` -> ``(..., E, C)``: channel 0 of the sender plus channel 1
        of the receiver, the sum a linear map of the concatenated end states makes."""
        return self._edges_from("ends", nodes, 2)

    def aggregate(self, messages: torch.Tensor) -> torch.Tensor:
        """Sum edge values ``(..., E, C)`` into their receivers: ``(..., N, C)``."""
        lead = messages.shape[:-2]
        index, sums = self._move("receivers", lead.numel(), messages)
        flat = messages.reshape(-1, messages.shape[-1])
        if torch.is_grad_enabled() and flat.requires_grad:
            out = _Sum.apply(index, sums, flat)
        else:
            out = sums @ flat
        return out.reshape(*lead, self.n_nodes, messages.shape[-1])


def split_by_ends(weight: torch.Tensor, node_size: int) -> tuple[torch.Tensor, torch.Tensor]:
    """A linear map's ``weight (out, edge + 2 node_size)`` of the concatenated (edge,
    sender, receiver) input split into the edge's columns ``(out, edge)`` and the end
    nodes' ``(2 out, node_size)``, sender rows then receiver rows: applied at the nodes and
    moved by ``EdgeIndex.from_ends``, the latter give the ends' share at N rows, not E."""
    edge_w, ends_w = weight.split([weight.shape[1] - 2 * node_size, 2 * node_size], dim=1)
    return edge_w, torch.cat(ends_w.split(node_size, dim=1))
