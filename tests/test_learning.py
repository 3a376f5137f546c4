"""What a model needs to learn reaches it: every input feature moves the loss, the
velocity survives the inputs' standardisation, and a model can fit one trajectory well
enough to roll it out far better than the zero-acceleration predictor."""

from __future__ import annotations

import dataclasses
import importlib.util
from types import SimpleNamespace

import lightning as L
import pytest
import torch

from src.common.errors import ConfigError
from src.common.provenance import ROOT
from src.data.datamodule import TrajectoryDataModule, WindowDataset
from src.data.trajectories import FIRST_START, Trajectories
from src.graphs import graph_module
from src.harness.build import build_module
from src.kinematics import velocity
from src.metrics import rmse, zero_acceleration_one_step
from src.models.graph_inputs import StepInputs
from src.models.rollout import one_step, rollout
from tests.conftest import compose_config

GROUPS = ("node", "force", "edge", "globals")
SCENES = ["elastic_beam", "plate", "cloth"]
MODELS = ["piers", "baseline1"]
# Fitting one trajectory: Adam steps and learning rate, and a network half as wide as the
# default so that it takes seconds (10 x zero acceleration is met with ~4 x to spare).
OVERFIT_STEPS, OVERFIT_LR, OVERFIT_WIDTH = 1000, 3e-3, 64


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("data")


def tiny_module(data_dir, scene: str, model: str, *overrides: str):
    """A tiny scene's data module, its training windows and an untrained module (seeded)."""
    cfg = compose_config("run", ["scale=tiny", f"data={scene}", f"model={model}", f"paths.data_dir={data_dir}",
                                 "paths.output_dir=/unused", *overrides])
    window = int(cfg.model.window)
    dm = TrajectoryDataModule(cfg.data, cfg.paths.data_dir, window, 1, 4, ["test"])
    dm.prepare_data()
    dm.setup()
    torch.manual_seed(0)
    module = build_module(cfg, dm)
    module.attach(dm.graph, dm.statistics)
    return dm, module, WindowDataset(dm.trajectories("train"), window, 5)


def channel_names(module, group: str) -> list[str]:
    spec = graph_module(module.hparams.scene)
    table = {"edge": spec.EDGE_FEATURES, "globals": spec.GLOBAL_FEATURES}.get(group, spec.NODE_FEATURES)
    return [f"{name}[{k}]" for name in module.features[group] for k in range(table[name])]


@pytest.mark.parametrize("scene", SCENES)
@pytest.mark.parametrize("model", MODELS)
def test_every_input_feature_reaches_the_loss(data_dir, scene, model):
    dm, module, windows = tiny_module(data_dir, scene, model)
    batch = next(iter(torch.utils.data.DataLoader(windows, batch_size=4)))
    d = batch["displacement"]
    inputs, targets, _ = module._window(batch, d, d[:, 3:])
    leaves = {group: getattr(inputs, group).detach().clone().requires_grad_() for group in GROUPS}
    x = StepInputs(leaves["node"], leaves["force"], leaves["edge"], leaves["globals"], inputs.edges)
    out, _ = module.unroll(x, module.initial_hidden(batch.get("internal_force_start"), d.shape[0]))
    ((out[..., :3] - targets["acceleration"]) ** 2)[..., ~dm.graph.fixed].mean().backward()
    for group, leaf in leaves.items():
        if not leaf.shape[-1]:  # a group the model does not use on this scene
            continue
        per_channel = leaf.grad.abs().reshape(-1, leaf.shape[-1]).sum(0)
        dead = [name for name, g in zip(channel_names(module, group), per_channel) if g == 0]
        assert not dead, f"{model} on {scene}: no gradient reaches the {group} inputs {dead}"


