"""Error against run time: the mesh-to-mesh transfer, the solver variants, and the
report from tiny runs."""

from __future__ import annotations

import numpy as np
import pytest

import src.cost
from src.common.errors import ConfigError
from src.cost import score, solver_row, variant_data
from src.data.store import load_split
from src.physics.shell import rectangle_mesh
from src.physics.transfer import interpolation_matrix, parametric_coordinates
from src.reports.cost import front_lines
from src.scenes import scene_module
from tests.conftest import compose_config


def test_interpolation_reproduces_linear_fields_and_sums_to_one():
    coarse, cells = rectangle_mesh(0.1, 0.05, 5, 3)
    rng = np.random.default_rng(0)
    points = rng.uniform([0, 0], [0.1, 0.05], size=(200, 2))
    w = interpolation_matrix(points, coarse, cells)
    assert np.allclose(w.sum(1), 1.0) and (w >= -1e-12).all()
    field = lambda p: 3.0 + 2.0 * p[:, 0] - 7.0 * p[:, 1]  # noqa: E731
    assert np.allclose(w @ field(coarse), field(points))
    # lumping by the transpose does the same virtual work as the point loads
    loads = rng.standard_normal(len(points))
    assert np.isclose((w.T @ loads) @ field(coarse), loads @ field(points))


def test_nested_meshes_map_shared_nodes_one_to_one_and_beams_work_in_one_dimension():
    fine, _ = rectangle_mesh(0.1, 0.05, 10, 6)
    coarse, cells = rectangle_mesh(0.1, 0.05, 5, 3)
    w = interpolation_matrix(fine, coarse, cells)
    shared = [int(np.flatnonzero(np.isclose(fine, c).all(1))[0]) for c in coarse]
    assert np.allclose(w[shared], np.eye(len(coarse)))
    x = np.linspace(0.0, 70.0, 11)[:, None]
    segments = np.stack([np.arange(5), np.arange(1, 6)], 1)
    w1 = interpolation_matrix(x, np.linspace(0.0, 70.0, 6)[:, None], segments)
    assert np.allclose(w1[1], [0.5, 0.5, 0, 0, 0, 0]) and np.allclose(w1[2], [0, 1, 0, 0, 0, 0])


def test_a_point_outside_the_coarser_mesh_is_refused():
    coarse, cells = rectangle_mesh(0.1, 0.05, 2, 1)
    with pytest.raises(ConfigError, match=r"points \[1\] lie outside the coarser mesh"):
        interpolation_matrix(np.array([[0.05, 0.02], [0.2, 0.02]]), coarse, cells)


def test_parametric_coordinates_are_the_axes_a_structure_spans():
    flag = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert np.array_equal(parametric_coordinates(flag), flag[:, [0, 2]])


def test_a_variant_scales_every_resolution_key_and_sets_the_courant_number():
    plate = compose_config("cost", ["data=plate", "scale=tiny"])
    half = variant_data(plate.data, plate.variants.mesh_half)
    assert (half.mesh.length_divisions, half.mesh.width_divisions) == (3, 2)  # 6 x 3, rounded half to even
    cloth = compose_config("cost", ["data=cloth", "scale=tiny"])
    quarter = variant_data(cloth.data, cloth.variants.mesh_quarter)
    assert [max(1, round(c * 0.25)) for c in cloth.data.geometry.cells] == list(quarter.geometry.cells)
    assert variant_data(cloth.data, cloth.variants.finest).solver.courant == 0.2


# Replaying the test split at the data's settings gives the test data back up to this
# fraction of the largest displacement: the recorded forcing is float32, and a flapping
# flag amplifies the wind's rounding (2.4e-4 after 40 steps); the plate barely does.
REPLAY = {"plate": 1e-6, "cloth": 1e-3}


