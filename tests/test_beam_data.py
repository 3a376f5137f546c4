"""Beam data sets on disk: content, caching by config hash, reproducibility, and the
errors a bad file or config produces."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from src.common.errors import ConfigError, DataError
from src.common.provenance import ROOT
from src.data.h5 import FORMAT_VERSION
from src.data.store import ensure_split, load_split, split_path
from src.scenes import beam as beam_scene


def make(cfg, split="train"):
    return ensure_split(cfg.data, split, cfg.paths.data_dir)


def test_split_holds_every_field_with_its_shape(tiny_beam):
    cfg = tiny_beam()
    data = load_split(cfg.data, "train", cfg.paths.data_dir)
    n, t = cfg.data.splits.train.trajectories, cfg.data.steps
    assert data["displacement"].shape == (n, t, 11, 3)
    assert data["internal_force"].shape == (n, t, 10, 6)
    assert data["boundary"].tolist()[0] == [1, 1, 0] and data["boundary"].tolist()[-1] == [0, 1, 0]
    assert data.attrs["dt"] == 0.001 and data.attrs["gravity"] == 9.806
    assert data.attrs["format_version"] == FORMAT_VERSION
    # One node, one direction loaded per trajectory, never a fixed one.
    force = data["external_force"]
    for i in range(n):
        loaded = np.argwhere(np.abs(force[i]).sum(axis=0) > 0)
        assert loaded.tolist() == [[data["load_node"][i], data["load_dof"][i]]]
        assert not data["boundary"][data["load_node"][i], data["load_dof"][i]]


def test_trajectories_start_from_gravity_equilibrium_with_real_prestress(tiny_beam):
    cfg = tiny_beam()
    data = load_split(cfg.data, "train", cfg.paths.data_dir)
    ends = data["internal_force"][:, 0].reshape(-1, 10, 2, 3).astype(float)
    nodal = np.zeros((ends.shape[0], 11, 3))
    np.add.at(nodal, (slice(None), data["elements"][:, 0]), ends[:, :, 0])
    np.add.at(nodal, (slice(None), data["elements"][:, 1]), ends[:, :, 1])
    weight = data["mass"][:, 0] * cfg.data.gravity
    free = data["boundary"] == 0
    # Element forces carry each free node's weight at t0 (float32 storage).
    balance = nodal[..., 1] - weight[None]
    assert np.abs(balance[:, free[:, 1]]).max() < 1e-5 * weight.max()
    assert np.abs(nodal[:, :, 2][:, free[:, 2]]).max() < 1e-4 * weight.max()
    assert np.abs(ends).max() > 10 * weight.max()  # the moments are a real pre-stress
    np.testing.assert_allclose(data["velocity"][:, 0], 0.0, atol=1e-12)


def test_recorded_acceleration_is_the_second_difference_without_substeps(tiny_beam):
    cfg = tiny_beam()
    data = load_split(cfg.data, "train", cfg.paths.data_dir)
    assert data.attrs["substeps"] == 1
    d = data["displacement"]
    second = (d[:, 2:] - 2 * d[:, 1:-1] + d[:, :-2]) / data.attrs["dt"] ** 2
    acc = data["acceleration"][:, 1:-1]
    np.testing.assert_allclose(second, acc, rtol=1e-4, atol=1e-4 * np.abs(acc).max())


def test_unchanged_config_is_cached_and_changed_config_regenerates(tiny_beam):
    cfg = tiny_beam()
    first = make(cfg)
    stamp = first.path.stat().st_mtime_ns
    again = make(tiny_beam())
    assert first.generated and not again.generated and again.path == first.path
    assert first.path.stat().st_mtime_ns == stamp
    stiffer = make(tiny_beam("data.material.youngs_modulus=3e9"))
    assert stiffer.generated and stiffer.path != first.path
    # Another test size leaves the train split's hash, and file, alone.
    assert split_path(tiny_beam("data.splits.test.trajectories=3").data, "train", cfg.paths.data_dir) == first.path
    assert split_path(tiny_beam("data.splits.test.trajectories=3").data, "test", cfg.paths.data_dir) != split_path(
        cfg.data, "test", cfg.paths.data_dir
    )


def test_data_are_reproducible_and_independent_of_batching(tiny_beam, tmp_path):
    cfg = tiny_beam()
    one = load_split(cfg.data, "train", cfg.paths.data_dir)
    other = tiny_beam("data.solver.batch=1")
    other.paths.data_dir = str(tmp_path / "other")
    two = load_split(other.data, "train", other.paths.data_dir)
    assert one.attrs["content_hash"] == two.attrs["content_hash"]
    test = load_split(cfg.data, "test", cfg.paths.data_dir)
    assert not np.array_equal(test["external_force"][0], one["external_force"][0])


def test_sine_split_loads_node_2_at_10_hz(tiny_beam):
    cfg = tiny_beam()
    data = load_split(cfg.data, "sine", cfg.paths.data_dir)
    force = data["external_force"][:, :, 1, 1]
    t = np.arange(cfg.data.steps) * cfg.data.dt
    amp = data["load_scale"][:, None]
    np.testing.assert_allclose(force, amp * np.sin(20 * np.pi * t), rtol=1e-6, atol=1e-6 * amp.max())
    assert (data["load_node"] == 1).all()


def test_elastoplastic_split_records_residual_plastic_strain(tiny_beam):
    strong = ("data.loads.white_noise.force_std=[1e7,1e7]", "data.loads.white_noise.dofs=[y]")
    cfg = tiny_beam(*strong, scene="elastoplastic_beam")
    data = load_split(cfg.data, "train", cfg.paths.data_dir)
    assert (data["residual_plastic_strain"] > 0).all()
    elastic = load_split(tiny_beam().data, "train", cfg.paths.data_dir)
    assert (elastic["residual_plastic_strain"] == 0).all()


# --- bad files: each gives a one-line DataError naming the file and what is wrong ---


def in_file(edit):
    """A damage function that opens the file and applies ``edit(h5py.File)``."""

    def damage(path):
        with h5py.File(path, "r+") as f:
            edit(f)

    return damage


def set_attr(name, value):
    return in_file(lambda f: f.attrs.__setitem__(name, value))


def replace_field(name, value):
    def edit(f):
        del f[name]
        f[name] = value

    return in_file(edit)


def put_nan(f):
    v = f["velocity"][()]
    v[0, 3, 2, 1] = np.nan
    f["velocity"][...] = v


def truncate(path):
    with open(path, "r+b") as fh:
        fh.truncate(path.stat().st_size // 2)


BAD_FILES = {
    "truncated": (truncate, "not a readable HDF5 file"),
    "garbage": (lambda p: p.write_bytes(b"not hdf5 at all" * 100), "not a readable HDF5 file"),
    "future format": (set_attr("format_version", FORMAT_VERSION + 1), "newer harness"),
    "old format": (set_attr("format_version", 0), "outdated"),
    "no version": (in_file(lambda f: f.attrs.__delitem__("format_version")), "no format_version"),
    "other config": (set_attr("config_hash", "0" * 16), "config_hash"),
    "missing field": (in_file(lambda f: f.__delitem__("acceleration")), "missing field 'acceleration'"),
    "wrong dtype": (replace_field("displacement", np.zeros((4, 120, 11, 3), np.float32)), "dtype float32, expected"),
    "wrong shape": (replace_field("internal_force", np.zeros((4, 120, 9, 6), np.float32)), "shape (4, 120, 9, 6)"),
    "nan": (in_file(put_nan), "field 'velocity' holds NaN"),
    "element index": (
        replace_field("elements", np.stack([np.arange(10), np.arange(1, 11) + 5], 1)),
        "field 'elements' indexes node 0..15, but there are 11",
    ),
    "boundary flag": (
        replace_field("boundary", np.full((11, 3), 2, np.uint8)),
        "field 'boundary' must hold only 0 and 1",
    ),
    "edited": (in_file(lambda f: f["load_scale"].__setitem__(0, 1.0)), "content hash does not match"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_data_file_is_refused_with_a_one_line_error(tiny_beam, case):
    cfg = tiny_beam()
    path = make(cfg).path
    damage, message = BAD_FILES[case]
    damage(path)
    with pytest.raises(DataError) as info:
        load_split(cfg.data, "train", cfg.paths.data_dir)
    text = str(info.value)
    assert message in text and str(path) in text and "\n" not in text


@pytest.mark.parametrize(
    "override, message",
    [
        ("data.material.model=steel", "data.material.model='steel': input should be 'elastic' or 'bilinear'"),
        ("data.material.youngs_modulus=-1", "data.material.youngs_modulus=-1: input should be greater than 0"),
        ("data.geometry.area=0", "data.geometry.area=0: input should be greater than 0"),
        ("data.geometry.elements=2.5", "data.geometry.elements=2.5: input should be a valid integer"),
        ("data.scene=tower", "data.scene='tower' is unknown"),
        ("data.material.hardening=mixed",
         "data.material.hardening='mixed': input should be 'kinematic' or 'isotropic'"),
        ("data.supports.0.node=40", "data.supports[0].node=40 is not a node"),
        ("data.loads.white_noise.force_std=[5,1]", "data.loads.white_noise.force_std=[5, 1]: must satisfy low <= high"),
        ("data.steps=2", "data.steps=2: input should be greater than or equal to 3"),
        ("data.splits.train.seed=-1", "data.splits.train.seed=-1: input should be greater than or equal to 0"),
        ("data.section.depth_points=1", "data.section.depth_points=1: input should be greater than or equal to 2"),
    ],
)
def test_bad_config_value_is_refused_naming_the_key(tiny_beam, override, message):
    scene = "elastoplastic_beam" if "hardening" in override else "elastic_beam"
    cfg = tiny_beam(override, scene=scene)
    with pytest.raises(ConfigError) as info:
        make(cfg)
    assert message in str(info.value) and "\n" not in str(info.value)
    assert not list(Path(cfg.paths.data_dir).rglob("*"))  # nothing written, not even a folder


def test_failed_generation_leaves_no_file_and_keeps_the_earlier_one(tiny_beam, monkeypatch):
    cfg = tiny_beam("data.solver.batch=1")
    status = make(cfg)
    before = status.path.read_bytes()

    def fail_after_first(*args, **kwargs):
        if fail_after_first.calls:
            raise RuntimeError("killed mid-way")
        fail_after_first.calls += 1
        return real(*args, **kwargs)

    real = beam_scene.response
    fail_after_first.calls = 0
    monkeypatch.setattr(beam_scene, "response", fail_after_first)
    with pytest.raises(RuntimeError):
        ensure_split(cfg.data, "train", cfg.paths.data_dir, force=True)
    assert status.path.read_bytes() == before  # the complete earlier file is untouched
    assert sorted(p.name for p in status.path.parent.iterdir()) == [status.path.name]  # no temporary left


def test_killed_generation_never_leaves_a_complete_looking_file(tmp_path):
    data_dir = tmp_path / "data"
    cmd = [
        sys.executable,
        "-m",
        "src.generate",
        "data=elastic_beam",
        "scale=default",
        "splits=[train]",
        f"paths.data_dir={data_dir}",
        "data.solver.batch=8",
    ]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and not list(data_dir.glob("elastic_beam/.*.tmp")):
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not list(data_dir.glob("elastic_beam/*.h5")), "a final-name file exists after a kill mid-write"
    # The same command then clears the dead process's temporary and writes a valid file.
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert [p.suffix for p in (data_dir / "elastic_beam").iterdir()] == [".h5"]


@pytest.mark.parametrize(
    "args, message",
    [
        (["data=nope"], "Could not find 'data/nope'"),
        (["data.material.model=steel"], "error: data.material.model='steel': input should be 'elastic' or 'bilinear'"),
        (["data.youngs=1"], "Key 'youngs' is not in struct"),
        (["data.solver.substep=0.01"], "error: data.solver.substep=0.01 s is above the stable limit"),
    ],
)
def test_command_line_errors_name_the_culprit(tmp_path, args, message):
    done = subprocess.run(
        [sys.executable, "-m", "src.generate", "scale=tiny", f"paths.data_dir={tmp_path}", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert done.returncode != 0
    assert message in done.stderr.strip().splitlines()[0] or message in done.stderr
    if message.startswith("error:"):
        assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1


def test_a_diverging_integration_is_one_solver_error_without_numpy_warnings(tiny_beam):
    import dataclasses
    import warnings

    from src.common.errors import SolverError
    from src.physics.explicit import CentralDifference
    from src.scenes.beam import setup
    from src.scenes.structure import response

    beam = setup(tiny_beam().data)
    too_long = 8.0 * beam.dt / beam.substeps  # far above the stable substep
    unstable = dataclasses.replace(beam, stepper=CentralDifference(beam.model, too_long, beam.stepper.alpha))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning from the blow-up would end the test here
        with pytest.raises(SolverError, match="diverged at step"):
            response(unstable, np.zeros((1, 200, beam.model.n_nodes, 3)))
