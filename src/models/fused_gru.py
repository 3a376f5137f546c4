"""``EdgeGRU``'s time steps as one C loop over the rows, forward and backward; on graph
edges, with the gather of the end nodes' gate shares and the sum at the receivers.

With a hidden state of six channels, torch's version of a step is a dozen element-wise
operations and two matrix products too thin for the BLAS (K = 6), each a pass over
memory with its own dispatch, and autograd adds one backward node per operation and
zero-filled copies for every gate slice; over a window, the library's time loop does
the same per step. ``fused_gru.c`` does a row's gates, states and gradients in
registers instead, all steps of a block of rows at once: on the plate's 5,040 edge
rows a step takes about a fifth of the time, forward and backward. On a graph
(``edge_step``, a message-passing step of Piers on the meshes) the same pass also
gathers each edge's end-node gate shares and sums the new states at the receivers,
which the sparse products of ``EdgeIndex`` otherwise do as separate passes.

The rows go through the kernel in blocks of ``LANES`` = 8, one AVX2 register of floats
(on an AVX-512 Intel Xeon, 16-row blocks, one of its registers, made the plate's edge
step 1.05-1.18 x slower forward and 1.26-1.32 x backward). They are split into units that
write disjoint outputs (runs of whole graphs of ``CHUNK_BLOCKS`` blocks or more; chunks of
that many blocks), run on torch's ``torch.get_num_threads()`` threads where torch's OpenMP
runtime can be shared (``_openmp_flags``). Each unit sums its own weight gradients and the units' sums are
added in order, so results are bitwise the same on any number of threads. Two threads
took the plate's edge step from 125 to 75 us forward and from 235 to 150 us backward
(Intel Xeon, AVX-512, 16-row blocks then), and to 114 and 121 us on an AMD EPYC (AVX2).

The kernel is compiled here on first use, once per hidden size, with the C compiler of
the machine (``$CC``, else ``cc``) for its own CPU, into the user's cache folder
(``platformdirs``: ``~/.cache/piers-bench/kernels`` on Linux, ``$XDG_CACHE_HOME`` where
set; compiling takes seconds), keyed by the source, compiler, flags and the CPU's
instruction set; builds no process has loaded for ``UNUSED_DAYS`` are deleted when a new
one is made. Not a torch C++ extension, whose first build takes ~30 s (torch's headers)
per hidden size, nor torch.compile, 1.2-3 x slower for the same step
(docs/studies/compile_vs_fused.py, docs/performance.md). A folder that another user owns
or can write to is never loaded from: a shared temporary folder would let anyone plant a
library this process runs. Without a compiler, or for tensors it does not cover (not
float32 on the CPU), callers get ``None`` from ``library`` and use torch's operations;
``tests/test_models.py`` checks the two against each other in values and gradients.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import logging
import os
import shutil
import stat
import subprocess
import time
from pathlib import Path

import platformdirs
import torch

from src.common.provenance import mapped_files

log = logging.getLogger(__name__)

SOURCE = Path(__file__).with_suffix(".c")
CHUNK_BLOCKS = 8  # blocks of rows per unit of work of the sequence kernels, run by one thread
LANES = 8  # rows per block: the floats of one AVX2 register (fused_gru.c's transposes are written for 8)
FLAGS = ["-O3", "-march=native", "-std=gnu11", "-shared", "-fPIC"]
UNUSED_DAYS = 30  # a build no process has loaded for this long is deleted when another is made
SAVED_PER_ROW = 4  # r, z, n and the candidate's hidden share, per hidden channel

_pointer, _count = ctypes.c_void_p, ctypes.c_int64
KERNELS = [  # entry points of fused_gru.c: name, integer arguments, then pointers
    ("gru_forward", 3, 6),
    ("gru_backward", 3, 10),
    ("gru_edge_forward", 5, 11),
    ("gru_edge_backward", 5, 14),
]


Kernel = ctypes.CDLL  # a build of fused_gru.c, its entry points typed by ``library``


def _ceil_div(n: int, size: int) -> int:
    return -(-n // size)


@functools.cache
def library(hidden: int) -> Kernel | None:
    """The kernel compiled for ``hidden`` channels, or None (with one warning) where it
    cannot be built."""
    try:
        lib = ctypes.CDLL(str(_build(hidden)))
    except (OSError, RuntimeError) as exc:
        log.warning(f"{SOURCE.name} not built ({exc}): the GRU steps run as torch operations")
        return None
    for name, counts, pointers in KERNELS:
        getattr(lib, name).argtypes = [_count] * counts + [_pointer] * pointers
        getattr(lib, name).restype = None
    lib.edge_units.argtypes, lib.edge_units.restype = [_count, _count], _count
    return lib


def _build(hidden: int) -> Path:
    """The shared library for ``hidden``, compiled unless a build of the same source,
    compiler and flags is already there."""
    compiler = shutil.which(os.environ.get("CC", "cc"))
    if compiler is None:
        raise RuntimeError(f"no C compiler: {os.environ.get('CC', 'cc')} is not on the PATH")
    version = subprocess.run([compiler, "--version"], capture_output=True, text=True).stdout
    # -march=native means another instruction set on another CPU: the predefined macros
    # name it, so a cache folder shared between machines (a network home) never serves a foreign build.
    macros = [compiler, "-march=native", "-dM", "-E", "-x", "c", os.devnull]
    cpu = subprocess.run(macros, capture_output=True, text=True).stdout
    sizes = [f"-DHIDDEN={hidden}", f"-DLANES={LANES}", f"-DCHUNK_BLOCKS={CHUNK_BLOCKS}"]
    flags = [*FLAGS, *_openmp_flags(cpu), *sizes]
    key = hashlib.sha256("\n".join([SOURCE.read_text(), compiler, version, cpu, *flags]).encode()).hexdigest()[:16]
    folder = kernel_folder()
    target = folder / f"fused_gru_{hidden}_{key}.so"
    if target.exists():
        os.utime(target)  # its time is its last use: prune_unused keeps what some checkout still loads
        return target
    partial = folder / f".{target.name}.{os.getpid()}"  # renamed whole: parallel builds never see half a file
    built = subprocess.run([compiler, *flags, str(SOURCE), "-o", str(partial)], capture_output=True, text=True)
    if built.returncode != 0:
        partial.unlink(missing_ok=True)
        raise RuntimeError(f"{Path(compiler).name} failed: " + (built.stderr.strip().splitlines() or ["?"])[0])
    os.replace(partial, target)
    prune_unused(folder)
    return target


def prune_unused(folder: Path, days: float = UNUSED_DAYS) -> None:
    """Delete the builds (of any source version, CPU or size) not loaded for ``days``: every
    change of the kernel's source makes new ones, and a cache keeps them all otherwise. A
    build in use is touched at every load, so another checkout's stays; one deleted while
    a process had it mapped stays valid for that process."""
    cutoff = time.time() - days * 86400
    for path in folder.glob("fused_gru_*.so"):
        if path.stat().st_mtime < cutoff:
            path.unlink(missing_ok=True)


def kernel_folder() -> Path:
    """The user's own folder of kernel builds, made private if new; a RuntimeError
    (the caller falls back to torch's operations) where someone else could write to it."""
    folder = platformdirs.user_cache_path("piers-bench") / "kernels"
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    status = folder.stat()
    if status.st_uid != os.getuid() or status.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise RuntimeError(f"{folder} is not this user's own (owner or group/other write permission)")
    return folder


def _openmp_flags(macros: str) -> list[str]:
    """``-fopenmp`` where torch runs its threads on GNU OpenMP, loaded in this process as
    ``libgomp.so.1``, and the compiler (its predefined ``macros``) is GCC: the kernel's
    ``libgomp.so.1`` is then that library, and its parallel loops run on torch's thread
    pool (a second runtime's threads, such as clang's libomp, would compete with torch's,
    which spin between parallel regions). Elsewhere the kernel runs on one thread."""
    gcc = "__GNUC__" in macros and "__clang__" not in macros
    if not gcc or "parallel backend: OpenMP" not in torch.__config__.parallel_info():
        return []
    loaded = [Path(path).name for path in mapped_files() if "libgomp" in path]
    return ["-fopenmp"] if loaded == ["libgomp.so.1"] else []


def covers(*tensors: torch.Tensor) -> bool:
    """Whether the kernel handles these tensors: float32 on the CPU."""
    return all(t.device.type == "cpu" and t.dtype == torch.float32 for t in tensors)


def _address(t: torch.Tensor | None) -> int | None:
    return None if t is None else t.data_ptr()


def _saved(like: torch.Tensor, blocks: int, steps: int) -> torch.Tensor:
    """What the forward pass keeps for the backward one: per block of rows and step,
    ``SAVED_PER_ROW`` lane vectors per hidden channel of ``like``."""
    return like.new_empty(blocks * steps * LANES * SAVED_PER_ROW * like.shape[-1])


def _forward(kernel: Kernel, gates, h0, weight, bias, keep: bool) -> tuple[torch.Tensor, torch.Tensor | None]:
    rows, steps, hidden = gates.shape[0], gates.shape[1], h0.shape[-1]
    out = h0.new_empty(rows, steps, hidden)
    saved = _saved(h0, _ceil_div(rows, LANES), steps) if keep else None
    kernel.gru_forward(torch.get_num_threads(), rows, steps, *map(_address, (gates, h0, weight, bias, out, saved)))
    return out, saved


def _unit_grads(weight: torch.Tensor, units: int) -> torch.Tensor:
    """Scratch for the weight and bias gradients of each unit of work, added up in order."""
    return weight.new_empty(units, weight.numel() + weight.shape[0])


class _Sequence(torch.autograd.Function):
    @staticmethod
    def forward(ctx, kernel, gates, h0, weight, bias):
        out, saved = _forward(kernel, gates, h0, weight, bias, keep=True)
        ctx.kernel = kernel
        ctx.save_for_backward(h0, out, weight, saved)
        return out

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad):
        h0, out, weight, saved = ctx.saved_tensors
        grad = grad.contiguous()
        d_gates = out.new_empty(*out.shape[:-1], weight.shape[0])
        d_h0, d_weight, d_bias = torch.empty_like(h0), torch.empty_like(weight), weight.new_empty(weight.shape[0])
        scratch = _unit_grads(weight, _ceil_div(out.shape[0], CHUNK_BLOCKS * LANES))
        addresses = map(_address, (grad, h0, out, weight, saved, d_gates, d_h0, d_weight, d_bias, scratch))
        ctx.kernel.gru_backward(torch.get_num_threads(), out.shape[0], out.shape[1], *addresses)
        return None, d_gates, d_h0, d_weight, d_bias


