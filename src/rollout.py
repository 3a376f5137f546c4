"""Inference (Algorithm 1): autoregressive rollouts and teacher-forced one-step
predictions, the same for every model.

Each step the model predicts accelerations from the current displacement history;
the integrator d(n+1) = dt^2 a(n) + 2 d(n) - d(n-1) advances it, and prescribed
degrees of freedom (supports, handles) take their recorded values. Loads are known
at every step. Displacements stay in float64.
"""

from __future__ import annotations

import torch

from src.data.datamodule import Trajectories
from src.kinematics import integrate


def _start_hidden(module, data: Trajectories, start: int, index: slice):
    force = None if data.internal_force is None else data.internal_force[index, start - 1]
    return module.initial_hidden(force, data.displacement[index].shape[0])


@torch.no_grad()
def rollout(module, data: Trajectories, start: int, steps: int) -> torch.Tensor:
    """Predicted displacements of steps start+1 .. start+steps, ``(R, steps, N, D)``,
    from the recorded steps start-2 .. start and the hidden state at start-1."""
    g = module.graph
    d = data.displacement[:, start - 2 : start + 1].clone()
    hidden = _start_hidden(module, data, start, slice(None))
    accel_norm = module.norm["acceleration"]
    out = []
    for k in range(steps):
        inputs = module.step_inputs(d, data.external_force[:, start + k])
        accel, hidden = module.net.step(inputs, hidden)
        nxt = integrate(d[:, 1], d[:, 2], accel_norm.inverse(accel), g.dt)
        nxt = torch.where(g.fixed, data.displacement[:, start + k + 1], nxt)
        out.append(nxt)
        d = torch.stack([d[:, 1], d[:, 2], nxt], dim=1)
    return torch.stack(out, dim=1)


@torch.no_grad()
def one_step(module, data: Trajectories, start: int = 2, chunk: int = 256) -> torch.Tensor:
    """Teacher-forced predictions of steps start+1 .. T-1 from recorded histories (the
    hidden state runs along the recorded trajectory): ``(R, T-1-start, N, D)``."""
    g = module.graph
    d = data.displacement
    steps = d.shape[1] - 1 - start
    hidden = _start_hidden(module, data, start, slice(None))
    preds = []
    for first in range(0, steps, chunk):
        n = torch.arange(start + first, start + min(first + chunk, steps))
        history = torch.stack([d[:, n - 2], d[:, n - 1], d[:, n]], dim=2)
        accel, hidden = module.unroll(module.step_inputs(history, data.external_force[:, n]), hidden)
        nxt = integrate(d[:, n - 1], d[:, n], module.norm["acceleration"].inverse(accel), g.dt)
        preds.append(torch.where(g.fixed, d[:, n + 1], nxt))
    return torch.cat(preds, dim=1)
