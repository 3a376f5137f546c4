"""The networks' linear maps, with their products on the CPU by oneDNN where it is the faster library.

torch multiplies float32 matrices on the CPU with MKL, which picks its fastest code for
Intel processors only: on an AMD EPYC with AVX-512 (Zen 5) it runs its AVX2 code, at
half the rate of oneDNN (torch's other CPU library, ``torch.ops.mkldnn._linear_pointwise``),
which picks its code by instruction set. At the networks' shapes there
(``docs/studies/dense_libraries.py``, 2 threads), oneDNN was 1.5-2.0 x faster forward
and 1.6-3.6 x for the input's gradient (924-18,480 rows of 13-128 channels), and mostly
slower for the weight's gradient, a sum over all rows (0.6-1.04 x), which therefore stays
with MKL. Below ``MIN_PRODUCTS`` multiply-adds per call its fixed cost (~20 us) outweighs
the gain (level at 1.4-2.1 M). The two libraries' results differ by float rounding only
(the sums run in another order);
``tests/test_dense.py`` checks values and gradients against ``torch.nn.functional.linear``.
"""

from __future__ import annotations

import torch
from torch import nn

MIN_PRODUCTS = 2**21  # multiply-adds of one product below which MKL's lower fixed cost wins
ONEDNN = torch.backends.mkldnn.is_available()


def _by_onednn(x: torch.Tensor, weight: torch.Tensor) -> bool:
    """Whether ``x (..., in) @ weight (out, in)^T`` goes to oneDNN: large enough, float32
    on the CPU. The size first: the beams' many small products pay for nothing else."""
    return (
        x.numel() * weight.shape[0] >= MIN_PRODUCTS
        and ONEDNN
        and x.device.type == "cpu"
        and x.dtype == weight.dtype == torch.float32
    )


def _onednn(rows: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor | None) -> torch.Tensor:
    # oneDNN reads a matrix or its transpose in place; other strides (a slice of a wider
    # weight's columns) cost it a new plan at every call, ~1,000 x the product's time
    weight = weight if weight.is_contiguous() or weight.t().is_contiguous() else weight.contiguous()
    return torch.ops.mkldnn._linear_pointwise(rows.contiguous(), weight, bias, "none", [], "")


def _product(rows: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor | None) -> torch.Tensor:
    """``rows @ weight^T + bias`` by the faster library, no autograd."""
    return _onednn(rows, weight, bias) if _by_onednn(rows, weight) else torch.nn.functional.linear(rows, weight, bias)


class _Linear(torch.autograd.Function):
    """A product ``linear`` has sent to oneDNN, and its gradients by the faster library each."""

    @staticmethod
    def forward(ctx, rows, weight, bias):
        ctx.save_for_backward(rows, weight)
        ctx.has_bias = bias is not None
        return _onednn(rows, weight, bias)

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad):
        rows, weight = ctx.saved_tensors
        need_rows, need_weight, need_bias = ctx.needs_input_grad
        d_rows = _product(grad, weight.t(), None) if need_rows else None
        d_weight = grad.t() @ rows if need_weight else None
        d_bias = grad.sum(0) if ctx.has_bias and need_bias else None
        return d_rows, d_weight, d_bias


def linear(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor | None = None) -> torch.Tensor:
    """``x (..., in) @ weight (out, in)^T + bias (out)``, as ``torch.nn.functional.linear``."""
    if not _by_onednn(x, weight):
        return torch.nn.functional.linear(x, weight, bias)
    rows = x.reshape(-1, x.shape[-1])
    tensors = (rows, weight) + (() if bias is None else (bias,))
    if torch.is_grad_enabled() and any(t.requires_grad for t in tensors):
        out = _Linear.apply(rows, weight, bias)
    else:
        out = _onednn(rows, weight, bias)
    return out.unflatten(0, x.shape[:-1])


class Linear(nn.Linear):
    """``nn.Linear`` (same parameters, initialisation and checkpoints) by ``linear``."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return linear(x, self.weight, self.bias)
