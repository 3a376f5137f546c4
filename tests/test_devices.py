"""Models, graphs and rollouts keep their tensors on one device. Without a GPU here, the
moves are checked on the meta device, which holds shapes but no values."""

from __future__ import annotations

import sys

import pytest
import torch

import src.bench
from src.bench import untrained_model
from src.data.trajectories import Trajectories
from src.models.rollout import on_module_device
from tests.conftest import invoke

META = torch.device("meta")


@pytest.mark.parametrize("scene", ["elastic_beam", "plate"])
def test_the_graph_follows_the_module_and_the_data_module_keeps_its_own(tmp_path, scene):
    _, dm, module = untrained_model(
        [f"data={scene}"], ["scale=tiny", f"paths.data_dir={tmp_path}"], torch.device("cpu")
    )
    module.to(META)
    tensors = {name: value for name, value in vars(module.graph).items() if isinstance(value, torch.Tensor)}
    assert {"senders", "receivers", "reference", "fixed"} <= tensors.keys()
    assert all(value.device == META for value in tensors.values())
    assert module.edges.senders.device == META and module.edges.receivers.device == META
    globals_ = module.graph.global_features(torch.Size([2]), torch.float32)
    assert all(value.device == META for value in globals_.values())
    assert all(value.device.type == "cpu" for value in vars(dm.graph).values() if isinstance(value, torch.Tensor))


def test_predictions_run_on_the_module_device_and_return_where_the_data_are():
    class OnMeta:
        device = META

    seen = {}

    @on_module_device
    def predict(module, data: Trajectories, start: int):
        seen["devices"] = {data.displacement.device, data.external_force.device}
        return torch.zeros(1, device=META), {"stress": torch.zeros(1, device=META)}

    data = Trajectories(torch.zeros(1, 4, 2, 3), torch.zeros(1, 4, 2, 3), None)
    with pytest.raises(NotImplementedError):  # meta tensors have no values to bring back ...
        predict(OnMeta(), data, 2)
    assert seen["devices"] == {META}  # ... but the data reached the module's device


@pytest.mark.parametrize("device, message", [
    pytest.param("cuda", "no CUDA device", marks=pytest.mark.skipif(torch.cuda.is_available(), reason="has CUDA")),
    ("tpu", "run on cpu or cuda"),
    ("cuda:x", "run on cpu or cuda"),
])
def test_the_benchmarks_refuse_a_device_they_cannot_use(tmp_path, monkeypatch, capsys, device, message):
    code, err = invoke(src.bench, ["train", "--device", device, "--results", str(tmp_path)], monkeypatch, capsys)
    assert code == 2 and f"--device {device}" in err and message in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "bench").exists()


def test_batches_run_in_groups_only_on_the_cpu(tmp_path):
    from src.models.groups import graphs_per_block

    _, _, module = untrained_model(["data=plate", "model=baseline1"], ["scale=tiny", f"paths.data_dir={tmp_path}"],
                                   torch.device("cpu"))
    assert graphs_per_block(module) < sys.maxsize
    assert graphs_per_block(module.to(META)) == sys.maxsize
