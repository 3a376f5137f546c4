"""The FLAGSIMPLE reader: TFRecord framing and tf.train.Example decoding without TensorFlow,
conversion into the HDF5 format, caching on the source files, and the one-line errors a bad data
set folder or config produces. The data sets are tiny ones written here in the real layout."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from omegaconf import open_dict
from tfrecord import example_pb2
from tfrecord.writer import TFRecordWriter

from src.common.errors import ConfigError, DataError
from src.common.provenance import ROOT
from src.data.store import ensure_split, load_split
from src.data.tfrecord import decode, index_records, masked_crc32c, read_payload
from tests.conftest import compose_config

NX, NY, FRAMES, DT = 4, 3, 6, 0.02
COUNTS = {"train": 3, "valid": 2, "test": 2}
HANDLE = 3


def mesh() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 4 x 3 node grid of 12 triangles; the column at x = 0 is the pinned (HANDLE) edge."""
    i, j = np.meshgrid(np.arange(NX), np.arange(NY), indexing="ij")
    mesh_pos = np.stack([i.ravel() * 0.25, j.ravel() * 0.5], axis=1).astype(np.float32)
    node = np.arange(NX * NY).reshape(NX, NY)
    a, b, c, d = node[:-1, :-1].ravel(), node[1:, :-1].ravel(), node[:-1, 1:].ravel(), node[1:, 1:].ravel()
    cells = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)]).astype(np.int32)
    node_type = np.where(i.ravel() == 0, HANDLE, 0).astype(np.int32)
    return mesh_pos, cells, node_type


def flag_record(split: str, index: int) -> dict[str, np.ndarray]:
    """One trajectory in the source layout: static fields with a leading 1, world_pos (T, N, 3)."""
    mesh_pos, cells, node_type = mesh()
    rng = np.random.default_rng([list(COUNTS).index(split), index])
    rest = np.stack([mesh_pos[:, 0], np.zeros(len(mesh_pos)), mesh_pos[:, 1]], axis=1)
    motion = rng.normal(0.0, 0.01, (FRAMES, len(rest), 3)).cumsum(axis=0) * (node_type != HANDLE)[None, :, None]
    return {
        "cells": cells[None],
        "mesh_pos": mesh_pos[None],
        "node_type": node_type[None, :, None],
        "world_pos": (rest[None] + motion).astype(np.float32),
    }


def flag_meta() -> dict:
    static = {"type": "static"}
    return {
        "simulator": "arcsim",
        "dt": DT,
        "collision_radius": None,
        "features": {
            "cells": {**static, "shape": [1, -1, 3], "dtype": "int32"},
            "mesh_pos": {**static, "shape": [1, -1, 2], "dtype": "float32"},
            "node_type": {**static, "shape": [1, -1, 1], "dtype": "int32"},
            "world_pos": {"type": "dynamic", "shape": [FRAMES, -1, 3], "dtype": "float32"},
        },
        "field_names": ["cells", "mesh_pos", "node_type", "world_pos"],
        "trajectory_length": FRAMES,
    }


def write_flag_set(folder: Path, edit_meta=None, edit_records=None, damage=None) -> Path:
    """meta.json and {train,valid,test}.tfrecord, each field one raw bytes entry, as MeshGraphNets writes them."""
    folder.mkdir(parents=True, exist_ok=True)
    meta = flag_meta()
    if edit_meta:
        edit_meta(meta)
    (folder / "meta.json").write_text(json.dumps(meta))
    for split, count in COUNTS.items():
        records = [flag_record(split, i) for i in range(count)]
        if edit_records:
            edit_records(split, records)
        writer = TFRecordWriter(str(folder / f"{split}.tfrecord"))  # the tfrecord package's writer
        for r in records:
            writer.write({k: (v.tobytes(), "byte") for k, v in r.items()})
        writer.close()
    if damage:
        damage(folder)
    return folder.resolve()


@pytest.fixture
def flag_cfg(tmp_path):
    """``make(source, *overrides) -> cfg`` at tiny scale, with data under ``tmp_path/data``."""

    def make(source: Path, *overrides: str):
        cfg = compose_config("generate", ["data=flag_simple", "scale=tiny", f"data.source_dir={source}", *overrides])
        with open_dict(cfg):
            cfg.paths.data_dir = str(tmp_path / "data")
        return cfg

    return make


def files_in(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob("*") if p.is_file()) if folder.exists() else []


# --- the format ---


