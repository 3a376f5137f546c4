"""Scene registry: what ``data.scene`` names and the module that generates it.

A scene module provides ``VERSION`` (bumped when its output changes), ``SCHEMA``
(the fields of its HDF5 files) and ``plan_split(data_cfg, split) -> SplitPlan``.
"""

from __future__ import annotations

from types import ModuleType

from src.checks import one_of
from src.scenes import beam

SCENES: dict[str, ModuleType] = {"beam": beam}


def scene_module(name: str) -> ModuleType:
    return SCENES[one_of(name, SCENES, "data.scene")]
