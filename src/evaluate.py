"""Evaluation on a held-out split (`eval.split`, the test split by default): one-step and
rollout RMSE at the report horizons, timings beside them, and the rollouts themselves
saved so that every number in a table can be recomputed."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import h5py
import torch
from omegaconf import DictConfig

from src.common.atomic import atomic_path
from src.common.errors import ConfigError
from src.common.schema import check
from src.data.trajectories import FIRST_START, Trajectories
from src.harness.schema import Eval
from src.metrics import divergence_step, rmse, rollout_rmse, zero_acceleration_one_step, zero_acceleration_rollout
from src.models.rollout import one_step, rollout
from src.scenes import scene_module


def check_eval(eval_cfg: DictConfig) -> tuple[list[int], list[int]]:
    """The report horizons (sorted) and rollout starts, the divergence factor checked too
    (src/harness/schema.py), before any data are read."""
    plan = check(Eval, eval_cfg, "eval")
    return sorted(plan.horizons), plan.starts


def check_horizons(eval_cfg: DictConfig, steps: int) -> tuple[list[int], list[int]]:
    """``check_eval``'s horizons and starts, which trajectories of ``steps`` steps must hold."""
    horizons, starts = check_eval(eval_cfg)
    if max(starts) + max(horizons) > steps - 1:
        raise ConfigError(
            f"eval.horizons up to {max(horizons)} from eval.starts up to {max(starts)} need test trajectories of "
            f"{max(starts) + max(horizons) + 1} steps; they have {steps} (data.steps)"
        )
    return horizons, starts


def evaluate(
    module, test: Trajectories, eval_cfg: DictConfig, data_cfg: DictConfig, rollout_file: Path
) -> dict[str, Any]:
    horizons, starts = check_horizons(eval_cfg, test.steps)
    horizon = max(horizons)
    module.eval()

    pred_one, extras_one = one_step(module, test)
    one = rmse(pred_one, test.displacement[:, 3:])
    d = test.displacement
    # Reference: the integrator with zero acceleration, d(n+1) = 2 d(n) - d(n-1). A model
    # must beat it to have learned anything about the dynamics.
    reference_one = rmse(zero_acceleration_one_step(d), d[:, 3:])

    windows = test.windows(starts, horizon)
    begin = time.perf_counter()
    pred, extras = rollout(module, windows, start=FIRST_START, steps=horizon)
    rollout_seconds = time.perf_counter() - begin
    truth = windows.displacement[:, 3 : 3 + horizon]
    reference = zero_acceleration_rollout(windows.displacement, FIRST_START, horizon)
    threshold = float(eval_cfg.divergence_factor) * float(truth.abs().max())
    diverged = divergence_step(pred, truth, threshold)

    solver_steps = max(starts) + horizon + 1
    solver_seconds = scene_module(data_cfg.scene).solve_seconds(data_cfg, str(eval_cfg.split), solver_steps)
    n_test = test.displacement.shape[0]

    with atomic_path(rollout_file) as tmp, h5py.File(tmp, "w") as f:
        f["prediction"] = pred.numpy()
        f["ground_truth"] = truth.numpy()
        f["trajectory"] = torch.arange(n_test).repeat(len(starts)).numpy()
        f["start"] = torch.tensor(starts).repeat_interleave(n_test).numpy()
        for name, value in extras.items():
            f[f"{name}_prediction"] = value.numpy()
            f[f"{name}_ground_truth"] = windows.targets[name][:, 3 : 3 + horizon].numpy()
        f.attrs["note"] = "states of rollout steps 1..H after each start; (window, step, node, channel)"

    # Extra node targets (the plate's stress): RMSE of the prediction at each step, like
    # the displacements, and no number past divergence.
    targets = {
        name: {
            "one_step_rmse": rmse(extras_one[name], test.targets[name][:, 3:]),
            "rollout_rmse": rollout_rmse(value, windows.targets[name][:, 3 : 3 + horizon], horizons, diverged),
        }
        for name, value in extras.items()
    }
    return {
        "one_step_rmse": one,
        "rollout_rmse": rollout_rmse(pred, truth, horizons, diverged),
        "diverged_at": diverged,
        "reference": {"one_step_rmse": reference_one, "rollout_rmse": rollout_rmse(reference, truth, horizons, None)},
        "rollout_seconds_per_step": rollout_seconds / (horizon * pred.shape[0]),
        "solver_seconds_per_step": solver_seconds / (solver_steps * n_test),
        "rollouts": pred.shape[0],
        "targets": targets,
    }
