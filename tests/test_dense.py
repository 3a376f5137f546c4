"""src/models/dense.py: the linear maps by oneDNN give torch's values and gradients."""

import pytest
import torch
import torch.nn.functional as F

from src.models import dense

ROWS_ABOVE = 2 * dense.MIN_PRODUCTS // (64 * 48)  # a product of (rows, 64) x (64, 48) above the threshold


def _weights(layout: str) -> torch.Tensor:
    """A (48, 64) weight stored three ways: as is, as the transpose of a (64, 48) matrix,
    and as a slice of a wider matrix's columns (Piers' and Baseline I's split first layers)."""
    if layout == "contiguous":
        return torch.randn(48, 64)
    if layout == "transposed":
        return torch.randn(64, 48).t()
    return torch.randn(48, 90)[:, 13:77]


@pytest.mark.parametrize("rows", [5, ROWS_ABOVE])
@pytest.mark.parametrize("layout", ["contiguous", "transposed", "column_slice"])
@pytest.mark.parametrize("with_bias", [True, False])
def test_linear_gives_torchs_values_and_gradients(rows: int, layout: str, with_bias: bool) -> None:
    torch.manual_seed(0)
    x = torch.randn(2, rows, 64, requires_grad=True)
    weight = _weights(layout).requires_grad_()
    bias = torch.randn(48, requires_grad=True) if with_bias else None
    grad = torch.randn(2, rows, 48)
    leaves = [t for t in (x, weight, bias) if t is not None]

    ours = dense.linear(x, weight, bias)
    ours_grads = torch.autograd.grad(ours, leaves, grad)
    reference = F.linear(x, weight, bias)
    reference_grads = torch.autograd.grad(reference, leaves, grad)

    torch.testing.assert_close(ours, reference, rtol=1e-5, atol=1e-5)
    for a, b in zip(ours_grads, reference_grads):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-4)
    with torch.inference_mode():
        torch.testing.assert_close(dense.linear(x, weight, bias), reference, rtol=1e-5, atol=1e-5)


def test_large_products_go_to_onednn_with_a_layout_it_reads_in_place(monkeypatch) -> None:
    if not torch.backends.mkldnn.is_available():
        pytest.skip("this torch has no oneDNN")
    seen: list[tuple[torch.Tensor, torch.Tensor]] = []
    onednn = dense._onednn

    def spy(rows, weight, bias):
        out = onednn(rows, weight, bias)
        seen.append(weight)
        return out

    monkeypatch.setattr(dense, "_onednn", spy)
    x = torch.randn(ROWS_ABOVE, 64, requires_grad=True)
    for layout in ("contiguous", "transposed", "column_slice"):
        dense.linear(x, _weights(layout).requires_grad_()).sum().backward()
    dense.linear(x[:5], _weights("contiguous"))  # below the threshold: MKL's
    # per layout the forward product and the input's gradient; the weight's gradient stays with MKL
    assert len(seen) == 6
    with torch.inference_mode():
        dense.linear(x, _weights("column_slice"))
    assert len(seen) == 7


def test_onednn_is_handed_every_weight_as_a_matrix_or_its_transpose(monkeypatch) -> None:
    handed: list[torch.Tensor] = []
    monkeypatch.setattr(torch.ops.mkldnn, "_linear_pointwise", lambda rows, weight, *rest: handed.append(weight)
                        or F.linear(rows, weight, rest[0]), raising=False)
    for layout in ("contiguous", "transposed", "column_slice"):
        dense._onednn(torch.randn(7, 64), _weights(layout), None)
    assert [w.is_contiguous() or w.t().is_contiguous() for w in handed] == [True, True, True]
    assert handed[1].stride() == (1, 48)  # the transpose is read as it is, not copied


def test_the_networks_linear_layers_are_ours() -> None:
    from src.models.mlp import mlp

    layers = [m for m in mlp(8, 16, 2, 4) if isinstance(m, torch.nn.Linear)]
    assert layers and all(isinstance(m, dense.Linear) for m in layers)