@pytest.mark.parametrize("scene", SCENES)
@pytest.mark.parametrize("model", MODELS)
def test_the_velocity_survives_the_inputs_standardisation(data_dir, scene, model):
    """The node velocity (d(n) - d(n-1)) / dt, which the dynamics need, is a linear function
    of the standardised float32 inputs a model sees, to 1e-3 of its size on every test
    trajectory, however small its motion: whether the inputs hold it directly or as a
    difference of displacements (or a velocity and an acceleration one step back), and in
    units of each graph's amplitude where the model scales its rates by it."""
    dm, module, _ = tiny_module(data_dir, scene, model)
    test = dm.trajectories("test")
    d = test.displacement
    history = torch.stack([d[:, :-2], d[:, 1:-1], d[:, 2:]], dim=2)
    loads = None if test.external_force is None else test.external_force[:, 2:]
    inputs, amplitude = module.step_inputs(history, loads)
    x = inputs.node.double()  # what the network receives
    # in units of the graph's amplitude where the model divides its rates by it (model.amplitude)
    truth = velocity(history[:, :, 1], history[:, :, 2], dm.graph.dt) / amplitude
    free = ~dm.graph.fixed
    for k in range(truth.shape[-1]):
        rows, y = x[:, :, free[:, k]], truth[..., k][:, :, free[:, k]]
        design = torch.cat([rows.reshape(-1, rows.shape[-1]), torch.ones(rows[..., :1].numel(), 1, dtype=x.dtype)], 1)
        weights = torch.linalg.lstsq(design, y.reshape(-1, 1), driver="gelsd").solution  # SVD: nearly collinear columns
        residual = (design @ weights).reshape(y.shape) - y
        relative = residual.pow(2).mean((1, 2)).sqrt() / y.pow(2).mean((1, 2)).sqrt().clamp_min(1e-300)
        assert relative.max() < 1e-3, f"{model} on {scene}, velocity channel {k}: {relative.tolist()}"


def optimiser(module, steps: int):
    """The module's own Adam and learning-rate schedule (``configure_optimizers``) for a
    run of ``steps`` steps, outside a Trainer."""
    module._trainer = SimpleNamespace(max_steps=steps)
    chosen = module.configure_optimizers()
    return chosen["optimizer"], chosen["lr_scheduler"]["scheduler"]


def test_the_learning_rate_is_held_then_decays_exponentially_to_its_end(data_dir):
    _, module, _ = tiny_module(data_dir, "elastic_beam", "baseline1", "train.lr_start=1e-3", "train.lr_end=1e-5",
                               "train.lr_hold=0.6")
    opt, schedule = optimiser(module, 100)
    rates = []
    for _ in range(100):
        rates.append(opt.param_groups[0]["lr"])
        opt.step()
        schedule.step()
    assert rates[0] == rates[60] == pytest.approx(1e-3)
    assert rates[80] == pytest.approx(1e-4)  # halfway through the decay: the geometric mean
    assert opt.param_groups[0]["lr"] == pytest.approx(1e-5)


def overfit(module, windows, steps: int) -> tuple[float, float]:
    """The module's optimiser on every window of one trajectory at once (no noise: the
    fit, not the robustness, is tested); the training loss before and after."""
    batch = next(iter(torch.utils.data.DataLoader(windows, batch_size=len(windows))))
    opt, decay = optimiser(module, steps)
    clean = [module.window_loss(batch, train=False)["loss"].item()]
    for _ in range(steps):
        loss = module.window_loss(batch, train=False)["loss"]
        opt.zero_grad()
        loss.backward()
        opt.step()
        decay.step()
    clean.append(module.window_loss(batch, train=False)["loss"].item())
    return clean[0], clean[-1]


