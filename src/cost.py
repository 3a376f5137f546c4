"""Error against run time: the learned models beside the reference solver at other
substeps and coarser meshes, scored on the same test trajectories.

    python -m src.cost data=plate [scale=default]

The solver replays the test split's forcing (nodal loads, lumped onto a coarser mesh by
linear interpolation; the cloth's wind as it is) at every variant of conf/cost.yaml, and
its displacements, interpolated back to the test mesh's nodes, are scored at the report
horizons against its finest variant. The learned models' rows are their table runs
(metrics.json): training time, rollout time per step and rollout RMSE against the test
data, which are the solver's `data` variant. Written to results/<scene>/cost[_<scale>].*.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, open_dict
from pydantic import PositiveFloat, PositiveInt

from src.common.errors import ConfigError, SolverError
from src.common.schema import Group, check
from src.data.store import load_split
from src.evaluate import check_horizons
from src.harness.cli import command
from src.metrics import divergence_step, rollout_rmse
from src.physics.transfer import interpolation_matrix, parametric_coordinates
from src.reports.cost import write_cost_report
from src.reports.tables import table_runs
from src.scenes import resized, scene_module
from src.scenes.schema import Courant

log = logging.getLogger(__name__)


class Variant(Group):
    mesh: PositiveFloat  # x the data's mesh divisions
    courant: Courant | None  # null: the data's substep


class Options(Group):  # conf/cost.yaml
    split: str
    reference: str
    timing_seconds: PositiveFloat
    plot_horizons: PositiveInt
    variants: dict[str, Variant]


def variant_data(data: DictConfig, variant: DictConfig) -> DictConfig:
    """``data`` at a variant's substep fraction and mesh size."""
    out = resized(data, float(variant.mesh))
    if variant.courant is not None:
        with open_dict(out):
            out.solver.courant = float(variant.courant)
            out.solver.substep = "auto"
    return out


def solver_row(
    name: str, data: DictConfig, split: str, forcing: np.ndarray, points: np.ndarray, timing_seconds: float
) -> dict[str, Any]:
    """Replay ``forcing`` on a variant's discretisation; displacements at the test mesh's
    ``points``, the substep and the seconds per trajectory and data step: the fastest of
    replays repeated until ``timing_seconds`` are spent, so that a cheap replay's figure is
    not one slow spell of a shared machine (the replays give the same displacements)."""
    scene = scene_module(data.scene)
    plan = scene.plan_split(data, split)  # sets the solver up; integration is lazy and not used
    static = plan.static
    cells = static["cells"] if "cells" in static else static["elements"]
    to_points = interpolation_matrix(points, parametric_coordinates(static["reference_position"]), cells)
    load = forcing if forcing.ndim == 3 else np.einsum("pv,btpd->btvd", to_points, forcing)
    batch = int(data.solver.batch)
    row = {
        "method": f"Solver: {name}",
        "nodes": len(static["reference_position"]),
        "substep_s": float(data.dt) / int(plan.attrs["substeps"]),
    }
    seconds: list[float] = []
    while not seconds or sum(seconds) < timing_seconds:
        begin = time.perf_counter()
        try:
            disp = np.concatenate([scene.respond(data, load[i : i + batch]) for i in range(0, len(load), batch)])
        except SolverError as exc:
            return row | {"displacement": None, "note": str(exc)}
        seconds.append(time.perf_counter() - begin)
    return row | {
        "displacement": np.einsum("pv,btvd->btpd", to_points, disp),
        "seconds_per_step": min(seconds) / (load.shape[0] * load.shape[1]),
        "note": "",
    }


def score(pred: np.ndarray, truth: np.ndarray, starts: list[int], horizons: list[int], factor: float) -> dict:
    """Rollout RMSE at each horizon after every start, as the models are scored (a
    horizon at or past divergence has none), and the divergence step."""
    horizon = max(horizons)

    def windows(x: np.ndarray) -> torch.Tensor:  # rollout steps 1..horizon after each start, stacked
        return torch.from_numpy(np.concatenate([x[:, s + 1 : s + 1 + horizon] for s in starts]))

    p, t = windows(pred), windows(truth)
    diverged = divergence_step(p, t, factor * float(t.abs().max()))
    return {"rollout_rmse": rollout_rmse(p, t, horizons, diverged), "diverged_at": diverged}


def model_rows(cfg: DictConfig) -> list[dict[str, Any]]:
    return [
        {
            "method": run["row"],
            "model": run["label"],
            "nodes": None,
            "substep_s": None,
            "train_seconds": run["train_seconds"],
            "seconds_per_step": run["rollout_seconds_per_step"],
            "rollout_rmse": run["rollout_rmse"],
            "diverged_at": run["diverged_at"],
            "commit": run["commit"],
            "machine": run["machine"],
            "date": run["date"],
        }
        for run in table_runs(cfg.paths.results_dir, cfg.data.name, cfg.scale.name)
    ]


@command("cost")
def main(cfg: DictConfig) -> None:
    if not hasattr(scene_module(cfg.data.scene), "respond"):
        raise ConfigError(f"data={cfg.data.name} has no solver to compare with (its trajectories are read from files)")
    check(Options, {key: cfg.get(key) for key in Options.model_fields})
    if cfg.reference not in cfg.variants:
        raise ConfigError(f"reference={cfg.reference} is not one of variants ({', '.join(cfg.variants)})")
    timing = float(cfg.timing_seconds)
    variants = {name: variant_data(cfg.data, variant) for name, variant in cfg.variants.items()}
    split = str(cfg.split)
    test = load_split(cfg.data, split, cfg.paths.data_dir)
    horizons, starts = check_horizons(cfg.eval, int(test.attrs["steps"]))
    steps = max(starts) + max(horizons) + 1
    forcing = np.asarray(test[scene_module(cfg.data.scene).FORCING][:, :steps], dtype=np.float64)
    points = parametric_coordinates(test["reference_position"])
    models = model_rows(cfg)
    solver = {}
    for name, variant in variants.items():
        solver[name] = solver_row(name, variant, split, forcing, points, timing)
        done = solver[name]
        log.info(f"solver {name}: " + (done["note"] or f"{done['seconds_per_step']:.3g} s per trajectory and step"))
    finest = solver[cfg.reference]["displacement"]
    if finest is None:
        raise SolverError(f"reference={cfg.reference}: {solver[cfg.reference]['note']}")
    factor = float(cfg.eval.divergence_factor)
    for row in solver.values():
        disp = row.pop("displacement")
        row |= score(disp, finest, starts, horizons, factor) if disp is not None else {"rollout_rmse": {}}
    rows = list(solver.values()) + models
    scale = str(cfg.scale.name)
    stem = "cost" if scale == "default" else f"cost_{scale}"
    write_cost_report(
        Path(cfg.paths.results_dir) / str(cfg.data.name) / stem,
        rows,
        cfg,
        horizons,
        f"`python -m src.cost data={cfg.data.name} scale={scale}`",
    )


if __name__ == "__main__":
    main()