@pytest.mark.parametrize("scene", sorted(REPLAY))
def test_solver_variants_on_the_test_mesh_converge_to_the_finest(scene, tmp_path):
    """The data's own discretisation is far closer to the finest run than a coarser mesh,
    and replaying the test split's forcing at the data's settings gives the test data."""
    cfg = compose_config("cost", [f"data={scene}", "scale=tiny", f"paths.data_dir={tmp_path}"])
    test = load_split(cfg.data, "test", tmp_path)
    forcing = np.asarray(test[scene_module(cfg.data.scene).FORCING], dtype=np.float64)
    points = parametric_coordinates(test["reference_position"])
    rows = {
        name: solver_row(name, variant_data(cfg.data, cfg.variants[name]), "test", forcing, points, 0.0)
        for name in ("finest", "data", "mesh_half")
    }
    scale = np.abs(test["displacement"]).max()
    assert np.abs(rows["data"]["displacement"] - test["displacement"]).max() < REPLAY[scene] * scale
    assert rows["mesh_half"]["nodes"] < rows["data"]["nodes"]
    assert rows["finest"]["substep_s"] < rows["data"]["substep_s"]
    horizons = [10, 30]
    errors = {n: score(r["displacement"], rows["finest"]["displacement"], [2], horizons, 10.0) for n, r in rows.items()}
    assert errors["finest"]["rollout_rmse"] == {"10": 0.0, "30": 0.0}
    assert 0 < errors["data"]["rollout_rmse"]["30"] < 0.1 * errors["mesh_half"]["rollout_rmse"]["30"]


def test_a_variant_replays_until_its_timing_budget_is_spent_and_the_fastest_replay_counts(tmp_path, monkeypatch):
    cfg = compose_config("cost", ["data=elastic_beam", "scale=tiny", f"paths.data_dir={tmp_path}"])
    test = load_split(cfg.data, "test", tmp_path)
    forcing = np.asarray(test["external_force"], dtype=np.float64)
    points = parametric_coordinates(test["reference_position"])
    beam = scene_module(cfg.data.scene)
    replays, real = [], beam.respond
    monkeypatch.setattr(beam, "respond", lambda *args: replays.append(1) or real(*args))
    ticks = iter([0.0, 3.0, 3.0, 4.0, 4.0, 6.0])  # replays of 3, 1 and 2 s: the budget of 5 s is spent after three
    monkeypatch.setattr(src.cost.time, "perf_counter", lambda: next(ticks))
    row = solver_row("data", variant_data(cfg.data, cfg.variants["data"]), "test", forcing, points, 5.0)
    assert len(replays) == 3 * -(-len(forcing) // int(cfg.data.solver.batch))  # three replays of every batch
    assert row["seconds_per_step"] == 1.0 / (forcing.shape[0] * forcing.shape[1])


def test_a_model_is_placed_against_the_solver_variants_that_beat_it_on_both_error_and_cost():
    def solver(name, cost, errors):
        return {"method": f"Solver: {name}", "seconds_per_step": cost, "rollout_rmse": errors}

    def model(seed, cost, errors):
        return {"method": "M", "model": "M", "train_seconds": 1.0, "seconds_per_step": cost, "rollout_rmse": errors}

    rows = [solver("fine", 1e-3, {"10": 0.0, "20": 0.0}), solver("coarse", 1e-5, {"10": 1.0, "20": 5.0}),
            model(0, 1e-4, {"10": 2.0, "20": 3.0}), model(1, 1e-4, {"10": 2.0})]  # seed 1 diverged by 20
    (line,) = front_lines(rows, [10, 20])
    assert line == "- M (0.0001 s per trajectory-step): 10: dominated by coarse; 20: dominated by coarse"
    rows[-1]["rollout_rmse"]["20"] = 3.0  # both seeds finite and better than the coarse solver at 20
    assert front_lines(rows, [10, 20])[0].endswith("10: dominated by coarse; 20: on the front")
    rows[-1].update(seconds_per_step=1e-6, rollout_rmse={"10": 2.0})  # faster than every solver, diverged by 20
    rows[-2].update(seconds_per_step=1e-6)
    assert front_lines(rows, [10, 20])[0].endswith("10: on the front; 20: diverged")
