"""The harness on the mesh scenes (plate, cloth, FLAGSIMPLE) at the tiny scale: every
model trains and rolls out, prescribed nodes stay put, the plate's stress is predicted
and reported, and predictions do not depend on how the nodes are numbered."""
from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch

from src.common.errors import ConfigError
from src.data.datamodule import TrajectoryDataModule, WindowDataset
from src.data.trajectories import FIRST_START
from src.graphs.mesh import MeshGraph
from src.harness.build import build_module
from src.reports.tables import collect, write_tables
from src.run import train_and_evaluate
from tests.conftest import compose_config
from tests.test_flag_simple import write_flag_set

MODELS = {"Piers": ["model=piers"], "Baseline I": ["model=baseline1"], "Baseline II": ["model=piers",
                                                                                      "ablation=zero_hidden"]}
FLAG_SIZES = ["model.window=2", "train.val_horizon=2", "eval.horizons=[1,3]", "eval.starts=[2]"]


@pytest.fixture(scope="module")
def flag_source(tmp_path_factory):
    return write_flag_set(tmp_path_factory.mktemp("flag_simple"))


@pytest.fixture(scope="module")
def mesh_runs(tmp_path_factory, flag_source):
    data = tmp_path_factory.mktemp("data")
    root = tmp_path_factory.mktemp("runs")
    runs = {}
    scenes = {"plate": [], "cloth": [], "flag_simple": [f"data.source_dir={flag_source}", *FLAG_SIZES]}
    for scene, extra in scenes.items():
        for label, overrides in MODELS.items():
            out = root / scene / label.replace(" ", "_")
            cfg = compose_config("run", ["scale=tiny", f"data={scene}", f"paths.data_dir={data}",
                                         f"paths.output_dir={out}", *overrides, *extra])
            runs[scene, label] = (cfg, train_and_evaluate(cfg), out)
    return root, runs


def test_every_model_trains_and_rolls_out_on_every_mesh_scene(mesh_runs):
    _, runs = mesh_runs
    for (scene, label), (cfg, metrics, out) in runs.items():
        saved = json.loads((out / "metrics.json").read_text())
        assert saved["label"] == label and saved["scene"] == scene and saved["train_steps"] == cfg.train.max_steps
        assert set(saved["rollout_rmse"]) == {str(h) for h in cfg.eval.horizons}
        assert 0 < saved["one_step_rmse"] < float("inf") and saved["reference"]["one_step_rmse"] > 0
        with h5py.File(out / "rollouts.h5") as f:  # every reported error is that of the saved rollouts
            pred, truth = f["prediction"][()], f["ground_truth"][()]
        for h, value in saved["rollout_rmse"].items():
            if value is not None:
                assert value == pytest.approx(np.sqrt(np.mean((pred[:, : int(h)] - truth[:, : int(h)]) ** 2)))


# Enough Adam steps that the fall is far from the bound on any machine (40 fell by 0.68x on CI).
ONE_BATCH_STEPS = 120


@pytest.mark.parametrize("scene", ["plate", "cloth"])
@pytest.mark.parametrize("model", ["piers", "baseline1"])
def test_the_training_loss_falls_on_one_batch(mesh_runs, scene, model):
    """Gradients reach the weights through every part of the model: fitting one batch of
    windows, the loss falls by a third."""
    data = mesh_runs[1][scene, "Piers"][0].paths.data_dir
    cfg = compose_config("run", ["scale=tiny", f"data={scene}", f"model={model}", f"paths.data_dir={data}",
                                 "paths.output_dir=/unused"])
    dm = TrajectoryDataModule(cfg.data, cfg.paths.data_dir, int(cfg.model.window), 1, 4, ["test"])
    dm.setup()
    torch.manual_seed(0)
    module = build_module(cfg, dm)
    module.attach(dm.graph, dm.statistics)
    batch = next(iter(torch.utils.data.DataLoader(WindowDataset(dm.trajectories("train"), int(cfg.model.window), 5),
                                                  batch_size=4)))
    opt = torch.optim.Adam(module.parameters(), lr=1e-3)
    losses = []
    for _ in range(ONE_BATCH_STEPS):
        loss = module.window_loss(batch, train=False)["loss"]
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert losses[-1] < 0.67 * losses[0], losses[::20]


def test_prescribed_nodes_follow_their_recorded_positions(mesh_runs):
    _, runs = mesh_runs
    for (scene, _), (cfg, _, out) in runs.items():
        with h5py.File(out / "rollouts.h5") as f:
            pred, truth = f["prediction"][()], f["ground_truth"][()]
        dm = TrajectoryDataModule(cfg.data, cfg.paths.data_dir, 1, 1, 1, ["test"])
        dm.setup()
        fixed = dm.graph.fixed.numpy()
        assert fixed.any() and np.array_equal(pred[:, :, fixed], truth[:, :, fixed]), scene


