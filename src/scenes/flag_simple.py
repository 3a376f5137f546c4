"""The real MeshGraphNets FLAGSIMPLE data set (paper Sec. 4.4, Table 6), for users who have it.

A data set folder holds ``meta.json`` and one TFRecord file per split, one ``tf.train.Example``
per trajectory; each field is one bytes entry with the raw C-order array, decoded with the dtype
and reshaped to the shape that ``meta.json`` gives it (-1 resolved; ``static`` fields are stored
once, leading dimension 1). Each split is converted once into this harness's HDF5 format with
the fields our generated ``cloth`` scene writes, so both feed one training pipeline.

What the files do not say is fixed here, and recorded in the split file's attributes:
- ``reference_position``: the world positions of the first frame of the split's first record;
  ``displacement`` = world_pos - reference_position (float64, so both add back to world_pos).
- ``boundary``: 1 on every node whose type is not NORMAL (HANDLE, the pinned edge, in FLAGSIMPLE):
  MeshGraphNets' cloth model integrates NORMAL nodes only and prescribes all others.
- ``mass``: unknown in the data; lumped from mesh-space triangle areas, one third of each
  triangle's area per vertex, unit areal density.
- ``velocity`` / ``acceleration``: finite differences of world_pos (see ``kinematics``).
The data carry no wind (constant per trajectory in ArcSim, not an input), so there is no wind field.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Iterator

import numpy as np
from pydantic import PositiveInt

from src.common.errors import ConfigError, DataError
from src.common.schema import Group, check
from src.data.h5 import Schema, SplitPlan
from src.data.tfrecord import Feature, decode, index_records, read_payload
from src.scenes.mesh_fields import MESH_SCHEMA
from src.scenes.schema import Steps

# Bump when the conversion's output for unchanged source files changes: cached data is keyed on it.
VERSION = 1

DOFS = ("x", "y", "z")
NODE_TYPES = ("normal", "obstacle", "airfoil", "handle", "inflow", "outflow", "wall_boundary")
NORMAL = 0

SCHEMA: Schema = MESH_SCHEMA  # the fields our generated cloth writes, without its wind

# FLAGSIMPLE's fields: meta.json type, the dims after the node (or cell) count, integer or float.
FIELDS = {
    "cells": ("static", (3,), "i"),
    "mesh_pos": ("static", (2,), "f"),
    "node_type": ("static", (1,), "i"),
    "world_pos": ("dynamic", (3,), "f"),
}
DTYPES = ("float16", "float32", "float64", "int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64")
NEEDS_SOURCE = "data=flag_simple needs data.source_dir=<folder with meta.json and the .tfrecord files>"


class FileSplit(Group):
    file: str
    trajectories: PositiveInt | None  # null: every record in the file


class Data(Group):
    source_dir: str | None  # refused with its own message when missing (``source_dir``)
    steps: Steps | None  # null: meta.json's trajectory_length
    splits: dict[str, FileSplit]


def source_dir(data: Any) -> Path:
    value = data.get("source_dir")
    if value is None or str(value) == "":
        raise ConfigError(NEEDS_SOURCE)
    folder = Path(str(value)).expanduser().resolve()
    if not folder.is_dir():
        raise ConfigError(f"data.source_dir={str(value)!r} is not a folder; {NEEDS_SOURCE}")
    return folder


def split_file(data: Any, split: str) -> Path:
    if split not in data.splits:
        raise ConfigError(f"split {split!r} is not in data.splits ({', '.join(data.splits)})")
    path = source_dir(data) / str(data.splits[split].file)
    if not path.is_file():
        raise DataError(f"{path}: split file not found (data.splits.{split}.file)")
    return path


def source_stamp(data: Any, split: str) -> dict[str, Any]:
    """What identifies a split's source files, for the cache key: the folder and each file's size
    and modification time, so that a replaced or touched file is converted again."""
    meta, records = source_dir(data) / "meta.json", split_file(data, split)
    if not meta.is_file():
        raise DataError(f"{meta}: file not found (data.source_dir must hold the data set's meta.json)")
    return {
        "dir": str(meta.parent),
        **{p.name: [p.stat().st_size, p.stat().st_mtime_ns] for p in (meta, records)},
    }


def read_meta(folder: Path) -> dict[str, Any]:
    """meta.json, checked for everything the conversion relies on."""
    path = folder / "meta.json"
    try:
        meta = json.loads(path.read_text())
    except FileNotFoundError:
        raise DataError(f"{path}: file not found (data.source_dir must hold the data set's meta.json)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DataError(f"{path}: not a readable JSON file ({exc})") from None
    if not isinstance(meta, dict) or not isinstance(meta.get("features"), dict):
        raise DataError(f"{path}: field 'features' missing or not an object")
    for key in ("dt", "trajectory_length"):
        value = meta.get(key)
        if not isinstance(value, (int, float)) or isinstance(value, bool) or value <= 0:
            raise DataError(f"{path}: field '{key}'={value!r} must be a positive number")
    if not float(meta["trajectory_length"]).is_integer():
        raise DataError(f"{path}: field 'trajectory_length'={meta['trajectory_length']!r} must be an integer")
    for name, (kind, tail, dkind) in FIELDS.items():
        spec = meta["features"].get(name)
        where = f"{path}: field '{name}'"
        if not isinstance(spec, dict):
            raise DataError(f"{where} missing from 'features' (FLAGSIMPLE needs {', '.join(FIELDS)})")
        if spec.get("type") == "dynamic_varlen":
            raise DataError(f"{where} is dynamic_varlen (a remeshed data set); this format needs one mesh per split")
        if spec.get("type") != kind:
            raise DataError(f"{where} has type {spec.get('type')!r}, expected {kind!r}")
        dtype = spec.get("dtype")
        if dtype not in DTYPES or np.dtype(dtype).kind not in ("iu" if dkind == "i" else "f"):
            expected = "an integer" if dkind == "i" else "a floating-point"
            raise DataError(f"{where} has dtype {dtype!r}, expected {expected} numpy type name")
        shape = spec.get("shape")
        ok = isinstance(shape, list) and all(isinstance(d, int) and (d > 0 or d == -1) for d in shape)
        if not ok or len(shape) != 2 + len(tail) or shape[1] != -1 or tuple(shape[2:]) != tail or shape[0] == -1:
            want = ", ".join(["1" if kind == "static" else "T", "-1", *map(str, tail)])
            raise DataError(f"{where} has shape {shape!r}, expected [{want}] (-1: the node or cell count)")
        if kind == "static" and shape[0] != 1:
            raise DataError(f"{where} is static but has shape {shape}; a static field's first dimension is 1")
    return meta


def decode_field(path: Path, index: int, feature: Feature | None, name: str, spec: dict[str, Any]) -> np.ndarray:
    """One field of one record as an array of meta.json's shape, -1 resolved."""
    where = f"{path}: record {index}: field '{name}'"
    dtype = np.dtype(spec["dtype"]).newbyteorder("<")  # TensorFlow's decode_raw reads little-endian
    if feature is None:
        raise DataError(f"{where} missing (meta.json lists it)")
    if feature.kind == "bytes":
        if len(feature.value) != 1:
            raise DataError(f"{where} holds {len(feature.value)} byte strings, expected one raw array")
        raw = feature.value[0]
        if len(raw) % dtype.itemsize:
            raise DataError(f"{where} holds {len(raw)} bytes, not a whole number of {dtype.name} values")
        values = np.frombuffer(raw, dtype=dtype)
    else:  # a numeric list, as a hand-made file might hold it
        values = np.asarray(feature.value).astype(dtype)
    shape = list(spec["shape"])
    known = math.prod(d for d in shape if d != -1)
    if values.size % known or values.size == 0:
        raise DataError(f"{where} holds {values.size} values, which do not fit shape {shape} from meta.json")
    shape[shape.index(-1)] = values.size // known
    return values.reshape(shape)


