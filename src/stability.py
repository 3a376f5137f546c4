"""How long each model stays stable on stress cases it never saw, beside the solver.

    python -m src.stability data=plate [scale=default]

For every finished table run of the scene and scale (its best checkpoint), and every case
of conf/stability.yaml stress_cases (loads 3 x and 10 x, a stiffer material, no damping): the
test split regenerated with that change and long enough for ``horizon_factor`` x the
longest report horizon, a rollout from step 2, and the step at which it diverges (NaN,
Inf, or off by more than ``eval.divergence_factor`` x the largest true displacement).
The reference solver's row gives the substep it chose for the case, or why it refused.
Written to results/<scene>/stability[_<scale>].{md,csv}.
"""

from __future__ import annotations

import copy
import logging
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch
from omegaconf import DictConfig, OmegaConf, open_dict
from pydantic import PositiveInt

from src.common import provenance
from src.common.atomic import write_text
from src.common.errors import ConfigError, SolverError
from src.common.schema import Group, check
from src.data.store import load_split
from src.data.trajectories import FIRST_START, Trajectories
from src.evaluate import check_eval
from src.graphs import graph_from_split, graph_module
from src.harness.cli import command
from src.harness.run_folder import load_trained
from src.metrics import divergence_step
from src.models.module import SimulatorModule
from src.models.rollout import rollout
from src.reports.index import provenance_notes
from src.reports.tables import table_runs
from src.scenes import scene_module

log = logging.getLogger(__name__)
SOLVER = "Reference solver"


def stressed(data: DictConfig, case: DictConfig, name: str, steps: int) -> DictConfig:
    """``data`` with a stress case's keys scaled or set, and ``steps`` states."""
    out = copy.deepcopy(data)
    with open_dict(out):
        for key, factor in (case.get("scale") or {}).items():
            value = _existing(out, key, name)
            scaled = [float(v) * float(factor) for v in value] if OmegaConf.is_list(value) else float(value) * factor
            OmegaConf.update(out, key, scaled)
        for key, value in (case.get("set") or {}).items():
            _existing(out, key, name)
            OmegaConf.update(out, key, value)
        out.steps = steps
    return out


def _existing(cfg: DictConfig, key: str, case: str) -> Any:
    value = OmegaConf.select(cfg, key, default=None)
    if value is None:
        raise ConfigError(f"stress_cases.{cfg.name}.{case}: data={cfg.name} has no key {key}")
    return value


def solver_cell(data_cfg: DictConfig, data_set) -> str:
    """The substep the solver chose for a case and its energy balance over the case's
    trajectories (replayed with energy tracking), or why the balance is not defined."""
    substeps = int(data_set.attrs["substeps"])
    step = float(data_set.attrs["dt"]) / substeps
    scene = scene_module(data_cfg.scene)
    error = scene.energy_error(data_cfg, np.asarray(data_set[scene.FORCING], dtype=np.float64))
    balance = "energy balance not tracked (plastic)" if error is None else f"energy balance within {error:.1e}"
    return f"substep {step:.3g} s ({substeps} per data step), finite, {balance}"


def stress_cases(cfg: DictConfig) -> DictConfig:
    if cfg.data.name not in cfg.stress_cases:
        raise ConfigError(f"data={cfg.data.name} has no stress cases (conf/stability.yaml stress_cases)")
    return cfg.stress_cases[cfg.data.name]


class HorizonFactor(Group):  # conf/stability.yaml: the stress rollouts' length, x the longest report horizon
    horizon_factor: PositiveInt


def stress_horizon(cfg: DictConfig) -> int:
    factor = check(HorizonFactor, {"horizon_factor": cfg.get("horizon_factor")}).horizon_factor
    return factor * max(check_eval(cfg.eval)[0])


def run_case(
    cfg: DictConfig, name: str, case: DictConfig, models: dict[str, SimulatorModule], horizon: int
) -> dict[str, str]:
    data_cfg = stressed(cfg.data, case, name, horizon + 3)
    try:
        data_set = load_split(data_cfg, str(cfg.split), cfg.paths.data_dir)
    except SolverError as exc:
        return {SOLVER: f"refused: {exc}"} | {label: "- (no ground truth)" for label in models}
    targets = tuple(graph_module(data_cfg.scene).EXTRA_TARGETS)
    data = Trajectories.from_split(data_set, tuple(t for t in targets if t in data_set.arrays))
    graph = graph_from_split(str(data_cfg.scene), data_set)
    truth = data.displacement[:, 3 : 3 + horizon]
    threshold = float(cfg.eval.divergence_factor) * float(truth.abs().max())
    cells = {SOLVER: solver_cell(data_cfg, data_set)}
    for label, module in models.items():
        module.attach(graph)
        with torch.no_grad():
            pred, _ = rollout(module, data, start=FIRST_START, steps=horizon)
        step = divergence_step(pred, truth, threshold)
        cells[label] = f"stable for {horizon} steps" if step is None else f"diverged at step {step}"
        log.info(f"{name}: {label}: {cells[label]}")
    return cells


@command("stability")
def main(cfg: DictConfig) -> None:
    horizon = stress_horizon(cfg)  # its values checked before any run is read
    cases = stress_cases(cfg)
    runs = table_runs(cfg.paths.results_dir, cfg.data.name, cfg.scale.name)
    models = {
        run["row"]: load_trained(run["dir"] / "checkpoints" / run["best_checkpoint"])
        for run in runs
    }
    table = pd.DataFrame({name: run_case(cfg, name, case, models, horizon) for name, case in cases.items()})
    table.index.name = "Model"
    scale = str(cfg.scale.name)
    stem = "stability" if scale == "default" else f"stability_{scale}"
    base = Path(cfg.paths.results_dir) / str(cfg.data.name) / stem
    write_text(base.with_suffix(".csv"), table.to_csv())
    changes = "; ".join(f"{n}: {OmegaConf.to_container(c)}" for n, c in cases.items())
    lines = [
        f"# Stability under stress cases: {cfg.data.name} ({scale} scale)",
        "",
        f"Rollouts of {horizon} steps ({cfg.horizon_factor} x the longest table horizon) from step 2 of every "
        f"`{cfg.split}` trajectory, regenerated with each change ({changes}). A rollout diverges at the first "
        f"step with NaN, Inf or an error above {cfg.eval.divergence_factor:g} x the largest true displacement. "
        f"{SOLVER}: the substep its stability analysis chose for the case (the data are checked finite) and the "
        "largest violation of its energy balance (kinetic + strain + dissipated - external work, relative to the "
        "largest of them) over the case's trajectories, or why it refused the case.",
        "",
        table.to_markdown(),
        "",
        *provenance_notes(f"`python -m src.stability data={cfg.data.name} scale={scale}`", pd.DataFrame(runs)),
        f"- stress cases rolled out on: {provenance.machine()}",
    ]
    write_text(base.with_suffix(".md"), "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
