"""Error metrics, defined once for every model (paper Eq. 13)."""

from __future__ import annotations

import numpy as np
import torch


def rmse(pred: torch.Tensor, truth: torch.Tensor) -> float:
    """Root mean square over every entry (steps, nodes, degrees of freedom)."""
    return float(torch.sqrt(torch.mean((pred.double() - truth.double()) ** 2)))


def zero_acceleration_one_step(displacement: torch.Tensor) -> torch.Tensor:
    """The reference predictor one step ahead, d(n+1) = 2 d(n) - d(n-1) (a(n) = 0), for
    steps 3 .. T-1 of ``(R, T, ...)`` trajectories: what a model must beat."""
    return 2 * displacement[:, 2:-1] - displacement[:, 1:-2]


def zero_acceleration_rollout(displacement: torch.Tensor, start: int, steps: int) -> torch.Tensor:
    """The reference predictor rolled out from the recorded steps start-1 and start: its
    prediction of steps start+1 .. start+steps of ``(R, T, ...)`` trajectories."""
    now, before = displacement[:, start : start + 1], displacement[:, start - 1 : start]
    k = torch.arange(1, steps + 1, dtype=displacement.dtype).view(1, steps, *[1] * (displacement.dim() - 2))
    return now + k * (now - before)


def divergence_step(pred: torch.Tensor, truth: torch.Tensor, threshold: float) -> int | None:
    """First rollout step (1-based) at which any trajectory is non-finite or off by
    more than ``threshold``; None if the rollout never diverges. ``(R, H, ...)``."""
    bad = ~torch.isfinite(pred) | ((pred - truth).abs() > threshold)
    per_step = bad.flatten(2).any(-1).any(0)
    hits = torch.nonzero(per_step)
    return None if hits.numel() == 0 else int(hits[0, 0]) + 1


def rollout_rmse(pred: torch.Tensor, truth: torch.Tensor, horizons: list[int], diverged_at: int | None) -> dict:
    """Eq. 13 at each horizon N: RMSE over rollout steps 1..N of all trajectories,
    nodes and degrees of freedom. A horizon at or past divergence has no RMSE."""
    out: dict[str, float | None] = {}
    for h in horizons:
        out[str(h)] = None if diverged_at is not None and diverged_at <= h else rmse(pred[:, :h], truth[:, :h])
    return out


def vibration_errors(pred: np.ndarray, truth: np.ndarray, dt: float, active: float, bands: int) -> dict[str, float]:
    """How well a rollout reproduces the vibration, not just the positions (Sec. 5.3, Fig. 15).

    ``pred``, ``truth``: ``(R, H, N, D)`` rollouts. Per rollout, node and degree of freedom
    whose true motion has an RMS of at least ``active`` x the largest in its rollout (so
    near-still ones do not dominate relative errors), after removing each signal's mean:
    the relative error of the dominant frequency and of the RMS amplitude, the phase lag
    at the true dominant frequency from the cross-spectrum (radians, absolute), and the
    relative error of the spectral power in ``bands`` equal frequency bands up to Nyquist.
    Means over those signals; NaN for a rollout that is not finite."""
    if not np.isfinite(pred).all():
        return {k: float("nan") for k in vibration_keys(bands)}
    p = np.moveaxis(pred - pred.mean(1, keepdims=True), 1, -1).reshape(pred.shape[0], -1, pred.shape[1])
    t = np.moveaxis(truth - truth.mean(1, keepdims=True), 1, -1).reshape(truth.shape[0], -1, truth.shape[1])
    rms_p, rms_t = np.sqrt((p**2).mean(-1)), np.sqrt((t**2).mean(-1))
    keep = (rms_t >= active * rms_t.max(axis=1, keepdims=True)) & (rms_t > 0)
    fp, ft = np.fft.rfft(p, axis=-1)[..., 1:], np.fft.rfft(t, axis=-1)[..., 1:]  # without the mean
    freq = np.fft.rfftfreq(p.shape[-1], dt)[1:]
    peak_t = np.abs(ft).argmax(-1)
    f_p, f_t = freq[np.abs(fp).argmax(-1)], freq[peak_t]
    cross = np.take_along_axis(fp * np.conj(ft), peak_t[..., None], -1)[..., 0]
    out = {
        "frequency": np.abs(f_p - f_t) / f_t,
        "amplitude": np.abs(rms_p - rms_t) / np.where(keep, rms_t, np.nan),
        "phase": np.abs(np.angle(cross)),
    }
    edges = np.linspace(0, len(freq), bands + 1).astype(int)
    for i, name in enumerate(vibration_keys(bands)[3:]):
        power_p = (np.abs(fp[..., edges[i] : edges[i + 1]]) ** 2).sum(-1)
        power_t = (np.abs(ft[..., edges[i] : edges[i + 1]]) ** 2).sum(-1)
        out[name] = np.abs(power_p - power_t) / np.where(power_t > 0, power_t, np.nan)
    return {k: float(np.nanmean(np.where(keep, v, np.nan))) for k, v in out.items()}


def vibration_keys(bands: int) -> list[str]:
    names = {3: ["low", "middle", "high"]}.get(bands, [f"band{i + 1}" for i in range(bands)])
    return ["frequency", "amplitude", "phase", *(f"psd_{n}" for n in names)]