def sequence(
    kernel: Kernel, gates: torch.Tensor, h0: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor
) -> torch.Tensor:
    """Every step's state ``(R, T, H)`` from the input's share of the gates ``(R, T, 3H)``
    (bias included), the start ``h0 (R, H)``, the hidden weights ``(3H, H)`` and bias."""
    gates, h0, weight, bias = (t.contiguous() for t in (gates, h0, weight, bias))
    if torch.is_grad_enabled() and any(t.requires_grad for t in (gates, h0, weight, bias)):
        return _Sequence.apply(kernel, gates, h0, weight, bias)
    return _forward(kernel, gates, h0, weight, bias, keep=False)[0]


def _edge_forward(kernel: Kernel, edges, edge_gates, ends, h, weight, bias, frame, keep: bool):
    graphs, n_edges, frames = h.shape[0], h.shape[1], _frames(frame)
    out, summed = torch.empty_like(h), h.new_empty(graphs, edges.n_nodes, h.shape[-1] * (1 + frames))
    saved = _saved(h, graphs * _ceil_div(n_edges, LANES), 1) if keep else None  # each graph starts a block
    tensors = (edges.senders, edges.receivers, edge_gates, ends, h, weight, bias, frame, out, summed, saved)
    kernel.gru_edge_forward(torch.get_num_threads(), graphs, n_edges, edges.n_nodes, frames, *map(_address, tensors))
    return out, summed, saved


