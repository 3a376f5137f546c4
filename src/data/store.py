"""Data sets on disk, cached by the hash of everything that determines their content.

A split lives at ``<data_dir>/<scene name>/<split>-<hash>.h5``. The hash covers the
resolved scene config (physics, loads, sizes and this split's seed), the file format
version and the scene generator's version, so an unchanged config never regenerates
and a changed one, or changed solver code, never reuses stale data.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from src.common import provenance
from src.common.errors import ConfigError
from src.data.h5 import FORMAT_VERSION, TrajectorySet, read_split, write_split
from src.harness.config import without_keys
from src.scenes import scene_module

# Keys that change how fast data are made, or say how the harness uses them, not what they hold.
_NOT_HASHED = ("solver.batch", "solver.keep_freed_memory", "report", "edge_forces", "resolution")


@dataclass
class SplitStatus:
    split: str
    path: Path
    generated: bool


def split_spec(data: DictConfig, split: str) -> dict[str, Any]:
    if split not in data.splits:
        raise ConfigError(f"split {split!r} is not in data.splits ({', '.join(data.splits)})")
    spec = OmegaConf.to_container(data, resolve=True, throw_on_missing=True)
    spec["splits"] = {split: spec["splits"][split]}
    without_keys(spec, _NOT_HASHED)
    scene = scene_module(data.scene)
    spec["versions"] = {"format": FORMAT_VERSION, "scene": scene.VERSION}
    if hasattr(scene, "source_stamp"):  # converted from files: a replaced or touched file is converted again
        spec["source"] = scene.source_stamp(data, split)
    return spec


def spec_hash(spec: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()[:16]


def split_path(data: DictConfig, split: str, data_dir: str | Path) -> Path:
    return Path(data_dir) / str(data.name) / f"{split}-{spec_hash(split_spec(data, split))}.h5"


def ensure_split(data: DictConfig, split: str, data_dir: str | Path, force: bool = False) -> SplitStatus:
    """Generate a split unless a file for exactly this config exists already."""
    path = split_path(data, split, data_dir)
    if path.exists() and not force:
        return SplitStatus(split, path, generated=False)
    started = time.perf_counter()
    scene = scene_module(data.scene)
    plan = scene.plan_split(data, split)
    write_split(path, plan, scene.SCHEMA, split_attrs(data, split, plan.attrs), started)
    return SplitStatus(split, path, generated=True)


def split_attrs(data: DictConfig, split: str, scene_attrs: dict[str, Any]) -> dict[str, Any]:
    """A split file's attributes: the scene's own, and what ties the file to its config."""
    spec = split_spec(data, split)
    return {
        **scene_attrs,
        "scene": str(data.scene),
        "name": str(data.name),
        "split": split,
        "config": spec,
        "config_hash": spec_hash(spec),
        "git_commit": provenance.git_commit(),
        "created": provenance.now(),
    }


def load_split(data: DictConfig, split: str, data_dir: str | Path) -> TrajectorySet:
    """The validated contents of a split, generating it first if needed."""
    status = ensure_split(data, split, data_dir)
    expect = {"scene": str(data.scene), "split": split, "config_hash": spec_hash(split_spec(data, split))}
    return read_split(status.path, scene_module(data.scene).SCHEMA, expect)
