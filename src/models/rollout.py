"""Inference (Algorithm 1): autoregressive rollouts and teacher-forced one-step
predictions, the same for every model.

Each step the model predicts accelerations (and any extra node targets, such as the
plate's von Mises stress) from the current displacement history; the integrator
d(n+1) = dt^2 a(n) + 2 d(n) - d(n-1) advances it, and prescribed degrees of freedom
(supports, clamps, handles) take their recorded values. Loads are known at every
step. Displacements stay in float64.
"""
from __future__ import annotations

import contextlib
import functools

import torch

from src.common.progress import progress
from src.data.trajectories import FIRST_START, Trajectories
from src.kinematics import integrate
from src.models.groups import graphs_per_block

Prediction = tuple[torch.Tensor, dict[str, torch.Tensor]]  # displacements, extra targets


def on_module_device(predict):
    """Run ``predict(module, data, ...)`` on the module's device and return its
    predictions where the data were, so that callers compare them with the data as they are."""

    @functools.wraps(predict)
    def wrapped(module, data: Trajectories, *args, **kwargs) -> Prediction:
        home, device = data.displacement.device, module.device
        if home == device:
            return predict(module, data, *args, **kwargs)
        pred, extras = predict(module, data.to(device), *args, **kwargs)
        return pred.to(home), {name: value.to(home) for name, value in extras.items()}

    return wrapped


def flushing_subnormals() -> bool:
    """Whether float subnormals are flushed to zero on this thread (torch has no getter:
    a subnormal survives the float conversion only when flushing is off)."""
    return torch.tensor(1e-40, dtype=torch.float32).item() == 0.0


@contextlib.contextmanager
def denormals_flushed():
    """Float subnormals read and written as zero on this thread while inside. Over
    hundreds of steps states can decay into the subnormal range, where x86 arithmetic
    takes a slow path (a 398-step cloth rollout: 0.83 x the time flushed); the values
    changed are below 1.2e-38. Restores the previous mode."""
    was_on = flushing_subnormals()
    torch.set_flush_denormal(True)
    try:
        yield
    finally:
        torch.set_flush_denormal(was_on)


def loads_at(data: Trajectories, steps) -> torch.Tensor | None:
    """The recorded loads at ``steps`` (an index or indices), or None for a scene without."""
    return None if data.external_force is None else data.external_force[:, steps]


def start_hidden(module, data: Trajectories, start: int) -> torch.Tensor:
    """The hidden state a rollout or teacher-forced pass from ``start`` begins with."""
    force = None if data.internal_force is None else data.internal_force[:, start - 1]
    return module.initial_hidden(force, data.displacement.shape[0])


def in_groups(predict):
    """Run ``predict(module, data, ...)`` on groups of at most ``graphs_per_block``
    trajectories (``src/models/groups.py``: on the CPU, within the blocks glibc reuses)
    and join their predictions."""

    @functools.wraps(predict)
    def wrapped(module, data: Trajectories, *args, **kwargs) -> Prediction:
        group, total = graphs_per_block(module), data.displacement.shape[0]
        if total <= group:
            return predict(module, data, *args, **kwargs)
        parts = [predict(module, data.map(lambda x: x[i : i + group]), *args, **kwargs) for i in range(0, total, group)]
        return torch.cat([p for p, _ in parts]), {k: torch.cat([e[k] for _, e in parts]) for k in parts[0][1]}

    return wrapped


@torch.inference_mode()  # no_grad, and no view or version bookkeeping: 2-11 % of a rollout step
@denormals_flushed()
@on_module_device
@in_groups
def rollout(module, data: Trajectories, start: int, steps: int) -> Prediction:
    """Predicted states of steps start+1 .. start+steps, ``(R, steps, N, D)`` (and
    ``(R, steps, N, k)`` per extra target), from the recorded steps start-2 .. start and
    the hidden state at start-1."""
    g = module.graph
    d = data.displacement[:, start - 2 : start + 1].clone()
    hidden = start_hidden(module, data, start)
    out, extras = [], {name: [] for name in module.targets}
    for k in progress(range(steps), "rollout"):
        loads = loads_at(data, start + k)
        inputs, amplitude = module.step_inputs(d, loads)
        raw, hidden = module.net.step(inputs, hidden)
        accel, extra = module.split_outputs(raw, loads, amplitude)
        nxt = torch.where(g.fixed, data.displacement[:, start + k + 1], integrate(d[:, 1], d[:, 2], accel, g.dt))
        out.append(nxt)
        for name, value in extra.items():
            extras[name].append(value)
        d = torch.stack([d[:, 1], d[:, 2], nxt], dim=1)
    return torch.stack(out, dim=1), {name: torch.stack(v, dim=1) for name, v in extras.items()}


@torch.inference_mode()
@denormals_flushed()
@on_module_device
@in_groups
def one_step(module, data: Trajectories, start: int = FIRST_START) -> Prediction:
    """Teacher-forced predictions of steps start+1 .. T-1 from recorded histories (the
    hidden state runs along the recorded trajectory): ``(R, T-1-start, N, D)``, in chunks
    of steps whose graphs (trajectories x steps) stay within ``graphs_per_block``."""
    g = module.graph
    d = data.displacement
    steps = d.shape[1] - 1 - start
    chunk = max(1, graphs_per_block(module) // d.shape[0])
    hidden = start_hidden(module, data, start)
    preds, extras = [], {name: [] for name in module.targets}
    for first in range(0, steps, chunk):
        n = torch.arange(start + first, start + min(first + chunk, steps))
        history = torch.stack([d[:, n - 2], d[:, n - 1], d[:, n]], dim=2)
        loads = loads_at(data, n)
        inputs, amplitude = module.step_inputs(history, loads)
        raw, hidden = module.unroll(inputs, hidden)
        accel, extra = module.split_outputs(raw, loads, amplitude)
        preds.append(torch.where(g.fixed, d[:, n + 1], integrate(d[:, n - 1], d[:, n], accel, g.dt)))
        for name, value in extra.items():
            extras[name].append(value)
    return torch.cat(preds, dim=1), {name: torch.cat(v, dim=1) for name, v in extras.items()}