def test_plate_predicts_and_reports_von_mises_stress(mesh_runs, tmp_path):
    root, runs = mesh_runs
    cfg, metrics, out = runs["plate", "Piers"]
    assert set(metrics["targets"]) == {"stress"}
    with h5py.File(out / "rollouts.h5") as f:
        assert f["stress_prediction"].shape == f["stress_ground_truth"].shape == f["prediction"].shape[:3] + (1,)
    assert "stress" not in runs["cloth", "Piers"][1]["targets"]
    df, _ = collect(root / "plate")
    text = write_tables(df, [], tmp_path)[0].read_text()
    assert "RMSE of the predicted stress (x 1e6 Pa)" in text and "| Baseline II" in text
    assert "Baseline III" not in text


def untrained(cfg):
    """The test split's data module and an untrained module (fixed seed) in eval mode."""
    dm = TrajectoryDataModule(cfg.data, cfg.paths.data_dir, 1, 1, 1, ["test"])
    dm.setup()
    torch.manual_seed(0)
    module = build_module(cfg, dm)
    module.attach(dm.graph, dm.statistics)
    return dm, module.eval()


def permuted_graph(graph_args, perm):
    reference, mesh_pos, cells, node_type, boundary, dt, g = graph_args
    inverse = np.argsort(perm)  # new index of every old node
    return MeshGraph(reference[perm], mesh_pos[perm], inverse[cells], node_type[perm], boundary[perm], dt, g)


WITH_POSITION = "model.features.node=[displacement,velocity,prev_velocity,prev_acceleration,rest_position,node_type]"


