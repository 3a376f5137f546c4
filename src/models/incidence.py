"""Gathers from nodes to edges and sums from edges to nodes, as sparse matrix products.

A message-passing step moves values between a graph's nodes and its directed edges
several times. Indexing does this with ``index_select`` / ``index_add_`` along the
node axis of ``(..., N, C)`` tensors, which on the CPU is slow for the few channels
these networks move (2-10 x slower than the product below on the plate, and its
backward slower still). Here the leading axes are flattened into one block-diagonal
graph and the move is one product with a fixed 0/1 matrix in CSR form; the backward
pass is the product with its transpose, kept beside it. The matrices are built once per
number of graphs and dtype. On tiny graphs (the beams' 11 nodes) the product's fixed
cost of about 10 us makes it slower than indexing; there every call is cheap anyway.
``tests/test_incidence.py`` checks every move against plain indexing in values and
gradients.
"""

from __future__ import annotations

import warnings

import torch


class _Product(torch.autograd.Function):
    """``matrix @ x`` with the gradient ``transpose @ grad``."""

    @staticmethod
    def forward(ctx, matrix: torch.Tensor, transpose: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        ctx.transpose = transpose
        return matrix @ x

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        return None, None, ctx.transpose @ grad.contiguous()


def _product(matrix: torch.Tensor, transpose: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    if torch.is_grad_enabled() and x.requires_grad:
        return _Product.apply(matrix, transpose, x)
    return matrix @ x  # rollouts: no autograd node to build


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
        # Per move: the node-space column each edge row reads (several columns are summed)
        # and the node-space width; "ends" reads node rows interleaved as (sender, receiver).
        self._moves = {
            "senders": (senders[:, None], n_nodes),
            "receivers": (receivers[:, None], n_nodes),
            "ends": (torch.stack([2 * senders, 2 * receivers + 1], 1), 2 * n_nodes),
        }
        self._cache: dict[tuple, tuple[torch.Tensor, torch.Tensor]] = {}

    def _matrices(self, move: str, graphs: int, like: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        key = (move, graphs, like.dtype, like.device)
        if key not in self._cache:
            cols, width = self._moves[move]
            graph = torch.arange(graphs, device=like.device)[:, None, None]
            edge = torch.arange(self.n_edges, device=like.device)[None, :, None]
            rows = (graph * self.n_edges + edge).expand(graphs, self.n_edges, cols.shape[1]).reshape(-1)
            cols = (graph * width + cols.to(like.device)[None]).reshape(-1)
            shape = (graphs * self.n_edges, graphs * width)
            self._cache[key] = (
                _csr(rows, cols, shape, like.dtype),
                _csr(cols, rows, shape[::-1], like.dtype),
            )
        return self._cache[key]

    def _edges_from(self, move: str, nodes: torch.Tensor, node_axes: int) -> torch.Tensor:
        lead = nodes.shape[: nodes.dim() - node_axes - 1]
        to_edges, to_nodes = self._matrices(move, lead.numel(), nodes)
        flat = nodes.reshape(-1, nodes.shape[-1])
        return _product(to_edges, to_nodes, flat).reshape(*lead, self.n_edges, -1)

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
        to_edges, to_nodes = self._matrices("receivers", lead.numel(), messages)
        flat = messages.reshape(-1, messages.shape[-1])
        return _product(to_nodes, to_edges, flat).reshape(*lead, self.n_nodes, -1)


def split_by_ends(weight: torch.Tensor, node_size: int) -> tuple[torch.Tensor, torch.Tensor]:
    """A linear map's ``weight (out, edge + 2 node_size)`` of the concatenated (edge,
    sender, receiver) input split into the edge's columns ``(out, edge)`` and the end
    nodes' ``(2 out, node_size)``, sender rows then receiver rows: applied at the nodes and
    moved by ``EdgeIndex.from_ends``, the latter give the ends' share at N rows, not E."""
    edge_w, ends_w = weight.split([weight.shape[1] - 2 * node_size, 2 * node_size], dim=1)
    return edge_w, torch.cat(ends_w.split(node_size, dim=1))