def test_the_masked_crc_is_tensorboards():
    from tensorboard.compat.tensorflow_stub.pywrap_tensorflow import masked_crc32c as reference

    rng = np.random.default_rng(0)
    for n in (0, 1, 5, 4095, 4096, 4097, 12289):
        data = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
        assert masked_crc32c(data) == reference(data), n


def test_records_of_an_independent_writer_index_and_decode(tmp_path):
    """TensorBoard's record writer frames the records; protobuf serialises the Examples,
    every kind of feature among them, and one with no kind set."""
    from tensorboard.summary.writer.record_writer import RecordWriter

    raw = np.arange(6, dtype=np.float32).tobytes()
    example = example_pb2.Example()
    example.features.feature["world_pos"].bytes_list.value.append(raw)
    example.features.feature["f"].float_list.value.extend([1.5, -2.25])
    example.features.feature["i"].int64_list.value.extend([-3, 2**40, 0])
    example.features.feature["empty"].SetInParent()
    payloads = [example.SerializeToString(), b""]
    path = tmp_path / "x.tfrecord"
    with open(path, "wb") as fh:
        writer = RecordWriter(fh)
        for payload in payloads:
            writer.write(payload)
        writer.flush()
    spans = index_records(path)
    assert [span.length for span in spans] == [len(p) for p in payloads]
    got = decode(path, 0, read_payload(path, 0, spans[0]))
    assert got["world_pos"] == ("bytes", [raw]) and got["empty"] is None
    assert got["f"].kind == "float" and got["f"].value.tolist() == [1.5, -2.25]
    assert got["i"].kind == "int64" and got["i"].value.tolist() == [-3, 2**40, 0]
    assert decode(path, 1, read_payload(path, 1, spans[1])) == {}
    with pytest.raises(DataError, match=r"x.tfrecord: record 7: not a tf.train.Example"):
        decode(path, 7, b"\xff\xff\xff")


# --- conversion ---


def test_split_converts_and_reads_back_exactly(tmp_path, flag_cfg):
    cfg = flag_cfg(write_flag_set(tmp_path / "flag"))
    data = load_split(cfg.data, "train", cfg.paths.data_dir)
    n = cfg.data.splits.train.trajectories
    source = [flag_record("train", i) for i in range(n)]
    world = np.stack([r["world_pos"] for r in source]).astype(np.float64)
    assert data.n_trajectories == n == 2 and data["displacement"].shape == (n, FRAMES, NX * NY, 3)
    np.testing.assert_array_equal(data["reference_position"], world[0, 0])
    np.testing.assert_array_equal(data["reference_position"][None, None] + data["displacement"], world)
    np.testing.assert_array_equal(data["cells"], source[0]["cells"][0])
    np.testing.assert_array_equal(data["mesh_pos"], source[0]["mesh_pos"][0])
    np.testing.assert_array_equal(data["node_type"], source[0]["node_type"][0, :, 0])
    handle = data["node_type"] == HANDLE
    assert handle.sum() == NY and (data["boundary"] == handle[:, None]).all()
    assert data["mass"].sum(axis=0) == pytest.approx([0.75 * 1.0] * 3)  # the mesh's area, unit density
    velocity = np.diff(world, axis=1) / DT
    np.testing.assert_allclose(data["velocity"][:, 1:], velocity, rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(data["velocity"][:, 0], data["velocity"][:, 1])
    second = (world[:, 2:] - 2 * world[:, 1:-1] + world[:, :-2]) / DT**2
    np.testing.assert_allclose(data["acceleration"][:, 1:-1], second, rtol=1e-5, atol=1e-4)
    np.testing.assert_array_equal(data["acceleration"][:, [0, -1]], data["acceleration"][:, [1, -2]])
    a = data.attrs
    assert a["dt"] == DT and a["dofs"] == ["x", "y", "z"] and a["node_types"] == {"normal": 9, "handle": 3}
    assert a["meta"] == flag_meta() and a["source_file"] == "train.tfrecord"
    assert a["source_dir"] == str(tmp_path.resolve() / "flag") and "unit areal density" in a["mass_rule"]


@pytest.mark.parametrize("field, value, message", [
    ("cells", 12, "field 'cells' indexes node 0..12, but there are 12"),
    ("boundary", 2, "field 'boundary' must hold only 0 and 1"),
])
def test_a_converted_file_with_broken_topology_is_refused(tmp_path, flag_cfg, field, value, message):
    """The converted file is read with the mesh scenes' rules, as the generated cloth's."""
    cfg = flag_cfg(write_flag_set(tmp_path / "flag"))
    path = ensure_split(cfg.data, "train", cfg.paths.data_dir).path
    with h5py.File(path, "r+") as f:
        f[field][0, 0] = value
    with pytest.raises(DataError, match=re.escape(message)):
        load_split(cfg.data, "train", cfg.paths.data_dir)


def test_trajectories_null_takes_every_record_and_steps_cut_the_frames(tmp_path, flag_cfg):
    cfg = flag_cfg(write_flag_set(tmp_path / "flag"), "data.splits.train.trajectories=null", "data.steps=4")
    data = load_split(cfg.data, "train", cfg.paths.data_dir)
    assert data["displacement"].shape == (COUNTS["train"], 4, NX * NY, 3) and data.attrs["steps"] == 4
    last = flag_record("train", 2)["world_pos"][:4].astype(np.float64)
    np.testing.assert_array_equal(data["reference_position"] + data["displacement"][2], last)


def test_unchanged_source_is_cached_and_a_touched_file_is_converted_again(tmp_path, flag_cfg):
    source = write_flag_set(tmp_path / "flag")
    first = ensure_split(flag_cfg(source).data, "train", flag_cfg(source).paths.data_dir)
    made = first.path.stat().st_mtime_ns
    again = ensure_split(flag_cfg(source).data, "train", flag_cfg(source).paths.data_dir)
    assert first.generated and not again.generated and again.path == first.path
    assert first.path.stat().st_mtime_ns == made
    stat = (source / "train.tfrecord").stat()
    os.utime(source / "train.tfrecord", ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))
    touched = ensure_split(flag_cfg(source).data, "train", flag_cfg(source).paths.data_dir)
    assert touched.generated and touched.path != first.path
    assert first.path.stat().st_mtime_ns == made  # the earlier conversion is left as it was