def kinematics(world_pos: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration (T, N, 3) of recorded positions (T >= 3):

    velocity[t] = (x[t] - x[t-1]) / dt, the backward difference, with velocity[0] = velocity[1];
    acceleration[t] = (x[t+1] - 2 x[t] + x[t-1]) / dt^2 = (velocity[t+1] - velocity[t]) / dt, the
    second difference that src/kinematics.py makes a model's target at step t (and that the beam
    files record), with acceleration[0] = acceleration[1] and acceleration[-1] = acceleration[-2].
    The data hold no state before the first frame or after the last, hence the copied ends."""
    v = np.diff(world_pos, axis=0) / dt
    a = np.diff(v, axis=0) / dt
    velocity = np.concatenate([v[:1], v])
    acceleration = np.concatenate([a[:1], a, a[-1:]])
    return velocity, acceleration


def lumped_mass(mesh_pos: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """(N, 3): a third of each triangle's mesh-space area on each of its vertices."""
    p = mesh_pos[cells]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    mass = np.zeros(len(mesh_pos))
    np.add.at(mass, cells, np.repeat(area[:, None] / 3.0, 3, axis=1))
    return np.repeat(mass[:, None], 3, axis=1)


def read_record(path: Path, index: int, payload: bytes, meta: dict[str, Any], steps: int) -> dict[str, np.ndarray]:
    """A record's fields, checked against meta.json and each other: cells, mesh_pos, node_type
    in our dtypes and world_pos (steps, N, 3) float64."""
    example = decode(path, index, payload)
    raw = {name: decode_field(path, index, example.get(name), name, meta["features"][name]) for name in FIELDS}
    out = {
        "cells": raw["cells"][0].astype(np.int64),
        "mesh_pos": raw["mesh_pos"][0].astype(np.float64),
        "node_type": raw["node_type"][0, :, 0].astype(np.int64),
        "world_pos": raw["world_pos"].astype(np.float64),
    }
    nodes = len(out["mesh_pos"])
    for name in ("node_type", "world_pos"):
        count = out[name].shape[-2] if name == "world_pos" else len(out[name])
        if count != nodes:
            raise DataError(f"{path}: record {index}: field '{name}' has {count} nodes, field 'mesh_pos' {nodes}")
    cells = out["cells"]
    if cells.size and (cells.min() < 0 or cells.max() >= nodes):
        raise DataError(f"{path}: record {index}: field 'cells' refers to node {int(cells.max())} of {nodes} nodes")
    frames = len(out["world_pos"])
    if frames < steps:
        raise DataError(f"{path}: record {index}: field 'world_pos' has {frames} frames, fewer than the {steps} asked")
    out["world_pos"] = out["world_pos"][:steps]
    for name in ("mesh_pos", "world_pos"):
        if not np.isfinite(out[name]).all():
            raise DataError(f"{path}: record {index}: field '{name}' holds NaN or Inf")
    return out


