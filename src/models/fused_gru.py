"""``EdgeGRU``'s time steps as one C loop over the rows, forward and backward.

With a hidden state of six channels, torch's version of a step is a dozen element-wise
operations and two matrix products too thin for the BLAS (K = 6), each a pass over
memory with its own dispatch, and autograd adds one backward node per operation and
zero-filled copies for every gate slice; over a window, the library's time loop does
the same per step. ``fused_gru.c`` does a row's gates, states and gradients in
registers instead, all steps of a block of rows at once: on the plate's 5,040 edge
rows a step takes about a fifth of the time, forward and backward.

The kernel is compiled here on first use, once per hidden size, with the C compiler of
the machine (``$CC``, else ``cc``) for its own CPU, into a per-user folder of the
system's temporary directory (compiling takes about a second). Without a compiler, or
for tensors it does not cover (not float32 on the CPU), callers get ``None`` from
``library`` and use torch's operations; ``tests/test_models.py`` checks the two against
each other in values and gradients.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import torch

log = logging.getLogger(__name__)

SOURCE = Path(__file__).with_suffix(".c")
LANES = 16  # rows per block: one AVX-512 register of floats (two AVX2 registers)
FLAGS = ["-O3", "-march=native", "-std=gnu11", "-shared", "-fPIC"]
SAVED_PER_ROW = 4  # r, z, n and the candidate's hidden share, per hidden channel

_pointer, _count = ctypes.c_void_p, ctypes.c_int64


@functools.cache
def library(hidden: int) -> ctypes.CDLL | None:
    """The kernel compiled for ``hidden`` channels, or None (with one warning) where it
    cannot be built."""
    try:
        lib = ctypes.CDLL(str(_build(hidden)))
    except (OSError, RuntimeError) as exc:
        log.warning(f"{SOURCE.name} not built ({exc}): the GRU steps run as torch operations")
        return None
    lib.gru_forward.argtypes = [_count, _count] + [_pointer] * 6
    lib.gru_backward.argtypes = [_count, _count] + [_pointer] * 9
    lib.gru_forward.restype = lib.gru_backward.restype = None
    return lib


def _build(hidden: int) -> Path:
    """The shared library for ``hidden``, compiled unless a build of the same source,
    compiler and flags is already there."""
    compiler = shutil.which(os.environ.get("CC", "cc"))
    if compiler is None:
        raise RuntimeError(f"no C compiler: {os.environ.get('CC', 'cc')} is not on the PATH")
    flags = [*FLAGS, f"-DHIDDEN={hidden}", f"-DLANES={LANES}"]
    version = subprocess.run([compiler, "--version"], capture_output=True, text=True).stdout
    key = hashlib.sha256("\n".join([SOURCE.read_text(), compiler, version, *flags]).encode()).hexdigest()[:16]
    folder = Path(tempfile.gettempdir()) / f"piers-kernels-{os.getuid()}"
    target = folder / f"fused_gru_{hidden}_{key}.so"
    if not target.exists():
        folder.mkdir(parents=True, exist_ok=True)
        partial = folder / f".{target.name}.{os.getpid()}"  # renamed whole: parallel builds never see half a file
        built = subprocess.run([compiler, *flags, str(SOURCE), "-o", str(partial)], capture_output=True, text=True)
        if built.returncode != 0:
            partial.unlink(missing_ok=True)
            raise RuntimeError(f"{Path(compiler).name} failed: " + (built.stderr.strip().splitlines() or ["?"])[0])
        os.replace(partial, target)
    return target


def covers(*tensors: torch.Tensor) -> bool:
    """Whether the kernel handles these tensors: float32 on the CPU."""
    return all(t.device.type == "cpu" and t.dtype == torch.float32 for t in tensors)


def _address(t: torch.Tensor | None) -> int | None:
    return None if t is None else t.data_ptr()


def _forward(lib: ctypes.CDLL, gates, h0, weight, bias, keep: bool) -> tuple[torch.Tensor, torch.Tensor | None]:
    rows, steps, hidden = gates.shape[0], gates.shape[1], h0.shape[-1]
    out = h0.new_empty(rows, steps, hidden)
    saved = h0.new_empty(-(-rows // LANES) * steps * LANES * SAVED_PER_ROW * hidden) if keep else None
    lib.gru_forward(rows, steps, *map(_address, (gates, h0, weight, bias, out, saved)))
    return out, saved


class _Sequence(torch.autograd.Function):
    @staticmethod
    def forward(ctx, lib, gates, h0, weight, bias):
        out, saved = _forward(lib, gates, h0, weight, bias, keep=True)
        ctx.lib = lib
        ctx.save_for_backward(h0, out, weight, saved)
        return out

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad):
        h0, out, weight, saved = ctx.saved_tensors
        grad = grad.contiguous()
        d_gates = out.new_empty(*out.shape[:-1], weight.shape[0])
        d_h0, d_weight, d_bias = torch.empty_like(h0), torch.empty_like(weight), weight.new_empty(weight.shape[0])
        addresses = map(_address, (grad, h0, out, weight, saved, d_gates, d_h0, d_weight, d_bias))
        ctx.lib.gru_backward(out.shape[0], out.shape[1], *addresses)
        return None, d_gates, d_h0, d_weight, d_bias


def sequence(
    lib: ctypes.CDLL, gates: torch.Tensor, h0: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor
) -> torch.Tensor:
    """Every step's state ``(R, T, H)`` from the input's share of the gates ``(R, T, 3H)``
    (bias included), the start ``h0 (R, H)``, the hidden weights ``(3H, H)`` and bias."""
    gates, h0, weight, bias = (t.contiguous() for t in (gates, h0, weight, bias))
    if torch.is_grad_enabled() and any(t.requires_grad for t in (gates, h0, weight, bias)):
        return _Sequence.apply(lib, gates, h0, weight, bias)
    return _forward(lib, gates, h0, weight, bias, keep=False)[0]