# --- bad inputs: each a one-line DataError naming the file and the field or record ---


def flip(split: str, record: int, part: str):
    """Damage one bit of a record's length field or of its payload (in world_pos, its last field)."""

    def damage(folder: Path) -> None:
        path = folder / f"{split}.tfrecord"
        span = index_records(path)[record]
        at = span.start + 3 if part == "length" else span.start + 12 + span.length - 10
        data = bytearray(path.read_bytes())
        data[at] ^= 0x01
        path.write_bytes(bytes(data))

    return damage


def record(index: int, edit):
    """Write the set with ``edit`` applied to one train record (a dict of source arrays)."""
    return {"edit_records": lambda split, records: split == "train" and edit(records[index])}


def meta(edit):
    return {"edit_meta": edit}


def damaged(fn):
    return {"damage": fn}


def truncate(folder: Path) -> None:
    path = folder / "train.tfrecord"
    path.write_bytes(path.read_bytes()[:-7])


BAD_SOURCES = {  # case: (how the set is written, the file named, what the message says)
    "missing meta.json": (damaged(lambda f: (f / "meta.json").unlink()), "meta.json", "file not found"),
    "missing split file": (damaged(lambda f: (f / "train.tfrecord").unlink()), "train.tfrecord", "split file not"),
    "missing field": (record(1, lambda r: r.pop("node_type")), "train.tfrecord", "'node_type' missing"),
    "truncated record": (damaged(truncate), "train.tfrecord", "record 2 at byte"),
    "payload crc": (damaged(flip("train", 2, "payload")), "train.tfrecord", "record 2 at byte"),
    "length crc": (damaged(flip("train", 1, "length")), "train.tfrecord", "record 1 at byte"),
    "shape": (
        record(1, lambda r: r.update(cells=r["cells"][:, :-1, :2])),
        "train.tfrecord",
        "record 1: field 'cells' holds 22 values, which do not fit shape [1, -1, 3]",
    ),
    "node count": (
        record(0, lambda r: r.update(world_pos=r["world_pos"][:, :-2])),
        "train.tfrecord",
        "field 'world_pos' has 10 nodes, field 'mesh_pos' 12",
    ),
    "unknown dtype": (
        meta(lambda m: m["features"]["mesh_pos"].update(dtype="float128x")),
        "meta.json",
        "field 'mesh_pos' has dtype 'float128x'",
    ),
    "integer positions": (
        meta(lambda m: m["features"]["world_pos"].update(dtype="int32")),
        "meta.json",
        "field 'world_pos' has dtype 'int32', expected a floating-point",
    ),
    "varlen": (
        meta(lambda m: m["features"]["world_pos"].update(type="dynamic_varlen")),
        "meta.json",
        "field 'world_pos' is dynamic_varlen",
    ),
    "field not in meta": (meta(lambda m: m["features"].pop("cells")), "meta.json", "field 'cells' missing"),
    "other mesh": (
        record(1, lambda r: r.update(cells=r["cells"][:, ::-1].copy())),
        "train.tfrecord",
        "record 1: field 'cells' differs from record 0",
    ),
    "node out of range": (
        record(0, lambda r: r["cells"].__setitem__((0, 0, 0), 99)),
        "train.tfrecord",
        "field 'cells' refers to node 99",
    ),
    "not json": (damaged(lambda f: (f / "meta.json").write_text("{oops")), "meta.json", "not a readable JSON"),
}