def plan_split(data: Any, split: str) -> SplitPlan:
    """Convert one split lazily, a trajectory per chunk; its first record gives the mesh."""
    check(Data, data, "data")
    path = split_file(data, split)
    meta = read_meta(source_dir(data))
    spans = index_records(path)
    if not spans:
        raise DataError(f"{path}: no records")
    spec = data.splits[split]
    label = f"data.splits.{split}.trajectories"
    n_traj = len(spans) if spec.trajectories is None else int(spec.trajectories)
    if n_traj > len(spans):
        raise ConfigError(f"{label}={n_traj}, but {path} holds {len(spans)} records")
    length = int(meta["trajectory_length"])
    steps = length if data.steps is None else int(data.steps)
    if steps > length:
        raise ConfigError(f"data.steps={steps} exceeds trajectory_length={length} in {path.parent / 'meta.json'}")
    dt = float(meta["dt"])
    first = read_record(path, 0, read_payload(path, 0, spans[0]), meta, steps)
    reference = first["world_pos"][0]
    mesh = {name: first[name] for name in ("cells", "mesh_pos", "node_type")}

    def chunks() -> Iterator[tuple[int, dict[str, np.ndarray]]]:
        for i in range(n_traj):
            record = first if i == 0 else read_record(path, i, read_payload(path, i, spans[i]), meta, steps)
            for name, value in mesh.items():
                if not np.array_equal(record[name], value):
                    raise DataError(
                        f"{path}: record {i}: field '{name}' differs from record 0; "
                        "this format stores one mesh per split (a remeshed data set is not supported)"
                    )
            velocity, acceleration = kinematics(record["world_pos"], dt)
            yield (
                i,
                {
                    "displacement": (record["world_pos"] - reference)[None],
                    "velocity": velocity[None],
                    "acceleration": acceleration[None],
                },
            )

    types, counts = np.unique(mesh["node_type"], return_counts=True)
    static = {
        "reference_position": reference,
        **mesh,
        "boundary": np.repeat((mesh["node_type"] != NORMAL)[:, None], 3, axis=1).astype(np.uint8),
        "mass": lumped_mass(mesh["mesh_pos"], mesh["cells"]),
    }
    attrs = {
        "dt": dt,
        "substeps": "unknown",  # ArcSim's internal steps per recorded frame are not in the data
        "dofs": list(DOFS),
        "source_dir": str(path.parent),
        "source_file": path.name,
        "meta": meta,
        "node_types": {(NODE_TYPES[t] if t < len(NODE_TYPES) else str(t)): int(c) for t, c in zip(types, counts)},
        "boundary_rule": "1 on every node whose node_type is not NORMAL (0); MeshGraphNets integrates NORMAL only",
        "reference_rule": "world_pos of the first frame of the split's first record",
        "mass_rule": "not in the data: a third of each triangle's mesh-space area per vertex, unit areal density",
        "kinematics_rule": "velocity[t]=(x[t]-x[t-1])/dt, velocity[0]=velocity[1]; "
        "acceleration[t]=(x[t+1]-2x[t]+x[t-1])/dt^2, ends copied from their neighbours",
    }
    return SplitPlan(n_traj, steps, static, attrs, chunks())


def solve_seconds(data: Any, split: str, steps: int) -> float:
    """NaN: the ground truth is ArcSim's, recorded elsewhere; the data set does not say what it cost,
    and there is no solver here to time."""
    return float("nan")
