"""The sparse-product gathers and sums between nodes and edges equal plain indexing,
in values and gradients (the optimised path against the plain one)."""
from __future__ import annotations

import pytest
import torch

from src.models.incidence import EdgeIndex

N, E = 9, 23


@pytest.fixture
def graph():
    g = torch.Generator().manual_seed(0)
    senders, receivers = torch.randint(0, N, (E,), generator=g), torch.randint(0, N, (E,), generator=g)
    return EdgeIndex(senders, receivers, N), senders, receivers


def both(fast, plain, x: torch.Tensor) -> None:
    """``fast(x)`` and ``plain(x)`` agree, and so do their gradients."""
    a, b = fast(x), plain(x)
    torch.testing.assert_close(a, b, rtol=1e-12, atol=1e-12)
    weights = torch.randn_like(a)
    grads = [torch.autograd.grad((y * weights).sum(), x)[0] for y in (a, b)]
    torch.testing.assert_close(*grads, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("lead", [(), (3,), (2, 4)])
def test_gathers_equal_indexing(graph, lead):
    edges, senders, receivers = graph
    x = torch.randn(*lead, N, 5, dtype=torch.float64, requires_grad=True)
    both(lambda v: edges.gather(v, "senders"), lambda v: v[..., senders, :], x)
    both(lambda v: edges.gather(v, "receivers"), lambda v: v[..., receivers, :], x)


@pytest.mark.parametrize("lead", [(), (3,), (2, 4)])
def test_the_sum_of_both_ends_equals_indexing(graph, lead):
    edges, senders, receivers = graph
    x = torch.randn(*lead, N, 2, 4, dtype=torch.float64, requires_grad=True)
    both(edges.from_ends, lambda v: v[..., senders, 0, :] + v[..., receivers, 1, :], x)


@pytest.mark.parametrize("lead", [(), (3,), (2, 4)])
def test_the_sum_into_receivers_equals_index_add(graph, lead):
    edges, _, receivers = graph
    m = torch.randn(*lead, E, 6, dtype=torch.float64, requires_grad=True)
    plain = lambda v: v.new_zeros(*lead, N, 6).index_add(v.dim() - 2, receivers, v)  # noqa: E731
    both(edges.aggregate, plain, m)


def test_matrices_are_built_once_per_batch_size_and_dtype(graph):
    edges, *_ = graph
    for _ in range(3):
        edges.aggregate(torch.randn(4, E, 2))
    edges.aggregate(torch.randn(2, E, 2))
    edges.aggregate(torch.randn(2, E, 2, dtype=torch.float64))
    assert len(edges._cache) == 3


@pytest.mark.parametrize("end", ["senders", "receivers"])
def test_an_index_outside_the_nodes_is_refused_by_name(end):
    index = {"senders": torch.tensor([0, 1]), "receivers": torch.tensor([1, 0])}
    index[end] = torch.tensor([0, N])
    with pytest.raises(ValueError, match=f"{end} outside 0..{N - 1}"):
        EdgeIndex(index["senders"], index["receivers"], N)


def test_a_graph_without_edges_moves_nothing():
    none = torch.zeros(0, dtype=torch.long)
    edges = EdgeIndex(none, none, N)
    x = torch.randn(3, N, 2, 4, dtype=torch.float64, requires_grad=True)
    assert edges.from_ends(x).shape == (3, 0, 4) and edges.gather(x[:, :, 0], "senders").shape == (3, 0, 4)
    edges.from_ends(x).sum().backward()
    assert torch.equal(x.grad, torch.zeros_like(x))
    assert torch.equal(edges.aggregate(torch.randn(3, 0, 4)), torch.zeros(3, N, 4))
