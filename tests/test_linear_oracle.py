"""The linear oracle, every table's floor: ridge regression in closed form on Baseline I's
inputs with one hop of sum aggregation. It recovers a linear law exactly, sees what
Baseline I sees on every scene, and is solved, checkpointed and scored as a run."""

from __future__ import annotations

import json

import pytest
import torch

from src.data.datamodule import TrajectoryDataModule
from src.harness.run_folder import load_trained
from src.models.linear import LinearOracle
from src.run import train_and_evaluate
from tests.conftest import compose_config

SCENES = ["elastic_beam", "elastoplastic_beam", "plate", "cloth", "flag_simple"]


def test_the_fit_recovers_a_linear_law_on_the_rows_each_output_keeps():
    torch.manual_seed(0)
    oracle = LinearOracle(node_in=3, force_in=1, edge_in=0, global_in=0, out=2, ridge=0.0)
    truth = torch.randn(2, 4)
    x = torch.randn(500, 4)
    y = x @ truth.t() + torch.tensor([0.5, -1.0])
    mask = torch.ones_like(y)
    mask[::3, 1] = 0.0
    y[::3, 1] = 1e6  # rows outside an output's mask do not count
    oracle.fit([(x[:250], y[:250], mask[:250]), (x[250:], y[250:], mask[250:])])
    torch.testing.assert_close(oracle.linear.weight, truth, rtol=1e-4, atol=1e-5)
    torch.testing.assert_close(oracle.linear.bias, torch.tensor([0.5, -1.0]), rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("scene", SCENES)
def test_it_sees_baseline_ones_inputs(scene):
    def features(model):
        return compose_config("run", [f"model={model}", f"data={scene}", "paths.output_dir=/x"]).model.features

    assert features("linear_oracle") == features("baseline1")


def test_it_is_solved_checkpointed_and_scored_like_a_trained_model(tmp_path, tmp_path_factory):
    data = tmp_path_factory.mktemp("data")
    cfg = compose_config("run", ["model=linear_oracle", "scale=tiny", f"paths.data_dir={data}",
                                 f"paths.output_dir={tmp_path}"])
    train_and_evaluate(cfg)
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["label"] == "Linear oracle" and saved["best_checkpoint"] == "solved.ckpt" and saved["train_steps"] == 0
    # The least-squares optimum of the training loss (the loss on free degrees of freedom):
    # the weights moved either way fit the training windows worse.
    module = load_trained(tmp_path / "checkpoints" / "solved.ckpt")
    dm = TrajectoryDataModule(cfg.data, str(data), 1, 1, 512, ["test"])
    dm.setup()

    def loss() -> float:
        return sum(module.window_loss(batch, train=False)["loss"].item() for batch in dm.every_window("train"))

    best, weight = loss(), module.net.linear.weight.detach().clone()
    for sign in (1.0, -1.0):
        with torch.no_grad():
            module.net.linear.weight.copy_(weight * (1 + sign * 1e-2))
        assert loss() > best
