"""Plate data sets on disk: every field with its shape, the physics the records must
satisfy (gravity equilibrium at t0, Newton's law at every step, the stress of the
recorded state), white-noise loads, reproducibility, and one-line config errors."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from omegaconf import open_dict

from src.common.errors import ConfigError
from src.common.provenance import ROOT
from src.data.store import ensure_split, load_split
from src.scenes.plate import nodal_stress, sample_loads, setup
from tests.conftest import compose_config


@pytest.fixture
def tiny_plate(tmp_path: Path):
    """``make(overrides) -> cfg`` for the tiny plate with its data under ``tmp_path``."""

    def make(*overrides: str):
        cfg = compose_config("generate", ["data=plate", "scale=tiny", *overrides])
        with open_dict(cfg):
            cfg.paths.data_dir = str(tmp_path / "data")
        return cfg

    return make


def test_split_holds_every_field_with_its_shape(tiny_plate):
    cfg = tiny_plate()
    data = load_split(cfg.data, "train", cfg.paths.data_dir)
    n, t = cfg.data.splits.train.trajectories, cfg.data.steps
    nodes, cells = 7 * 4, 2 * 6 * 3  # the tiny 6 x 3 grid
    shapes = {
        "reference_position": ((nodes, 3), "float64"),
        "mesh_pos": ((nodes, 2), "float64"),
        "cells": ((cells, 3), "int64"),
        "node_type": ((nodes,), "int64"),
        "boundary": ((nodes, 3), "uint8"),
        "mass": ((nodes, 3), "float64"),
        "displacement": ((n, t, nodes, 3), "float64"),
        "velocity": ((n, t, nodes, 3), "float32"),
        "acceleration": ((n, t, nodes, 3), "float32"),
        "external_force": ((n, t, nodes, 3), "float32"),
        "stress": ((n, t, nodes), "float32"),
        "load_scale": ((n,), "float64"),
    }
    assert {k: (v.shape, str(v.dtype)) for k, v in data.arrays.items()} == shapes
    g = cfg.data.geometry
    clamped = np.isclose(data["mesh_pos"][:, 0], 0.0)
    assert clamped.sum() == 4 and (data["node_type"] == np.where(clamped, 3, 0)).all()
    assert (data["boundary"] == clamped[:, None]).all()
    np.testing.assert_array_equal(data["reference_position"][:, :2], data["mesh_pos"])
    assert (data["reference_position"][:, 2] == 0).all()
    assert data["mass"][:, 0].sum() == pytest.approx(cfg.data.material.density * g.length * g.width * g.thickness)
    a = data.attrs
    assert a["dt"] == 5e-4 and a["gravity"] == 9.806 and a["dofs"] == ["x", "y", "z"]
    assert a["substeps"] == setup(cfg.data).substeps and a["damping_beta"] == 0.0
    assert 15 < a["natural_frequencies_hz"][0] < 18  # first bending on the coarse tiny mesh


def test_trajectories_start_at_rest_in_gravity_equilibrium_and_the_clamp_holds(tiny_plate):
    cfg = tiny_plate()
    data = load_split(cfg.data, "train", cfg.paths.data_dir)
    plate = setup(cfg.data)
    np.testing.assert_array_equal(data["displacement"][:, 0], np.repeat(plate.equilibrium, 3, axis=0))
    np.testing.assert_allclose(data["velocity"][:, 0], 0.0, atol=1e-6)
    clamped = data["boundary"].astype(bool)
    assert (data["displacement"][:, :, clamped[:, 0]] == 0).all()
    # The weight of the free nodes is carried by the internal forces at t0.
    model = plate.model
    force, _, _ = model.internal_forces(plate.equilibrium, model.initial_state(1))
    residual = (force[0] + plate.gravity_force)[~clamped[:, 0]]
    assert np.abs(residual).max() < cfg.data.solver.equilibrium.tolerance * np.abs(plate.gravity_force).max()
    assert plate.equilibrium[0, :, 2].min() < -1e-3  # a real sag (1.4 mm at the tip)


def test_recorded_accelerations_obey_newtons_law(tiny_plate):
    cfg = tiny_plate()
    data = load_split(cfg.data, "train", cfg.paths.data_dir)
    plate = setup(cfg.data)
    model, n = plate.model, 17
    force, _, _ = model.internal_forces(data["displacement"][:, n], model.initial_state(3))
    applied = force + data["external_force"][:, n] + plate.gravity_force
    # m a = f - alpha m v at the recorded step (the mass damping on the half-step velocity,
    # which differs from the recorded mid-step one by O(h a)).
    free = ~data["boundary"].astype(bool)
    expected = (applied - plate.stepper.alpha * model.mass * data["velocity"][:, n]) / model.mass
    got = data["acceleration"][:, n]
    scale = np.abs(expected[:, free]).max()
    assert np.abs(got - expected)[:, free].max() < 1e-3 * scale


def test_stress_is_the_von_mises_stress_of_the_recorded_state(tiny_plate):
    cfg = tiny_plate()
    data = load_split(cfg.data, "train", cfg.paths.data_dir)
    model = setup(cfg.data).model
    for n in (0, 25):
        _, out, _ = model.internal_forces(data["displacement"][:, n], model.initial_state(3))
        expected = nodal_stress(model, out[:, None])[:, 0]
        np.testing.assert_allclose(data["stress"][:, n], expected, rtol=1e-5)
    assert (data["stress"] > 0).all()
    # At rest under gravity the root, not the tip, carries the bending stress.
    root = np.isclose(data["mesh_pos"][:, 0], 0.0)
    tip = np.isclose(data["mesh_pos"][:, 0], cfg.data.geometry.length)
    assert data["stress"][0, 0, root].min() > 5 * data["stress"][0, 0, tip].max()


def test_loads_are_white_noise_on_every_free_node_with_the_drawn_std(tiny_plate):
    cfg = tiny_plate("data.steps=200")
    data = load_split(cfg.data, "train", cfg.paths.data_dir)
    force = data["external_force"].astype(float)
    clamped = data["boundary"].astype(bool)[:, 0]
    assert (force[:, :, clamped] == 0).all() and (force[:, :, ~clamped] != 0).all()
    low, high = cfg.data.loads.white_noise.force_std
    scale = data["load_scale"]
    assert (low <= scale).all() and (scale <= high).all() and np.ptp(np.log(scale)) > 0.5
    free = force[:, :, ~clamped]
    # 200 x 24 x 3 samples per trajectory: the sample std is within 4 % at 4 sigma.
    np.testing.assert_allclose(free.reshape(len(scale), -1).std(axis=1), scale, rtol=0.04)
    lag1 = (free[:, 1:] * free[:, :-1]).mean(axis=(1, 2, 3)) / free.var(axis=(1, 2, 3))
    assert np.abs(lag1).max() < 0.05  # fresh at every data step


def test_stratified_loads_give_each_trajectory_its_own_bin_of_the_span(tiny_plate):
    """With ``stratified``, trajectory k of a split's n draws its std from the k-th of n
    equal log-bins of force_std (a small split spans the whole range); without, from all of it."""
    low, high = np.log(tiny_plate().data.loads.white_noise.force_std)
    cfg = tiny_plate("data.loads.white_noise.stratified=true")
    plate, n = setup(cfg.data), 6
    _, scale = sample_loads(cfg.data, 3, 0, n, 2, plate.model, n)
    position = (np.log(scale) - low) / (high - low) * n  # in [k, k + 1) for trajectory k
    np.testing.assert_array_equal(np.floor(position), np.arange(n))
    plain = tiny_plate("data.loads.white_noise.stratified=false")
    _, unstratified = sample_loads(plain.data, 3, 0, n, 2, plate.model, n)
    assert not (np.floor((np.log(unstratified) - low) / (high - low) * n) == np.arange(n)).all()
    _, second = sample_loads(cfg.data, 3, 2, 3, 2, plate.model, n)  # trajectories 2-4 in a batch of their own
    np.testing.assert_array_equal(second, scale[2:5])


def test_data_are_reproducible_and_independent_of_batching(tiny_plate, tmp_path):
    cfg = tiny_plate()
    one = ensure_split(cfg.data, "valid", cfg.paths.data_dir)
    other = tiny_plate("data.solver.batch=1")
    other.paths.data_dir = str(tmp_path / "other")
    two = ensure_split(other.data, "valid", other.paths.data_dir)
    assert one.path.name == two.path.name  # the batch size is not part of the config hash
    a, b = load_split(cfg.data, "valid", cfg.paths.data_dir), load_split(other.data, "valid", other.paths.data_dir)
    assert a.attrs["content_hash"] == b.attrs["content_hash"]
    test = load_split(cfg.data, "test", cfg.paths.data_dir)
    assert not np.array_equal(test["external_force"][0], a["external_force"][0])


@pytest.mark.parametrize(
    "override, message",
    [
        ("data.mesh.length_divisions=0", "data.mesh.length_divisions=0: input should be greater than 0"),
        ("data.mesh.width_divisions=2.5", "data.mesh.width_divisions=2.5: input should be a valid integer"),
        ("data.geometry.thickness=-0.002", "data.geometry.thickness=-0.002: input should be greater than 0"),
        ("data.material.poissons_ratio=0.5", "data.material.poissons_ratio=0.5: input should be less than 0.5"),
        ("data.material.youngs_modulus=0", "data.material.youngs_modulus=0: input should be greater than 0"),
        ("data.supports.clamped_edge=top",
         "data.supports.clamped_edge='top': input should be 'x_min', 'x_max', 'y_min', 'y_max' or 'none'"),
        ("data.supports.clamped_edge=none", "data.supports.clamped_edge=none leaves the plate free"),
        ("data.damping.kind=viscous", "data.damping.kind='viscous': input should be 'rayleigh' or 'mass'"),
        ("data.damping.modes=[3,1]", "data.damping.modes=[3, 1] must be two increasing mode numbers"),
        ("data.loads.white_noise.force_std=[3,1]", "data.loads.white_noise.force_std=[3, 1]: must satisfy low <= high"),
        ("data.loads.white_noise.dofs=[x,w]", "data.loads.white_noise.dofs[1]='w': input should be 'x', 'y' or 'z'"),
        ("data.splits.train.load=sine", "data.splits.train.load='sine': input should be 'white_noise'"),
        ("data.solver.courant=0", "data.solver.courant=0: input should be greater than 0"),
        ("data.steps=2", "data.steps=2: input should be greater than or equal to 3"),
        ("data.splits.train.seed=-1", "data.splits.train.seed=-1: input should be greater than or equal to 0"),
    ],
)
def test_bad_config_value_is_refused_in_one_line_naming_the_key(tiny_plate, override, message):
    cfg = tiny_plate(override)
    with pytest.raises(ConfigError) as info:
        ensure_split(cfg.data, "train", cfg.paths.data_dir)
    assert message in str(info.value) and "\n" not in str(info.value)
    assert not list(Path(cfg.paths.data_dir).rglob("*"))  # nothing written, not even a folder


def test_generate_command_makes_the_tiny_splits(tmp_path):
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "src.generate",
            "data=plate",
            "scale=tiny",
            "splits=[valid]",
            f"paths.data_dir={tmp_path}",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    line = done.stdout.strip().splitlines()[-1]
    assert "valid" in line and "2 traj x    40 steps" in line and "peak |u|" in line and "rot" not in line
    assert len(list((tmp_path / "plate").glob("valid-*.h5"))) == 1
    assert math.isfinite(float(line.split("peak |u|")[1].split()[0]))
