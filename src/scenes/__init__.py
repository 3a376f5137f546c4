"""Scene registry: what ``data.scene`` names and the module that generates it.

A scene module provides ``VERSION`` (bumped when its output changes), ``SCHEMA``
(the fields of its HDF5 files), ``Data`` (its ``data`` config as a pydantic model,
checked before anything is built: src/scenes/schema.py), ``plan_split(data_cfg, split)
-> SplitPlan`` and
``solve_seconds(data_cfg, split, steps) -> float`` (the reference solver's time for
the same trajectories, for the run-time columns of the reports). A scene with a solver
also provides ``FORCING`` (the recorded field that drives its trajectories),
``respond(data_cfg, forcing) -> displacement``, which replays given forcing on the
discretisation ``data_cfg`` describes (``python -m src.cost``), and
``energy_error(data_cfg, forcing)``, the replay's energy-balance violation or None
(``python -m src.stability``). Mesh scenes add ``static_fields(model)`` and
``substep_cost(data_cfg, batch, timed)`` for ``python -m src.bench scaling``.

Every scene writes, besides its own fields, ``reference_position (N, D)``,
``boundary (N, D)`` (1 where a degree of freedom is prescribed), ``displacement
(B, T, N, D)`` float64 from ``reference_position``, and ``velocity``,
``acceleration`` ``(B, T, N, D)``, so that one training pipeline serves all of them.
Modules are imported on first use, so a scene's dependencies load only when needed.
"""
from __future__ import annotations

import copy
import importlib
from types import ModuleType

from omegaconf import DictConfig, OmegaConf, open_dict

from src.common.schema import one_of

SCENES: dict[str, str] = {
    "beam": "src.scenes.beam",
    "plate": "src.scenes.plate",
    "cloth": "src.scenes.cloth",
    "flag_simple": "src.scenes.flag_simple",
}


def scene_module(name: str) -> ModuleType:
    return importlib.import_module(SCENES[one_of(name, SCENES, "data.scene")])


def resized(data: DictConfig, factor: float) -> DictConfig:
    """``data`` with every key of ``data.resolution`` (the mesh divisions) scaled by
    ``factor``, rounded, at least 1."""
    out = copy.deepcopy(data)
    with open_dict(out):
        for key in data.get("resolution") or []:
            value = OmegaConf.select(out, key)
            sizes = list(value) if OmegaConf.is_list(value) else [value]
            scaled = [max(1, round(int(v) * factor)) for v in sizes]
            OmegaConf.update(out, key, scaled if OmegaConf.is_list(value) else scaled[0])
    return out
