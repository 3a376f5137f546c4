"""Why the networks' linear maps go to oneDNN above a size (src/models/dense.py,
docs/performance.md): the three products of a linear layer (forward, the input's
gradient, the weight's gradient) at the networks' shapes, timed in turns by torch's
default (MKL on the CPU) and by oneDNN (``torch.ops.mkldnn._linear_pointwise``); the
small shapes show the size below which oneDNN's fixed cost per call loses.

    python docs/studies/dense_libraries.py [--threads 2] [--rounds 7]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from src.bench import interleaved_seconds  # noqa: E402

SHAPES = {  # rows, inputs, outputs
    "plate rollout, node update hidden layer (4 graphs)": (924, 128, 128),
    "plate rollout, node update input layer": (924, 67, 128),
    "plate rollout, GRU edge gates (5,040 edges)": (5040, 13, 96),
    "plate rollout, end nodes' gate shares": (924, 32, 192),
    "plate training, decoder over a window (20 steps)": (18480, 128, 128),
    "beam rollout, hidden layer (8 graphs of 21 nodes)": (168, 128, 128),
    "small: 240 rows, 67 -> 128": (240, 67, 128),
    "small: 88 rows, 128 -> 128": (88, 128, 128),
}


def onednn(rows: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    return torch.ops.mkldnn._linear_pointwise(rows, weight, None, "none", [], "")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=torch.get_num_threads())
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(f"{args.threads} threads; microseconds per call (median of {args.rounds} rounds); ratio: MKL / oneDNN")
    print(f"{'shape':52s} {'M mult-adds':>11s} | {'product':9s} {'MKL us':>8s} {'oneDNN us':>9s} {'ratio':>6s}")
    for label, (m, k, n) in SHAPES.items():
        x, w, g = torch.randn(m, k), torch.randn(n, k), torch.randn(m, n)
        products = {
            "forward": (lambda: x @ w.t(), lambda: onednn(x, w)),
            "d input": (lambda: g @ w, lambda: onednn(g, w.t())),
            "d weight": (lambda: g.t() @ x, lambda: onednn(g.t(), x.t())),
        }
        for name, (mkl, dnn) in products.items():
            number = max(1, int(2e7 // (m * k * n)))
            with torch.no_grad():
                seconds = interleaved_seconds({"mkl": mkl, "onednn": dnn}, args.rounds, number)
            a, b = (float(np.median(seconds[key])) * 1e6 for key in ("mkl", "onednn"))
            print(f"{label:52s} {m * k * n / 1e6:11.2f} | {name:9s} {a:8.1f} {b:9.1f} {a / b:6.2f}")


if __name__ == "__main__":
    main()
