"""Why the fused GRU kernel is a C library loaded by ctypes rather than torch.compile or a
torch C++ extension (issue 29, docs/performance.md): the edge step, forward and backward,
timed in turns by the fused kernel, by ``torch.compile`` of the same step's torch
operations (inductor, one graph, no breaks) and eagerly, at the beam's and the plate's
shapes; and the first build of a one-line torch C++ extension, against the kernel's.

    python docs/studies/compile_vs_fused.py [--threads 2] [--extension]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from src.bench import interleaved_seconds  # noqa: E402
from src.models import fused_gru  # noqa: E402
from src.models.gru import EdgeGRU  # noqa: E402
from src.models.incidence import EdgeIndex  # noqa: E402

SHAPES = {  # graphs, edges, nodes, hidden channels: a training batch of each scene's Piers
    "beam": (12, 20, 11, 32),
    "plate": (4, 5040, 2600, 6),
}


def edge_step_seconds(graphs: int, n_edges: int, nodes: int, hidden: int, rounds: int) -> dict[str, float]:
    g = torch.Generator().manual_seed(0)
    senders, receivers = (torch.randint(0, nodes, (n_edges,), generator=g) for _ in range(2))
    edges = EdgeIndex(senders, receivers, nodes)
    gru = EdgeGRU(11, hidden)
    weight, bias = gru.weight_hh_l0, gru.bias_hh_l0
    inputs = [torch.randn(graphs, n_edges, 3 * hidden), torch.randn(graphs, nodes, 2, 3 * hidden)]
    inputs = [t.requires_grad_() for t in (*inputs, torch.randn(graphs, n_edges, hidden))]

    def by_torch(edge_gates, ends, h):  # the step as plain tensor operations, which dynamo traces whole
        gates = edge_gates + ends[:, senders, 0] + ends[:, receivers, 1]
        gh = h @ weight.t() + bias
        r = torch.sigmoid(gates[..., :hidden] + gh[..., :hidden])
        z = torch.sigmoid(gates[..., hidden : 2 * hidden] + gh[..., hidden : 2 * hidden])
        n = torch.tanh(gates[..., 2 * hidden :] + r * gh[..., 2 * hidden :])
        new = n + z * (h - n)
        return new, new.new_zeros(graphs, nodes, hidden).index_add_(1, receivers, new)

    def fused(edge_gates, ends, h):
        return gru.edge_step(edge_gates, ends, h, edges)

    def run(step) -> None:
        new, summed = step(*inputs)
        (new.sum() + summed.sum()).backward()

    compiled = torch.compile(by_torch)
    started = time.perf_counter()
    run(compiled)
    compile_seconds = time.perf_counter() - started
    steps = {"fused kernel": fused, "torch.compile": compiled, "eager torch": by_torch}
    seconds = interleaved_seconds({name: (lambda s=s: run(s)) for name, s in steps.items()}, rounds, 20)
    return {"compile_s": compile_seconds, **{name: float(np.median(v)) for name, v in seconds.items()}}


def extension_build_seconds() -> float:
    from torch.utils.cpp_extension import load_inline

    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder:
        load_inline("one_line", cpp_sources=["torch::Tensor twice(torch::Tensor x) { return x * 2; }"],
                    functions=["twice"], build_directory=folder, extra_cflags=["-O3"])
    return time.perf_counter() - started


def kernel_build_seconds(hidden: int = 41) -> float:  # a size no other caller builds
    started = time.perf_counter()
    path = fused_gru._build(hidden)
    elapsed = time.perf_counter() - started
    path.unlink()
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=10)
    parser.add_argument("--extension", action="store_true", help="also time a torch C++ extension's first build")
    options = parser.parse_args()
    torch.set_num_threads(options.threads)
    if fused_gru.library(6) is None:
        sys.exit("the fused kernel cannot be built here")
    for scene, shape in SHAPES.items():
        t = edge_step_seconds(*shape, options.rounds)
        print(f"{scene} {shape}: edge step forward + backward, fused {t['fused kernel'] * 1e6:.0f} us, "
              f"torch.compile {t['torch.compile'] * 1e6:.0f} us ({t['torch.compile'] / t['fused kernel']:.2f} x; "
              f"compiled in {t['compile_s']:.1f} s), eager {t['eager torch'] * 1e6:.0f} us")
    if options.extension:
        print(f"first build: a one-line torch C++ extension {extension_build_seconds():.1f} s, "
              f"the fused kernel {kernel_build_seconds():.1f} s")


if __name__ == "__main__":
    main()