def test_a_model_fits_one_trajectory_and_rolls_it_out_far_better_than_zero_acceleration(data_dir):
    """Baseline I fitted to the training trajectory that moves most drives its loss down
    100-fold, and its rollout over the scale's longest evaluation horizon is 10 x closer to
    the recorded one than zero acceleration's."""
    width = [f"model.net.{key}={OVERFIT_WIDTH}" for key in ("latent", "width")]
    dm, module, _ = tiny_module(data_dir, "elastic_beam", "baseline1", f"train.lr_start={OVERFIT_LR}", *width)
    train = dm.trajectories("train")
    k = int(train.displacement.flatten(1).std(1).argmax())
    one = train.map(lambda x: x[k : k + 1])
    first, last = overfit(module, WindowDataset(one, 1, 1), steps=OVERFIT_STEPS)
    assert last < first / 100, (first, last)
    module.eval()
    horizon = max(compose_config("run", ["scale=tiny", "data=elastic_beam"]).eval.horizons)
    pred, _ = rollout(module, one, start=2, steps=horizon)
    d = one.displacement
    truth = d[:, 3 : horizon + 3]
    zero = d[:, 2:3] + torch.arange(1, horizon + 1, dtype=d.dtype)[None, :, None, None] * (d[:, 2:3] - d[:, 1:2])
    assert rmse(pred, truth) < rmse(zero, truth) / 10, (rmse(pred, truth), rmse(zero, truth))


AMPLITUDE = ["model.features.node=[displacement,velocity,prev_velocity,prev_acceleration,node_type]",
             "model.features.edge=[mesh_edge,world_edge,edge_velocity]",
             "model.amplitude.features=[velocity,prev_velocity,prev_acceleration,external_force,edge_velocity]",
             "model.amplitude.floor=1e-6"]


@pytest.mark.parametrize("model", MODELS)
def test_amplitude_scaling_makes_the_prediction_scale_with_the_motion_and_the_loads(data_dir, model):
    """With ``model.amplitude`` on, a state whose recent motion and loads are scaled by alpha
    about the current displacement reaches the network as the same inputs, and the predicted
    acceleration is alpha times the original (the linear part of the physics, exactly); the
    loss then weighs a window by its shape, not its size."""
    dm, module, _ = tiny_module(data_dir, "plate", model, *AMPLITUDE)
    test = dm.trajectories("test")
    d, loads = test.displacement[:, 4:7], test.external_force[:, 6]
    current = d[:, 2:3]

    def predicted(module, alpha: float) -> tuple[torch.Tensor, torch.Tensor]:
        """The acceleration predicted for the state scaled by alpha, and the amplitude."""
        inputs, amplitude = module.step_inputs(current + alpha * (d - current), alpha * loads)
        raw, _ = module.net.step(inputs, module.initial_hidden(None, d.shape[0]))
        return module.split_outputs(raw, alpha * loads, amplitude)[0], amplitude

    (large, _), (small, amplitude) = predicted(module, 1.0), predicted(module, 1e-3)
    assert amplitude.min() > module.amplitude_floor, "the floor, not the motion, set the amplitude"
    torch.testing.assert_close(small, 1e-3 * large, rtol=1e-4, atol=0.0)
    # without it the same network's prediction does not scale
    _, plain, _ = tiny_module(data_dir, "plate", model, *AMPLITUDE[:2])
    assert not torch.allclose(predicted(plain, 1e-3)[0], 1e-3 * predicted(plain, 1.0)[0], rtol=1e-2)


@pytest.mark.parametrize("scene", ["plate", "cloth"])
def test_the_mesh_edge_features_are_the_ends_differences_they_name(data_dir, scene):
    """world_edge: x_j - x_i and its length at n (prev_world_edge at n-1), edge_displacement
    d_j - d_i at n, edge_velocity its rate over the last step: from the nodes, plainly."""
    from src.kinematics import velocity

    dm, _, _ = tiny_module(data_dir, scene, "piers")
    g = dm.graph
    history = dm.trajectories("test").displacement[:2, 3:6]  # (2, 3, N, 3)
    got = g.edge_features(history)
    pos = g.reference + history
    ends = lambda x: x[..., g.receivers, :] - x[..., g.senders, :]  # noqa: E731
    with_norm = lambda v: torch.cat([v, v.norm(dim=-1, keepdim=True)], -1)  # noqa: E731
    expected = {
        "world_edge": with_norm(ends(pos[:, 2])),
        "prev_world_edge": with_norm(ends(pos[:, 1])),
        "edge_displacement": ends(history[:, 2]),
        "edge_velocity": velocity(ends(history[:, 1]), ends(history[:, 2]), g.dt),
    }
    assert history.dtype == torch.float64 and ends(history[:, 2]).abs().max() > 0
    for name, value in expected.items():
        torch.testing.assert_close(got[name], value, rtol=1e-12, atol=1e-15, msg=name)


