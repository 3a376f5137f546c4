"""How predictable a mesh scene's next step is from a neighbourhood of its recent past,
by least squares (docs/learning_study.md, the plate).

For every free node, a ridge regression with weights of its own (unlike a message-passing
network's shared ones) from the displacements d(n), d(n-1), d(n-2) of the nodes within
``hops`` mesh edges to its next-step correction d(n+1) - (2 d(n) - d(n-1)); fitted on the
training file, scored on the test file as RMSE against zero acceleration's (whose error is
that correction). A bound on what a model of that reach can do linearly, not a model.
``--loads`` adds the same nodes' loads at n, or at n and n + 1 (the solver ramps the load
from F(n) to F(n + 1) over the step, so d(n + 1) depends on both). The files' names carry
their config's hash (a stress case's test file sits beside the default's):

    python docs/studies/local_linear.py data/plate/train-<hash>.h5 data/plate/test-<hash>.h5 --hops 1,2,5
    python docs/studies/local_linear.py data/plate/train-<hash>.h5 data/plate/test-<hash>.h5 --hops 1 --loads next
"""

from __future__ import annotations

import argparse

import h5py
import numpy as np

RIDGE = 1e-5  # x the number of samples: a small, fixed shrinkage of the normal equations
LOAD_STEPS = {"none": (), "current": (0,), "next": (0, 1)}  # which loads join the inputs, as offsets from n


def windows(path: str, loads: str = "none") -> tuple[np.ndarray, np.ndarray]:
    """Inputs (samples, N, 9 + 3 per load step) and targets (samples, N, 3) of every step
    of every trajectory."""
    with h5py.File(path, "r") as f:
        d = f["displacement"][:]
        force = f["external_force"][:] if LOAD_STEPS[loads] else None
    t = d.shape[1]
    past = [d[:, 2 - lag : t - 1 - lag] for lag in range(3)]
    x = np.concatenate(past + [force[:, 2 + ahead : t - 1 + ahead] for ahead in LOAD_STEPS[loads]], -1)
    y = d[:, 3:] - (2 * d[:, 2:-1] - d[:, 1:-2])
    return x.reshape(-1, *x.shape[2:]), y.reshape(-1, *y.shape[2:])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("train")
    parser.add_argument("test")
    parser.add_argument("--hops", default="1,2,3,5")
    parser.add_argument("--loads", choices=list(LOAD_STEPS), default="none")
    args = parser.parse_args()
    with h5py.File(args.train, "r") as f:
        cells, free = f["cells"][:], f["boundary"][:].sum(1) == 0
    n = free.shape[0]
    adjacent = np.zeros((n, n), dtype=int)
    for cell in cells:
        adjacent[np.ix_(cell, cell)] = 1
    x, y = windows(args.train, args.loads)
    xt, yt = windows(args.test, args.loads)
    mean, std = x.mean(0), x.std(0) + 1e-30
    x, xt = (x - mean) / std, (xt - mean) / std
    for hops in map(int, args.hops.split(",")):
        reach = np.linalg.matrix_power(adjacent + np.eye(n, dtype=int), hops) > 0
        pred = np.zeros_like(yt)
        for i in np.flatnonzero(free):
            a = np.hstack([x[:, reach[i]].reshape(len(x), -1), np.ones((len(x), 1))])
            w = np.linalg.solve(a.T @ a + RIDGE * len(a) * np.eye(a.shape[1]), a.T @ y[:, i])
            pred[:, i] = np.hstack([xt[:, reach[i]].reshape(len(xt), -1), np.ones((len(xt), 1))]) @ w
        ratio = np.sqrt(((pred - yt)[:, free] ** 2).mean() / (yt[:, free] ** 2).mean())
        print(f"{hops} hops ({reach[free].sum(1).mean():.0f} nodes): {ratio:.3f} x zero acceleration's one-step RMSE")


if __name__ == "__main__":
    main()