def _frames(frame: torch.Tensor | None) -> int:
    return 0 if frame is None else frame.shape[-1]


def _frame_grad(edges, out: torch.Tensor, grad_summed: torch.Tensor, frames: int) -> torch.Tensor:
    """The gradient of the frame columns ``(B, E, frames)``: each edge's state times the
    receiver's gradient of its products (a model input only where a caller asks for it)."""
    at_receiver = edges.gather(grad_summed[..., out.shape[-1] :], "receivers").unflatten(-1, (-1, frames))
    return (out[..., None] * at_receiver).sum(-2)


class _EdgeStep(torch.autograd.Function):
    @staticmethod
    def forward(ctx, kernel, edges, edge_gates, ends, h, weight, bias, frame):
        out, summed, saved = _edge_forward(kernel, edges, edge_gates, ends, h, weight, bias, frame, keep=True)
        ctx.kernel, ctx.edges = kernel, edges
        ctx.save_for_backward(h, weight, saved, frame, out if ctx.needs_input_grad[7] else None)
        return out, summed

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad, grad_summed):
        h, weight, saved, frame, out = ctx.saved_tensors
        edges, frames = ctx.edges, _frames(frame)
        grad = torch.zeros_like(h) if grad is None else grad.contiguous()
        width = h.shape[-1] * (1 + frames)
        grad_summed = h.new_zeros(h.shape[0], edges.n_nodes, width) if grad_summed is None else grad_summed.contiguous()
        d_edge_gates = h.new_empty(*h.shape[:-1], weight.shape[0])
        d_ends = h.new_empty(h.shape[0], edges.n_nodes, 2, weight.shape[0])
        d_h, d_weight, d_bias = torch.empty_like(h), torch.empty_like(weight), weight.new_empty(weight.shape[0])
        tensors = (edges.senders, edges.receivers, grad, grad_summed, h, weight, frame, saved)
        outputs = (d_edge_gates, d_ends, d_h, d_weight, d_bias)
        # named: a tensor only the map's tuple held would be freed when the map is exhausted, before the call
        scratch = _unit_grads(weight, ctx.kernel.edge_units(h.shape[0], h.shape[1]))
        addresses = map(_address, (*tensors, *outputs, scratch))
        ctx.kernel.gru_edge_backward(torch.get_num_threads(), h.shape[0], h.shape[1], edges.n_nodes, frames, *addresses)
        d_frame = _frame_grad(edges, out, grad_summed, frames) if out is not None else None
        return None, None, *outputs, d_frame