def test_the_amplitude_is_the_rms_of_the_scaled_rates_and_loads_in_training_stds(data_dir):
    """Per graph and step: the root mean square, over the nodes and the node and force
    columns ``model.amplitude.features`` names, of those inputs in training standard
    deviations (computed here the plain way, by the masks), floored."""
    dm, module, _ = tiny_module(data_dir, "plate", "piers", *AMPLITUDE[:3], "model.amplitude.floor=1e-3")
    test = dm.trajectories("test")
    history = torch.stack([test.displacement[:, n - 2 : n + 1] for n in (4, 9)], 1)  # (R, 2 steps, 3, N, D)
    loads = torch.stack([test.external_force[:, n] for n in (4, 9)], 1)
    _, amplitude = module.step_inputs(history, loads)
    g = module.graph
    named = g.node_features(history, loads)
    columns = []
    for group in ("node", "force"):
        raw = torch.cat([named[n] for n in module.features[group]], -1)
        mask = getattr(module, f"scaled_{group}")
        columns.append(raw[..., mask] / module.norm[group].std[mask])
    expected = torch.cat(columns, -1).square().mean((-2, -1), keepdim=True).sqrt().clamp_min(1e-3)
    assert amplitude.shape == (history.shape[0], 2, 1, 1) and (expected > 1e-3).any()
    torch.testing.assert_close(amplitude, expected, rtol=1e-12, atol=0.0)


@pytest.mark.parametrize("relative", [False, True])
def test_relative_training_noise_grows_with_the_windows_motion(data_dir, relative):
    """``model.noise.relative``: a window whose motion is scaled by alpha about its current
    state gets alpha times the noise (the same draw), so that amplitude-scaled inputs see
    the same noise at every load; without it every window gets the same noise."""
    _, module, windows = tiny_module(data_dir, "plate", "piers", f"model.noise.relative={str(relative).lower()}")
    d = torch.utils.data.default_collate([windows[3]])["displacement"]
    alpha, current = 30.0, d[:, 2:3]
    scaled = current + alpha * (d - current)

    def noise(d: torch.Tensor) -> torch.Tensor:
        torch.manual_seed(1)
        noisy, _ = module._add_noise(d, d[:, 3:])
        return noisy - d

    assert noise(d).abs().max() > 0
    torch.testing.assert_close(noise(scaled), (alpha if relative else 1.0) * noise(d), rtol=1e-4, atol=0.0)


def test_amplitude_scaling_refuses_features_the_model_does_not_see(data_dir):
    with pytest.raises(ConfigError, match="model.amplitude.features names \\['wind'\\]"):
        tiny_module(data_dir, "plate", "baseline1", *AMPLITUDE[:2], "model.amplitude.features=[velocity,wind]")



def test_the_free_running_loss_is_the_rollouts_own_error(data_dir):
    """The window's free-running steps are a rollout from the state before them: their loss
    is the squared error of the states the rollout reaches, in standardised accelerations
    (an error e of a state is e / dt^2 of the acceleration that made it). Feeding them
    the recorded states instead would make it the one-step error."""
    steps, start = 3, 6
    dm, module, _ = tiny_module(data_dir, "elastic_beam", "baseline1", f"model.window={steps + 1}",
                                f"model.free_running.steps={steps}")
    test = dm.trajectories("test")
    windows = WindowDataset(test, steps + 1, 1)
    rows = [windows.index.index((i, start)) for i in range(test.displacement.shape[0])]
    batch = torch.utils.data.default_collate([windows[k] for k in rows])
    with torch.no_grad():
        got = module.window_loss(batch, train=False)["free_running"]
    # one teacher-forced step predicts start+1; the rollout goes on from start-1 .. start+1
    pred, _ = rollout(module, test, start=start + 1, steps=steps)
    truth = test.displacement[:, start + 2 : start + 2 + steps]
    g, std = module.graph, module.norm["acceleration"].std
    error = ((pred - truth) / (g.dt**2 * std)) ** 2
    torch.testing.assert_close(got.double(), error[..., ~g.fixed].mean().double(), rtol=1e-4, atol=0.0)