@pytest.mark.parametrize("model, features", [("piers", []), ("baseline1", []), ("baseline1", [WITH_POSITION])])
def test_predictions_do_not_depend_on_node_numbering(mesh_runs, model, features):
    _, runs = mesh_runs
    cfg = runs["plate", "Piers"][0]
    cfg = compose_config("run", ["scale=tiny", "data=plate", f"model={model}", f"paths.data_dir={cfg.paths.data_dir}",
                                 "paths.output_dir=/unused", *features])
    dm, module = untrained(cfg)
    train = dm.sets["train"]
    args = (train["reference_position"], train["mesh_pos"], train["cells"], train["node_type"], train["boundary"],
            train.attrs["dt"], 9.806)
    d = dm.trajectories("test").displacement[:, :3]
    force = dm.trajectories("test").external_force[:, 2]
    perm = np.random.default_rng(0).permutation(d.shape[2])
    outputs = []
    cases = ((MeshGraph(*args), d, force), (permuted_graph(args, perm), d[:, :, perm], force[:, perm]))
    for graph, history, load in cases:
        module.attach(graph)
        hidden = module.initial_hidden(None, d.shape[0])
        with torch.no_grad():
            outputs.append(module.net.step(module.step_inputs(history, load)[0], hidden)[0])
    torch.testing.assert_close(outputs[1], outputs[0][:, perm], rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("label", ["Piers", "Baseline I"])
def test_rollouts_in_trajectory_groups_equal_one_batch(mesh_runs, monkeypatch, label):
    """Groups of one trajectory (and one-step chunks of one step) predict what the whole
    batch does, stress included."""
    from src.models import groups
    from src.models import rollout as inference

    _, runs = mesh_runs
    cfg = runs["plate", label][0]
    dm, module = untrained(cfg)
    test = dm.trajectories("test")
    windows = test.windows([FIRST_START], 5)
    assert windows.displacement.shape[0] > 1 and inference.graphs_per_block(module) >= windows.displacement.shape[0]
    whole = [inference.rollout(module, windows, FIRST_START, 5), inference.one_step(module, test)]
    monkeypatch.setattr(groups, "REUSED_BLOCK_BYTES", 1)
    assert inference.graphs_per_block(module) == 1
    grouped = [inference.rollout(module, windows, FIRST_START, 5), inference.one_step(module, test)]
    for (pred, extras), (ref, ref_extras) in zip(grouped, whole):
        torch.testing.assert_close(pred, ref, rtol=1e-6, atol=1e-12)
        assert set(extras) == set(ref_extras) == {"stress"}
        torch.testing.assert_close(extras["stress"], ref_extras["stress"], rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("label", ["Piers", "Baseline I"])
def test_training_in_window_groups_equals_one_batch(mesh_runs, monkeypatch, label):
    """A batch's losses (stress included) and gradients, noise on, taken one window at a
    time are the whole batch's; so are its losses without autograd (validation)."""
    from src.models import groups

    _, runs = mesh_runs
    dm, module = untrained(runs["plate", label][0])
    module.train()
    assert module.hparams.noise["std"] > 0
    window = 3
    batch = next(iter(torch.utils.data.DataLoader(WindowDataset(dm.trajectories("test"), window, 5), batch_size=3)))

    def losses_and_gradients():
        torch.manual_seed(1)
        module.zero_grad()
        losses = module.window_loss(batch, train=True)
        losses["loss"].backward()
        with torch.no_grad():
            validation = module.window_loss(batch, train=False)
        grads = [None if p.grad is None else p.grad.clone() for p in module.parameters()]
        return {k: v.detach() for k, v in losses.items()}, validation, grads

    whole = losses_and_gradients()
    assert groups.graphs_per_block(module, window) >= 3
    monkeypatch.setattr(groups, "REUSED_BLOCK_BYTES", 1)
    assert groups.graphs_per_block(module, window) == 1
    grouped = losses_and_gradients()
    for ours, reference in zip(grouped[:2], whole[:2]):
        assert set(ours) == set(reference) and "stress" in ours
        for name in ours:
            torch.testing.assert_close(ours[name], reference[name], rtol=1e-5, atol=1e-8)
    assert sum(g is not None for g in whole[2]) > 0
    for ours, reference in zip(grouped[2], whole[2]):
        assert (ours is None) == (reference is None)
        if ours is not None:
            torch.testing.assert_close(ours, reference, rtol=1e-4, atol=1e-7)


class _Loss(torch.nn.Module):
    """A module's training loss as a forward, as Lightning's DDP wrapper calls it."""

    def __init__(self, module) -> None:
        super().__init__()
        self.module = module

    def forward(self, batch):
        return self.module.window_loss(batch, train=True)["loss"]


def test_training_in_window_groups_hands_every_gradient_to_ddp(mesh_runs, monkeypatch, tmp_path):
    """Under DDP the groups' gradients, taken inside the forward, still reach the reducer:
    two iterations (the second fails if the first left a gradient unreduced) give the
    whole batch's gradients without DDP."""
    import torch.distributed as dist
    from torch.nn.parallel import DistributedDataParallel

    from src.models import groups

    _, runs = mesh_runs
    dm, module = untrained(runs["plate", "Piers"][0])
    module.train()
    batch = next(iter(torch.utils.data.DataLoader(WindowDataset(dm.trajectories("test"), 3, 5), batch_size=3)))
    torch.manual_seed(1)
    module.zero_grad()
    module.window_loss(batch, train=True)["loss"].backward()
    whole = [None if p.grad is None else p.grad.clone() for p in module.parameters()]
    monkeypatch.setattr(groups, "REUSED_BLOCK_BYTES", 1)
    assert groups.graphs_per_block(module, 3) == 1
    dist.init_process_group("gloo", init_method=f"file://{tmp_path / 'rendezvous'}", rank=0, world_size=1)
    try:
        wrapped = DistributedDataParallel(_Loss(module))
        for _ in range(2):
            torch.manual_seed(1)
            module.zero_grad()
            wrapped(batch).backward()
    finally:
        dist.destroy_process_group()
    for ours, reference in zip((p.grad for p in module.parameters()), whole):
        assert (ours is None) == (reference is None)
        if ours is not None:
            torch.testing.assert_close(ours, reference, rtol=1e-4, atol=1e-7)


def test_the_cloths_wind_is_its_prescribed_input_and_never_taken_for_a_force(mesh_runs):
    """The free-stream wind, the same at every node, is what the loads are on the cloth (a
    model reads it as `wind`); M^-1 times it is no acceleration, so the loads cannot go
    through the mass there."""
    data = mesh_runs[1]["cloth", "Piers"][0].paths.data_dir
    cfg = compose_config("run", ["scale=tiny", "data=cloth", "model=baseline1", f"paths.data_dir={data}",
                                 "paths.output_dir=/unused", "model.features.force=[wind]"])
    dm = TrajectoryDataModule(cfg.data, cfg.paths.data_dir, 1, 1, 4, ["test"])
    dm.setup()
    test = dm.trajectories("test")
    with h5py.File(next(Path(data).glob("cloth/test-*.h5"))) as f:
        wind = torch.from_numpy(f["wind"][:].astype(np.float64))
    assert dm.graph.loads == "wind" and not dm.graph.loads_are_forces
    assert torch.equal(test.external_force, wind[:, :, None].expand_as(test.external_force))
    ltm = compose_config("run", ["scale=tiny", "data=cloth", "model=baseline1", f"paths.data_dir={data}",
                                 "paths.output_dir=/unused", "model.loads_through_mass=true"])
    with pytest.raises(ConfigError, match="needs a scene with loads and recorded masses"):
        build_module(ltm, dm).attach(dm.graph, dm.statistics)