@pytest.mark.parametrize("case", sorted(BAD_SOURCES))
def test_bad_source_is_refused_with_a_one_line_error_and_writes_nothing(tmp_path, flag_cfg, case):
    how, name, message = BAD_SOURCES[case]
    source = write_flag_set(tmp_path / "flag", **how)
    cfg = flag_cfg(source, "data.splits.train.trajectories=null")
    with pytest.raises(DataError) as info:
        load_split(cfg.data, "train", cfg.paths.data_dir)
    text = str(info.value)
    assert message in text and str(source / name) in text and "\n" not in text, text
    assert files_in(Path(cfg.paths.data_dir)) == []  # no file, not even a temporary


def test_failed_conversion_keeps_the_earlier_file(tmp_path, flag_cfg):
    source = write_flag_set(tmp_path / "flag")
    cfg = flag_cfg(source)
    status = ensure_split(cfg.data, "train", cfg.paths.data_dir)
    before = status.path.read_bytes()
    flip("train", 1, "payload")(source)  # the second of the two records converted at tiny scale
    with pytest.raises(DataError, match="record 1 at byte .*: payload CRC mismatch"):
        ensure_split(flag_cfg(source).data, "train", cfg.paths.data_dir, force=True)
    assert status.path.read_bytes() == before
    assert files_in(status.path.parent) == [status.path.name]


@pytest.mark.parametrize(
    "override, message",
    [
        ("data.source_dir=null", "data=flag_simple needs data.source_dir=<folder with meta.json and the .tfrecord"),
        ("data.source_dir=/no/such/folder", "data.source_dir='/no/such/folder' is not a folder; data=flag_simple"),
        ("data.splits.train.trajectories=9", "data.splits.train.trajectories=9, but"),
        ("data.splits.train.trajectories=0", "data.splits.train.trajectories=0: input should be greater than 0"),
        ("data.steps=2", "data.steps=2: input should be greater than or equal to 3"),
        ("data.steps=7", "data.steps=7 exceeds trajectory_length=6"),
    ],
)
def test_bad_config_is_refused_naming_the_key(tmp_path, flag_cfg, override, message):
    cfg = flag_cfg(write_flag_set(tmp_path / "flag"), override)
    with pytest.raises(ConfigError) as info:
        ensure_split(cfg.data, "train", cfg.paths.data_dir)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_generate_command_converts_a_folder_and_names_a_missing_one(tmp_path):
    source = write_flag_set(tmp_path / "flag")
    base = [sys.executable, "-m", "src.generate", "data=flag_simple", "scale=tiny", f"paths.data_dir={tmp_path / 'd'}"]
    done = subprocess.run([*base, f"data.source_dir={source}"], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.strip().splitlines()
    assert lines[0] == "flag_simple (tiny scale)" and len(lines) == 4 and "generated" in lines[1]
    missing = subprocess.run(base, cwd=ROOT, capture_output=True, text=True)
    assert missing.returncode == 2
    needs = "error: data=flag_simple needs data.source_dir=<folder with meta.json and the .tfrecord files>"
    assert missing.stderr.strip() == needs


def test_horizons_longer_than_the_files_are_refused_before_training(tmp_path):
    """With data.steps null the trajectories' length is the files': the evaluation's horizons
    are checked against it once the data are read, before the first training step."""
    from src.run import train_and_evaluate

    out, source = tmp_path / "run", write_flag_set(tmp_path / "flag")
    cfg = compose_config("run", ["data=flag_simple", "scale=tiny", f"data.source_dir={source}",
                                 f"paths.data_dir={tmp_path / 'data'}", f"paths.output_dir={out}", "model.window=2",
                                 "train.val_horizon=2", "eval.starts=[2]", f"eval.horizons=[{FRAMES - 2}]"])
    with pytest.raises(ConfigError) as info:
        train_and_evaluate(cfg)
    expected = f"eval.horizons up to {FRAMES - 2} from eval.starts up to 2 need test trajectories of {FRAMES + 1} steps"
    assert str(info.value) == f"{expected}; they have {FRAMES} (data.steps)"
    assert not (out / "checkpoints").exists() and not (out / "metrics.json").exists()