def edge_step(
    kernel: Kernel, edges, edge_gates, ends, h, weight, bias, frame: torch.Tensor | None = None
) -> tuple[torch.Tensor, torch.Tensor]:
    """One step on a graph's directed edges ``edges`` (an ``EdgeIndex``) for ``B`` graphs:
    the new states ``(B, E, H)`` and their sums at the receivers ``(B, N, H (1 + F))``,
    with ``frame (B, E, F)`` the states' products with its columns after the states
    (``receiver_sums`` in gru.py), the gate share of each edge being its own ``edge_gates
    (B, E, 3H)`` plus its sender's and its receiver's from ``ends (B, N, 2, 3H)``
    (``EdgeIndex.from_ends``)."""
    edge_gates, ends, h, weight, bias = (t.contiguous() for t in (edge_gates, ends, h, weight, bias))
    frame = None if frame is None else frame.contiguous()
    inputs = (edge_gates, ends, h, weight, bias) + (() if frame is None else (frame,))
    if torch.is_grad_enabled() and any(t.requires_grad for t in inputs):
        return _EdgeStep.apply(kernel, edges, edge_gates, ends, h, weight, bias, frame)
    return _edge_forward(kernel, edges, edge_gates, ends, h, weight, bias, frame, keep=False)[:2]