@pytest.mark.parametrize("power", [0, 2])
def test_the_amplitude_loss_power_weighs_a_window_by_its_size_or_not(data_dir, power):
    """With amplitude scaling a window and its copy scaled about the current state reach
    the network alike. ``loss_power`` 0: scaling one window of a batch by alpha leaves the
    loss as it was; 2: the loss is weighed as in physical units, so that window's share of
    it grows by alpha^2."""
    dm, module, windows = tiny_module(data_dir, "plate", "baseline1", *AMPLITUDE, f"model.amplitude.loss_power={power}")
    batch = torch.utils.data.default_collate([windows[0], windows[7]])

    def loss(batch, rows=slice(None)) -> float:
        with torch.no_grad():
            return module.window_loss({k: v[rows] for k, v in batch.items()}, train=False)["acceleration"].item()

    def scaled(batch, alpha: float) -> dict[str, torch.Tensor]:
        """The second window's motion and loads scaled by alpha about its current state."""
        out = {k: v.clone() for k, v in batch.items()}
        d, current = out["displacement"][1], out["displacement"][1, 2:3].clone()
        out["displacement"][1] = current + alpha * (d - current)
        out["external_force"][1] *= alpha
        return out

    alpha = 30.0
    first, second = loss(batch, slice(0, 1)), loss(batch, slice(1, 2))
    expected = (first + alpha**power * second) / 2
    assert loss(scaled(batch, alpha)) == pytest.approx(expected, rel=1e-4)
    assert loss(batch, slice(0, 1)) != pytest.approx(loss(batch, slice(1, 2)), rel=1e-2)  # the windows differ


class _ZeroDecoder(L.Callback):
    """Puts other weights in place for validation and back afterwards, as a weight-averaging
    callback does (Lightning's WeightAveraging swaps at the epoch's start and end)."""

    def on_validation_epoch_start(self, trainer, module) -> None:
        self.kept = {k: v.clone() for k, v in module.net.state_dict().items()}
        for p in module.net.parameters():
            p.data.zero_()

    def on_validation_epoch_end(self, trainer, module) -> None:
        module.net.load_state_dict(self.kept)


def validated(dm, module, callbacks=()) -> dict[str, float]:
    trainer = L.Trainer(logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, callbacks=list(callbacks), limit_val_batches=1)
    return trainer.validate(module, datamodule=dm, verbose=False)[0]


def test_validation_scores_the_weights_a_callback_puts_in_place(data_dir):
    """The validation rollout (what picks the best checkpoint) runs on the weights that the
    callbacks validate, not on those they swap back before the module's own epoch end."""
    dm, module, _ = tiny_module(data_dir, "elastic_beam", "baseline1")
    swapped = validated(dm, module, [_ZeroDecoder()])
    for p in module.net.parameters():
        p.data.zero_()
    zeroed = validated(dm, module)
    assert swapped["val/rollout_rmse"] == pytest.approx(zeroed["val/rollout_rmse"], rel=1e-6)
    assert swapped["val/loss"] == pytest.approx(zeroed["val/loss"], rel=1e-6)


def test_validation_rolls_out_from_every_start_the_test_scores(data_dir):
    """The checkpoint criterion is the rollout RMSE over train.val_horizon steps from each of
    train.val_starts (by default eval.starts) of every validation trajectory, not from the
    first start alone."""
    dm, module, _ = tiny_module(data_dir, "elastic_beam", "baseline1")
    starts, horizon = list(module.hparams.val_starts), module.hparams.val_horizon
    assert len(starts) > 1  # the tiny beam's eval.starts
    windows = dm.trajectories("valid").windows(starts, horizon)
    pred, _ = rollout(module, windows, start=FIRST_START, steps=horizon)
    expected = rmse(pred, windows.displacement[:, 3:])
    assert validated(dm, module)["val/rollout_rmse"] == pytest.approx(expected, rel=1e-5)
    module.hparams.val_starts = starts[:1]
    assert validated(dm, module)["val/rollout_rmse"] != pytest.approx(expected, rel=1e-2)


