"""The benchmark's peers (plain PyTorch, PyTorch Geometric) compute what our networks
compute: loaded with the same weights, the same loss and the same one-step prediction to
float tolerance, so the side-by-side benchmark compares speed alone."""

from __future__ import annotations

import pytest
import torch

from src.data.datamodule import TrajectoryDataModule, WindowDataset
from src.harness.build import build_module
from src.models.rollout import one_step
from src.peers import peer_name, peer_of
from tests.conftest import compose_config


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("data")


@pytest.mark.parametrize("kind", ["plain", "pyg"])
@pytest.mark.parametrize("model", ["piers", "baseline1"])
@pytest.mark.parametrize("scene", ["elastic_beam", "plate"])
def test_a_peer_gives_our_loss_gradients_and_predictions(data_dir, scene, model, kind):
    # The peers replace the network alone; amplitude scaling (model.amplitude) is the module's,
    # and with its O(1) inputs the float32 gradients of the two summation orders part by up to
    # 1e-3 of their largest (float64: 1e-16), so it is off here.
    cfg = compose_config("run", ["scale=tiny", f"data={scene}", f"model={model}", f"paths.data_dir={data_dir}",
                                 "paths.output_dir=/unused", "model.amplitude.features=[]"])
    dm = TrajectoryDataModule(cfg.data, cfg.paths.data_dir, int(cfg.model.window), 1, 4, ["test"])
    dm.prepare_data()
    dm.setup()
    torch.manual_seed(0)
    module = build_module(cfg, dm)
    module.attach(dm.graph, dm.statistics)
    batch = next(iter(torch.utils.data.DataLoader(WindowDataset(dm.trajectories("train"), int(cfg.model.window), 5),
                                                  batch_size=4)))
    ours_loss = module.window_loss(batch, train=False)["loss"]
    ours_loss.backward()
    ours_grads = {n: p.grad.clone() for n, p in module.net.named_parameters()}
    ours_pred = one_step(module, dm.trajectories("test"))[0]
    peer = peer_of(module, kind)
    module.net = peer
    module.zero_grad()
    peer_loss = module.window_loss(batch, train=False)["loss"]
    peer_loss.backward()
    torch.testing.assert_close(peer_loss, ours_loss, rtol=1e-5, atol=1e-7)
    # The predictions' acceleration part, d(n+1) - (2 d(n) - d(n-1)), to float32 accuracy:
    # our fused GRU kernel and the library's sum in other orders.
    d = dm.trajectories("test").displacement
    scale = (ours_pred - (2 * d[:, 2:-1] - d[:, 1:-2])).abs().max().item()
    torch.testing.assert_close(one_step(module, dm.trajectories("test"))[0], ours_pred, rtol=0, atol=1e-3 * scale)
    peer_grads = {n: p.grad for n, p in peer.named_parameters()}
    assert sorted(peer_grads) == sorted(peer_name(n, peer) for n in ours_grads)
    for name, grad in ours_grads.items():
        torch.testing.assert_close(peer_grads[peer_name(name, peer)], grad, rtol=1e-4, atol=1e-6)
