"""The HDF5 trajectory format: one file per scene and split.

Layout (format version ``FORMAT_VERSION``):
- per-trajectory fields, ``(n_trajectories, ...)``, e.g. ``displacement (B, T, N, 3)``;
- static fields shared by all trajectories (topology, reference geometry);
- root attributes: ``format_version``, ``scene``, ``name``, ``split``, ``config``
  (the generating config as JSON), ``config_hash``, ``content_hash`` (sha256 over
  every field), ``n_trajectories``, ``steps``, ``dt`` and scene-specific values.

Files are written under a temporary name and renamed when complete, so a file with
the final name is never a half-written one. Reading checks everything it relies on
and fails with one line naming the file and the field.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import h5py
import numpy as np

from src.common.atomic import atomic_path
from src.common.errors import DataError
from src.common.progress import progress

FORMAT_VERSION = 1

# Field schema: name -> (dims, dtype[, rule]); a dim is an int or a symbol bound by the
# data; the rule "index:<dim>" says values index that dim, "flag" that they are 0 or 1.
Schema = dict[str, tuple]


@dataclass
class SplitPlan:
    """Everything needed to write one split; ``chunks`` yields (first index, arrays)."""

    n_trajectories: int
    steps: int
    static: dict[str, np.ndarray]
    attrs: dict[str, Any]
    chunks: Iterable[tuple[int, dict[str, np.ndarray]]]

    def solve_seconds(self) -> float:
        """Wall time of producing every chunk without writing it: the solver's integration,
        the setup done when the plan was made left out. Consumes the chunks."""
        begin = time.perf_counter()
        for _ in self.chunks:
            pass
        return time.perf_counter() - begin


@dataclass
class TrajectorySet:
    path: Path
    attrs: dict[str, Any]
    arrays: dict[str, np.ndarray] = field(repr=False)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]

    @property
    def n_trajectories(self) -> int:
        return int(self.attrs["n_trajectories"])


def write_split(path: Path, plan: SplitPlan, schema: Schema, attrs: dict[str, Any], started: float) -> None:
    """Write ``plan`` to ``path`` atomically (temporary name, fsync, rename); the
    ``generation_seconds`` attribute counts from ``started`` (a perf_counter time)."""
    hashers: dict[str, Any] = {}
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        for name, value in plan.static.items():
            arr = np.ascontiguousarray(value, dtype=schema[name][1])
            f.create_dataset(name, data=arr)
            hashers[name] = hashlib.sha256(arr.tobytes())
        per_traj = {k: v for k, v in schema.items() if k not in plan.static}
        done = 0
        with progress(None, f"{path.parent.name}/{path.stem} (trajectories)", plan.n_trajectories) as bar:
            for start, arrays in plan.chunks:
                if start != done or set(arrays) != set(per_traj):
                    raise RuntimeError(f"chunk at {start} out of order or with fields {sorted(arrays)}")
                for name, (_, dtype, *_) in per_traj.items():
                    arr = np.ascontiguousarray(arrays[name], dtype=dtype)
                    if name not in f:
                        f.create_dataset(name, shape=(plan.n_trajectories, *arr.shape[1:]), dtype=dtype)
                        hashers[name] = hashlib.sha256()
                    f[name][start : start + arr.shape[0]] = arr
                    hashers[name].update(arr.tobytes())
                count = next(iter(arrays.values())).shape[0]
                done += count
                bar.update(count)
        if done != plan.n_trajectories:
            raise RuntimeError(f"wrote {done} of {plan.n_trajectories} trajectories")
        f.attrs.update(_encode(attrs))
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["n_trajectories"] = plan.n_trajectories
        f.attrs["steps"] = plan.steps
        f.attrs["content_hash"] = _combine(hashers)
        f.attrs["generation_seconds"] = time.perf_counter() - started


def read_split(path: Path, schema: Schema, expect: dict[str, Any]) -> TrajectorySet:
    """Read and validate a split file; ``expect`` lists attributes that must match."""
    if not path.is_file():
        raise DataError(f"{path}: data file not found")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise DataError(f"{path}: not a readable HDF5 file (truncated or corrupt): {exc}") from None
    with f:
        attrs = {k: _decode(v) for k, v in f.attrs.items()}
        _check_version(path, attrs)
        for key, want in expect.items():
            if attrs.get(key) != want:
                raise DataError(
                    f"{path}: attribute {key}={attrs.get(key)!r} does not match the config's {want!r}; "
                    "the file belongs to another config (delete it or regenerate with force=true)"
                )
        arrays = _read_fields(path, f, schema, attrs)
    _check_content(path, arrays, schema, attrs)
    return TrajectorySet(path, attrs, arrays)


def peek_attrs(path: Path) -> dict[str, Any]:
    """Root attributes only, without reading or validating data."""
    try:
        with h5py.File(path, "r") as f:
            return {k: _decode(v) for k, v in f.attrs.items()}
    except OSError as exc:
        raise DataError(f"{path}: not a readable HDF5 file (truncated or corrupt): {exc}") from None


def _check_version(path: Path, attrs: dict[str, Any]) -> None:
    version = attrs.get("format_version")
    if version is None:
        raise DataError(f"{path}: no format_version attribute; not a data file written by this harness")
    if version > FORMAT_VERSION:
        raise DataError(f"{path}: format version {version} is from a newer harness (this one reads {FORMAT_VERSION})")
    if version < FORMAT_VERSION:
        raise DataError(f"{path}: format version {version} is outdated ({FORMAT_VERSION}); regenerate with force=true")


def _read_fields(path: Path, f: h5py.File, schema: Schema, attrs: dict[str, Any]) -> dict[str, np.ndarray]:
    dims: dict[str, int] = {"trajectory": int(attrs.get("n_trajectories", -1)), "time": int(attrs.get("steps", -1))}
    arrays = {}
    for name, (shape, dtype, *_) in schema.items():
        if name not in f:
            raise DataError(f"{path}: missing field '{name}'")
        ds = f[name]
        if ds.dtype != np.dtype(dtype):
            raise DataError(f"{path}: field '{name}' has dtype {ds.dtype}, expected {dtype}")
        want = tuple(dims.setdefault(d, n) if isinstance(d, str) else d for d, n in zip(shape, ds.shape))
        if len(ds.shape) != len(shape) or ds.shape != want:
            expected = tuple(dims.get(d, d) for d in shape)
            raise DataError(f"{path}: field '{name}' has shape {ds.shape}, expected {expected} {shape}")
        try:
            arrays[name] = ds[()]
        except OSError as exc:
            raise DataError(f"{path}: field '{name}' cannot be read (truncated or corrupt): {exc}") from None
    for name, (_, _, *rule) in schema.items():
        _check_rule(path, name, arrays[name], rule[0] if rule else None, dims)
    return arrays


def _check_rule(path: Path, name: str, values: np.ndarray, rule: str | None, dims: dict[str, int]) -> None:
    """Topology consistency: indices within their dimension, flags 0 or 1."""
    if rule is None or values.size == 0:
        return
    if rule == "flag":
        if not np.isin(values, (0, 1)).all():
            found = sorted(set(np.unique(values).tolist()))[:5]
            raise DataError(f"{path}: field '{name}' must hold only 0 and 1, found {found}")
        return
    target = rule.split(":", 1)[1]
    if values.min() < 0 or values.max() >= dims[target]:
        raise DataError(
            f"{path}: field '{name}' indexes {target} {values.min()}..{values.max()}, "
            f"but there are {dims[target]} ({target} 0..{dims[target] - 1}); the topology is inconsistent"
        )


def _check_content(path: Path, arrays: dict[str, np.ndarray], schema: Schema, attrs: dict[str, Any]) -> None:
    for name, arr in arrays.items():
        if arr.dtype.kind == "f" and not np.isfinite(arr).all():
            where = np.argwhere(~np.isfinite(arr))[0].tolist()
            raise DataError(f"{path}: field '{name}' holds NaN or Inf (first at index {where})")
    hashers = {n: hashlib.sha256(np.ascontiguousarray(a).tobytes()) for n, a in arrays.items()}
    if _combine(hashers) != attrs.get("content_hash"):
        raise DataError(f"{path}: content hash does not match; the file was modified or damaged")


def _combine(hashers: dict[str, Any]) -> str:
    total = hashlib.sha256()
    for name in sorted(hashers):
        total.update(f"{name}:{hashers[name].hexdigest()};".encode())
    return total.hexdigest()


def _encode(attrs: dict[str, Any]) -> dict[str, Any]:
    return {k: json.dumps(v, sort_keys=True) if isinstance(v, (dict, list)) else v for k, v in attrs.items()}


def _decode(value: Any) -> Any:
    if isinstance(value, bytes):
        value = value.decode()
    if isinstance(value, str) and value[:1] in "{[":
        try:
            return json.loads(value)
        except json.JSONDecodeError:
            return value
    if isinstance(value, np.generic):
        return value.item()
    return value