@pytest.mark.parametrize("scene", SCENES)
def test_the_validation_one_step_error_is_the_teacher_forced_steps_of_the_split(data_dir, scene):
    """val/one_step_rmse (and its ratio to zero acceleration's, what time to quality reads)
    comes from the validation loss's own steps: for one-step windows over every step of the
    validation split it is the one-step RMSE a separate teacher-forced pass gives."""
    dm, module, _ = tiny_module(data_dir, scene, "baseline1")
    valid = dm.trajectories("valid")
    truth = valid.displacement[:, FIRST_START + 1 :]
    expected = rmse(one_step(module, valid)[0], truth)
    zero = rmse(zero_acceleration_one_step(valid.displacement), truth)
    trainer = L.Trainer(logger=False, enable_checkpointing=False, enable_progress_bar=False, enable_model_summary=False)
    logged = trainer.validate(module, datamodule=dm, verbose=False)[0]
    assert logged["val/one_step_rmse"] == pytest.approx(expected, rel=1e-4)
    assert logged["val/one_step_vs_zero_acceleration"] == pytest.approx(expected / zero, rel=1e-4)
    assert expected != pytest.approx(zero, rel=1e-3)  # the model's error is not zero acceleration's


@pytest.mark.parametrize("model", MODELS)
def test_the_validation_loss_averages_val_steps_steps_spread_over_the_split(data_dir, model):
    dm, _, _ = tiny_module(data_dir, "elastic_beam", model)
    every = WindowDataset(dm.trajectories("valid"), dm.window, dm.window).index
    assert len(every) > 3  # the tiny split holds more than the sample below
    dm.val_steps = 3 * dm.window + dm.window // 2  # rounded down to 3 windows
    chosen = [tuple(w) for b in dm.val_dataloader() for w in b["window"].tolist()]
    assert len(chosen) == 3
    assert chosen[0] == every[0] and chosen[-1] == every[-1] and len(set(chosen)) == len(chosen)
    for value in (None, len(every) * dm.window):
        dm.val_steps = value
        assert [tuple(w) for b in dm.val_dataloader() for w in b["window"].tolist()] == every


def test_windows_are_the_trajectories_cut_at_each_start():
    displacement = torch.arange(2 * 12, dtype=torch.float64).reshape(2, 12, 1, 1)
    data = Trajectories(displacement, None, None)
    windows = data.windows([2, 5], 4)
    assert torch.equal(windows.displacement, torch.cat([displacement[:, 0:7], displacement[:, 3:10]]))
    for starts, horizon in (([1], 4), ([2, 7], 5)):
        with pytest.raises(ValueError, match="do not fit"):
            data.windows(starts, horizon)


def _study(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "docs" / "studies" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_recorded_hidden_rollout_swaps_only_the_hidden_state(data_dir):
    """docs/studies/hidden_feedback.py: fed a history that is the model's own rollout, the
    rollout with the "recorded" hidden state is the closed loop itself; on the data, a
    recurrent model's two rollouts differ (the hidden state is really replaced)."""
    study = _study("hidden_feedback")
    dm, module, _ = tiny_module(data_dir, "elastic_beam", "piers")
    test, steps = dm.trajectories("test"), 8
    closed, _ = rollout(module, test, start=FIRST_START, steps=steps)
    own = test.displacement.clone()
    own[:, FIRST_START + 1 : FIRST_START + 1 + steps] = closed
    with torch.inference_mode():
        same = study.recorded_hidden_rollout(module, dataclasses.replace(test, displacement=own), steps)
        other = study.recorded_hidden_rollout(module, test, steps)
    torch.testing.assert_close(same, closed, rtol=1e-6, atol=1e-9)
    assert (other - closed).abs().max() > 1e-6
