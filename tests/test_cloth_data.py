"""Cloth data sets on disk: the FLAGSIMPLE-like fields, reproducibility, and the
errors a bad config produces."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from omegaconf import DictConfig, open_dict

from src.common.errors import ConfigError
from src.common.provenance import ROOT
from src.data.store import ensure_split, load_split
from tests.conftest import compose_config


@pytest.fixture
def tiny_cloth(tmp_path: Path):
    """``make(overrides) -> cfg`` for a tiny cloth whose data go under ``tmp_path``."""

    def make(*overrides: str, data_dir: str = "data") -> DictConfig:
        cfg = compose_config("generate", ["data=cloth", "scale=tiny", *overrides])
        with open_dict(cfg):
            cfg.paths.data_dir = str(tmp_path / data_dir)
        return cfg

    return make


def test_split_holds_every_field_with_its_shape(tiny_cloth):
    cfg = tiny_cloth()
    data = load_split(cfg.data, "train", cfg.paths.data_dir)
    n, t, nodes, cells = cfg.data.splits.train.trajectories, cfg.data.steps, 45, 64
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
        "wind": ((n, t, 3), "float32"),
    }
    assert {k: (v.shape, str(v.dtype)) for k, v in data.arrays.items()} == shapes
    a = data.attrs
    assert a["dt"] == 0.02 and a["dofs"] == ["x", "y", "z"] and a["gravity"] == [0.0, 0.0, -9.81]
    assert a["substeps"] >= 1 and a["n_nodes"] == nodes and a["n_cells"] == cells

    # The pole (u = 0) is HANDLE (3) and fixed in x, y, z; every other node NORMAL (0) and free.
    pole = data["mesh_pos"][:, 0] == 0
    assert pole.sum() == 5 and (data["node_type"][pole] == 3).all() and (data["node_type"][~pole] == 0).all()
    np.testing.assert_array_equal(data["boundary"], np.repeat(pole[:, None], 3, axis=1).astype(np.uint8))
    np.testing.assert_array_equal(data["reference_position"][:, [0, 2]], data["mesh_pos"])  # the x-z plane

    # From the flat flag at rest, and the handles never move.
    assert (data["displacement"][:, 0] == 0).all() and (data["velocity"][:, 0] == 0).all()
    assert (data["displacement"][:, :, pole] == 0).all()
    assert np.abs(data["displacement"][:, -1]).max() > 0.1  # the flag has moved (m)
    # Each trajectory has its own wind, rising from calm.
    wind = data["wind"]
    assert (wind[:, 0] == 0).all() and not np.allclose(wind[0, -1], wind[1, -1])


def test_data_are_reproducible_and_independent_of_batching(tiny_cloth):
    cfg = tiny_cloth()
    one = load_split(cfg.data, "train", cfg.paths.data_dir)
    other = tiny_cloth("data.solver.batch=1", data_dir="other")
    two = load_split(other.data, "train", other.paths.data_dir)
    assert one.attrs["content_hash"] == two.attrs["content_hash"]
    again = ensure_split(cfg.data, "train", cfg.paths.data_dir)
    assert not again.generated  # cached by config hash


@pytest.mark.parametrize(
    "override, message",
    [
        ("data.geometry.cells=[0,4]", "data.geometry.cells[0]=0: input should be greater than 0"),
        ("data.geometry.cells=[8]", "data.geometry.cells=[8]: list should have at least 2 items"),
        ("data.geometry.width=-1", "data.geometry.width=-1: input should be greater than 0"),
        ("data.material.poisson=0.5", "data.material.poisson=0.5: input should be less than 0.5"),
        ("data.material.poisson=-0.1", "data.material.poisson=-0.1: input should be greater than or equal to 0"),
        ("data.geometry.cells=[4,2.5]", "data.geometry.cells[1]=2.5: input should be a valid integer"),
        ("data.material.stretch_stiffness=0", "data.material.stretch_stiffness=0: input should be greater than 0"),
        ("data.material.bending_stiffness=-1",
         "data.material.bending_stiffness=-1: input should be greater than or equal to 0"),
        ("data.damping.mass=-0.1", "data.damping.mass=-0.1: input should be greater than or equal to 0"),
        ("data.gravity=[0,-9.81]", "data.gravity=[0, -9.81]: list should have at least 3 items"),
        ("data.air.normal_drag=-1", "data.air.normal_drag=-1: input should be greater than or equal to 0"),
        ("data.wind.speed=[5,2]", "data.wind.speed=[5, 2]: must satisfy low <= high"),
        ("data.wind.gust_time=0", "data.wind.gust_time=0: input should be greater than 0"),
        ("data.solver.courant=1.5", "data.solver.courant=1.5: input should be less than or equal to 1"),
        ("data.solver.substep=fast", "data.solver.substep='fast': must be auto or a positive number of seconds"),
        ("data.splits.train.trajectories=0", "data.splits.train.trajectories=0: input should be greater than 0"),
        ("data.splits.train.seed=-1", "data.splits.train.seed=-1: input should be greater than or equal to 0"),
        ("data.steps=2", "data.steps=2: input should be greater than or equal to 3"),
    ],
)
def test_bad_config_value_is_refused_naming_the_key(tiny_cloth, override, message):
    cfg = tiny_cloth(override)
    with pytest.raises(ConfigError) as info:
        ensure_split(cfg.data, "train", cfg.paths.data_dir)
    assert message in str(info.value) and "\n" not in str(info.value)
    assert not list(Path(cfg.paths.data_dir).rglob("*"))  # nothing written, not even a folder


def test_generate_command_makes_the_tiny_splits_and_reports_errors_in_one_line(tmp_path):
    base = [sys.executable, "-m", "src.generate", "data=cloth", "scale=tiny", f"paths.data_dir={tmp_path}"]
    done = subprocess.run(base, cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert [line.split()[0] for line in done.stdout.splitlines()[1:]] == ["train", "valid", "test"]
    bad = subprocess.run([*base, "data.solver.substep=0.002"], cwd=ROOT, capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1
    assert "error: data.solver.substep=0.002 s is above the stable limit" in bad.stderr


def test_a_diverging_integration_is_one_solver_error_without_numpy_warnings(tiny_cloth):
    import warnings

    from src.common.errors import SolverError
    from src.physics.cloth import simulate
    from src.physics.explicit import CentralDifference
    from src.scenes.cloth import setup

    cloth = setup(tiny_cloth().data)
    unstable = CentralDifference(cloth.model, 4.0 * cloth.limit, cloth.stepper.alpha, cloth.stepper.beta)
    wind = np.full((1, 40, 3), [5.0, 0.0, 0.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning from the blow-up would end the test here
        with pytest.raises(SolverError, match="cloth integration diverged at step"):
            simulate(unstable, wind, cloth.gravity_force, cloth.air, 1)
