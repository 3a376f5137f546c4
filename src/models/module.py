"""The LightningModule every simulator trains in.

A network (Piers or Baseline I) sees standardised graph inputs one time step at a
time and predicts standardised accelerations. Training is teacher-forced over a
window (Algorithm 1, training mode): ground-truth inputs at every step, the hidden
state carried along. Baseline I trains on windows of one step, which makes this the
one-step training of GNS / MeshGraphNets. Loss (Eq. 12): c1 * MSE of accelerations
over free degrees of freedom at all window steps + c2 * MSE of the hidden state
against the element forces at the window's last step. Optionally the window's last
steps run free (``model.free_running``): fed with the model's own predictions, as in a
rollout, their loss is the rollout's own error.
"""

from __future__ import annotations

import logging
import math
import random
import time
from collections.abc import Iterable
from typing import Any

import lightning as L
import numpy as np
import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from torch import nn

from src.common.errors import ConfigError, TrainingError
from src.data.trajectories import FIRST_START, Trajectories
from src.graphs import graph_module
from src.graphs.statistics import Statistics
from src.kinematics import acceleration, integrate
from src.metrics import rmse, zero_acceleration_rollout
from src.models.graph_inputs import StepInputs
from src.models.groups import graphs_per_block, losses_in_groups
from src.models.incidence import EdgeIndex
from src.models.normalization import Normalizer
from src.models.rollout import rollout

GROUPS = ("node", "force", "edge", "globals")
log = logging.getLogger(__name__)


def frame_columns(frame: dict[str, list[int] | None], edge: list[str], sizes: dict[str, int]) -> list[int]:
    """The columns of the edge input (features ``edge``, of ``sizes`` channels each) that
    hold ``frame``'s channels: per feature, the listed ones (null: all of them)."""
    missing = [n for n in frame if n not in edge]
    if missing:
        raise ConfigError(f"model.features.frame names {missing}, which are not among model.features.edge={edge}")
    starts = dict(zip(edge, np.cumsum([0] + [sizes[n] for n in edge]).tolist()))
    columns = []
    for name, channels in frame.items():
        channels = list(range(sizes[name])) if channels is None else list(channels)
        if not all(0 <= c < sizes[name] for c in channels):
            raise ConfigError(f"model.features.frame.{name}={channels}: {name} has channels 0 to {sizes[name] - 1}")
        columns += [starts[name] + c for c in channels]
    return columns


class SimulatorModule(L.LightningModule):
    def __init__(
        self,
        scene: str,
        net: dict[str, Any],
        features: dict[str, list[str]],
        hidden_init: str,
        loss: dict[str, float],
        noise: dict[str, float],
        optimizer: dict[str, float],
        val_horizon: int,
        signature: dict[str, Any],
        val_starts: list[int] | None = None,
        nonfinite: str = "stop",
        targets: list[str] | None = None,
        loads_through_mass: bool = False,
        amplitude: dict[str, Any] | None = None,
        free_running: dict[str, Any] | None = None,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        spec = graph_module(scene)
        tables = {
            "node": spec.NODE_FEATURES,
            "force": spec.NODE_FEATURES,
            "edge": spec.EDGE_FEATURES,
            "globals": spec.GLOBAL_FEATURES,
        }
        self.features = {g: list(features.get(g) or []) for g in GROUPS}
        self.targets = list(targets or [])  # extra node outputs after the accelerations, e.g. stress
        sizes = {}
        for group in GROUPS:
            for name in self.features[group]:
                if name not in tables[group]:
                    raise ConfigError(
                        f"model.features.{group} names {name!r}, not a {group} feature of data.scene={scene} "
                        f"({', '.join(tables[group])})"
                    )
            sizes[group] = sum(tables[group][n] for n in self.features[group])
        net_cfg = OmegaConf.create(net) if not isinstance(net, DictConfig) else net
        # What the network is built for: its input groups' and its output's channels.
        self.io_sizes = {f"{g}_in": sizes[g] for g in ("node", "force", "edge")} | {"global_in": sizes["globals"]}
        self.io_sizes["out"] = spec.OUTPUT_SIZE + sum(spec.EXTRA_TARGETS[t] for t in self.targets)
        if "frame" in features:  # a network that takes them (Piers): the edge input's columns of these features
            self.io_sizes["frame"] = frame_columns(dict(features["frame"] or {}), self.features["edge"], tables["edge"])
        self.net = instantiate(net_cfg, **self.io_sizes)
        if nonfinite not in ("stop", "skip"):
            raise ConfigError(f"train.nonfinite={nonfinite!r} is unknown; expected stop or skip")
        if hidden_init not in ("physical", "zero"):
            raise ConfigError(f"model.hidden_init={hidden_init!r} is unknown; expected physical or zero")
        if 0 < self.net.hidden_size < spec.HIDDEN_SIZE:
            raise ConfigError(
                f"model.net.hidden_size={self.net.hidden_size} is smaller than data.scene={scene}'s physical "
                f"hidden state ({spec.HIDDEN_SIZE} channels)"
            )
        self._scaled_columns(tables, amplitude)
        self.free_steps = int((free_running or {}).get("steps", 0))
        self._per_step = {"external_force", *self.targets}  # batch entries with a window-step axis
        self.norm = nn.ModuleDict({g: Normalizer(sizes[g]) for g in GROUPS})
        self.norm["acceleration"] = Normalizer(spec.OUTPUT_SIZE)
        self.norm["hidden"] = Normalizer(spec.HIDDEN_SIZE)
        for name in self.targets:
            self.norm[name] = Normalizer(spec.EXTRA_TARGETS[name])
        # Training noise std per degree of freedom: noise.std x the std of one step's
        # displacement change in the training data.
        self.register_buffer("noise_scale", torch.zeros(spec.OUTPUT_SIZE, dtype=torch.float64))
        self._graph = None  # set by attach or by loading a checkpoint
        self.train_seconds = 0.0  # wall time of training, summed over resumed segments
        self._segment_start: float | None = None

    def _scaled_columns(self, tables: dict[str, dict[str, int]], amplitude: dict[str, Any] | None) -> None:
        """Masks of the standardised input columns that ``model.amplitude`` divides by each
        graph's own amplitude (none when it is off)."""
        names = list((amplitude or {}).get("features") or [])
        chosen = {n for g in GROUPS for n in self.features[g]}
        unknown = [n for n in names if n not in chosen]
        if unknown:
            raise ConfigError(f"model.amplitude.features names {unknown}, which are not among the model's features")
        if names and not any(n in names for g in ("node", "force") for n in self.features[g]):
            raise ConfigError("model.amplitude.features needs a node or force feature to measure the amplitude by")
        if names and not float(amplitude.get("floor", 0)) > 0:
            raise ConfigError(f"model.amplitude.floor={amplitude.get('floor')} must be positive")
        self.amplitude_floor = float(amplitude["floor"]) if names else 0.0
        self.amplitude_power = float(amplitude.get("loss_power", 0.0)) if names else 0.0
        for group in ("node", "force", "edge"):
            mask = [n in names for n in self.features[group] for _ in range(tables[group][n])]
            self.register_buffer(f"scaled_{group}", torch.tensor(mask, dtype=torch.bool), persistent=False)
        # the node and force columns that measure the amplitude, counted once (no sync per step)
        self.amplitude_columns = int(self.scaled_node.sum() + self.scaled_force.sum())

    # --- data -> standardised inputs -------------------------------------------------

    @property
    def graph(self):
        """The scene's graph on the module's device (it follows the module's moves:
        Lightning's, DDP's and the benchmarks' ``.to(device)`` alike)."""
        if self._graph is not None and self._graph.device != self.noise_scale.device:
            self._place(self._graph)
        return self._graph

    @property
    def edges(self) -> EdgeIndex | None:
        return self._edges if self.graph is not None else None

    def _place(self, graph) -> None:
        # The graph is no buffer: the data module shares it, and the checkpoint stores it
        # whole (on_save_checkpoint), so a loaded module rolls out without being given one.
        self._graph = graph.to(self.noise_scale.device)
        self._edges = EdgeIndex(self._graph.senders, self._graph.receivers, self._graph.n_nodes)

    def attach(self, graph, statistics: Statistics | None = None) -> None:
        """Give the module its scene's graph (a copy on the module's device), and fit the
        normalisers when training starts from scratch (a checkpoint brings its own statistics)."""
        self._place(graph)
        if statistics is None:
            return
        for group in GROUPS:
            names = self.features[group]
            if names:
                self.norm[group].fit(
                    torch.cat([statistics[n][0] for n in names]), torch.cat([statistics[n][1] for n in names])
                )
        if self.hparams.loads_through_mass and "acceleration_less_loads" not in statistics:
            raise ConfigError("model.loads_through_mass=true needs a scene with loads and recorded masses")
        self.norm["acceleration"].fit(*statistics["acceleration_less_loads" if self.hparams.loads_through_mass
                                                    else "acceleration"])
        self.noise_scale.copy_(self.hparams.noise["std"] * statistics["velocity"][1] * graph.dt)
        self.norm["hidden"].fit(*statistics["hidden"])
        for name in self.targets:
            self.norm[name].fit(*statistics[name])

    def step_inputs(self, history: torch.Tensor, force: torch.Tensor | None) -> tuple[StepInputs, torch.Tensor]:
        """``history (..., 3, N, D)`` (steps n-2, n-1, n) and loads ``(..., N, D)`` -> the
        network's inputs and each graph's amplitude ``(..., 1, 1)`` (ones unless
        ``model.amplitude`` is on), by which the network's acceleration output is scaled."""
        g = self.graph
        lead = history.shape[:-3]
        named = {
            "node": g.node_features(history, force, {*self.features["node"], *self.features["force"]}),
            "edge": g.edge_features(history, self.features["edge"]),
            "globals": g.global_features(lead, history.dtype),
        }
        named["force"] = named["node"]

        items = {"node": g.n_nodes, "force": g.n_nodes, "edge": g.n_edges}

        def gather(group: str) -> torch.Tensor:
            names = self.features[group]
            if names:
                missing = [n for n in names if n not in named[group]]
                if missing:
                    raise ConfigError(f"model.features.{group} asks for {missing}, which these data do not record")
                return torch.cat([named[group][n] for n in names], -1)
            # an empty group still has its batch and item axes
            return history.new_zeros(*lead, *([items[group]] if group in items else []), 0)

        raw = {group: gather(group) for group in GROUPS}
        amplitude = history.new_ones(*lead, 1, 1)
        if self.amplitude_floor:
            # Reversible instance normalisation, per graph and step: the RMS of its rates and
            # loads in training standard deviations. Near-linear dynamics scale with it, so
            # the network sees every load level alike and the loss weighs every window alike.
            # The mean square over the scaled columns as products with weights mask / std^2,
            # and the scaling as one product: boolean indexing and where's cost 4 x the time.
            scaled = {group: getattr(self, f"scaled_{group}") for group in ("node", "force", "edge")}
            weights = {k: scaled[k] / self.norm[k].std.square() for k in ("node", "force")}
            square = sum((raw[k].square() @ weights[k].to(raw[k].dtype)).sum(-1) for k in weights)
            amplitude = (square / (raw["node"].shape[-2] * self.amplitude_columns)).sqrt()[..., None, None]
            amplitude = amplitude.clamp_min(self.amplitude_floor)
            for group, mask in scaled.items():
                raw[group] = raw[group] * torch.where(mask, 1 / amplitude, 1.0)
        normed = {g: self.norm[g](x) if x.shape[-1] else x.float() for g, x in raw.items()}
        return StepInputs(normed["node"], normed["force"], normed["edge"], normed["globals"], self.edges), amplitude

    def initial_hidden(self, internal_force: torch.Tensor | None, batch: int) -> torch.Tensor:
        """The hidden state before the first step: the scene's physical state (Eq. 7 on
        beams, mesh-space edges on meshes), standardised; where the GRU's hidden state is
        wider than that, the extra channels start at zero. Zeros for Baseline II."""
        size = self.net.hidden_size
        zeros = torch.zeros(batch, self.graph.n_edges, size, device=self.device)
        if not size or self.hparams.hidden_init == "zero":
            return zeros
        physical = self.norm["hidden"](self.graph.physical_hidden(internal_force, torch.Size([batch])))
        zeros[..., : physical.shape[-1]] = physical
        return zeros

    def unroll(self, inputs: StepInputs, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Standardised outputs ``(B, W, N, D + extra targets)`` for teacher-forced
        inputs with a time axis, and the hidden state after the last step."""
        return self.net.unroll(inputs, hidden)

    def split_outputs(
        self, out: torch.Tensor, force: torch.Tensor | None, amplitude: torch.Tensor
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Standardised outputs, the step's loads and the graphs' amplitudes (``step_inputs``)
        -> physical accelerations (with the loads' own, M^-1 F, where the model learns only
        the rest) and extra targets."""
        spec_out = self.norm["acceleration"].mean.shape[0]
        accel = self.norm["acceleration"].inverse(out[..., :spec_out]) * amplitude
        if self.hparams.loads_through_mass:
            accel = accel + self.graph.load_acceleration(force)
        extras, first = {}, spec_out
        for name in self.targets:
            size = self.norm[name].mean.shape[0]
            extras[name] = self.norm[name].inverse(out[..., first : first + size])
            first += size
        return accel, extras

    # --- training ---------------------------------------------------------------------

    def window_loss(self, batch: dict[str, torch.Tensor], train: bool) -> dict[str, torch.Tensor]:
        """The batch's losses, its noise drawn for the whole batch; on the CPU in groups of
        windows whose activations stay within the blocks glibc reuses (``losses_in_groups``)."""
        d = batch["displacement"]
        w = d.shape[1] - 3
        following = d[:, 3 : w + 3]  # the recorded states the window steps reach
        if train and self.hparams.noise["std"] > 0:
            d, following = self._add_noise(d, following)
        total, group = d.shape[0], graphs_per_block(self, w)
        if total <= group:
            return self._losses(batch, d, following, one_step=not train)

        def losses_of(rows: slice) -> dict[str, torch.Tensor]:
            return self._losses({k: v[rows] for k, v in batch.items()}, d[rows], following[rows], one_step=not train)

        return losses_in_groups(losses_of, total, group, [p for p in self.parameters() if p.requires_grad])

    def _window(
        self, batch: dict[str, torch.Tensor], d: torch.Tensor, following: torch.Tensor
    ) -> tuple[StepInputs, dict[str, torch.Tensor], torch.Tensor]:
        """The standardised inputs of every step of windows of (noisy) displacements ``d``,
        the standardised targets of each, by name (the accelerations that reach the states
        ``following``, then any extra node targets), and each step's amplitude."""
        w = following.shape[1]
        history = torch.stack([d[:, 0:w], d[:, 1 : w + 1], d[:, 2 : w + 2]], dim=2)
        accel = acceleration(d[:, 1 : w + 1], d[:, 2 : w + 2], following, self.graph.dt)
        if self.hparams.loads_through_mass:  # the network learns what the loads alone do not explain
            accel = accel - self.graph.load_acceleration(batch["external_force"])
        inputs, amplitude = self.step_inputs(history, batch.get("external_force"))
        targets = {"acceleration": self.norm["acceleration"](accel / amplitude)}
        targets |= {name: self.norm[name](batch[name]) for name in self.targets}
        return inputs, targets, amplitude

    def _losses(
        self, batch: dict[str, torch.Tensor], d: torch.Tensor, following: torch.Tensor, one_step: bool = False
    ) -> dict[str, torch.Tensor]:
        """Eq. 12 on windows of (noisy) displacements ``d`` and the states they reach: the
        window's first steps teacher-forced, its last ``free_running.steps`` fed with the
        model's own predictions. With ``one_step``, also the mean squares of the
        teacher-forced steps' displacement errors, the model's and zero acceleration's
        (``one_step_sq``, ``zero_acceleration_sq``: every entry, fixed ones at zero, as
        ``src.metrics.rmse`` counts them)."""
        g = self.graph
        forced = following.shape[1] - self.free_steps
        if self.free_steps:  # the teacher-forced steps' share of the per-step entries
            batch_forced = {k: v[:, :forced] if k in self._per_step else v for k, v in batch.items()}
        else:
            batch_forced = batch
        inputs, targets, amplitude = self._window(batch_forced, d[:, : forced + 3], following[:, :forced])
        hidden = self.initial_hidden(batch.get("internal_force_start"), d.shape[0])
        out, hidden = self.unroll(inputs, hidden)
        outputs = dict(zip(targets, out.split([t.shape[-1] for t in targets.values()], dim=-1)))
        free = ~g.fixed
        # amplitude^p weighs the windows back towards their physical size (p = 2: as unscaled;
        # the amplitude is in training standard deviations, so its square is ~1 on average).
        # Not over the batch's mean: a batch run in groups (losses_in_groups) must weigh alike.
        error = (outputs["acceleration"] - targets["acceleration"]) ** 2
        if self.amplitude_power:
            error = error * amplitude.pow(self.amplitude_power)
        losses = {"acceleration": error[..., free].mean()}
        weights = self.hparams.loss
        total = weights["acc_weight"] * losses["acceleration"]
        for name in self.targets:
            losses[name] = ((outputs[name] - targets[name]) ** 2).mean()
            total = total + weights[f"{name}_weight"] * losses[name]
        if self.free_steps:
            losses["free_running"], hidden = self._free_running(batch, d[:, forced : forced + 3], following, hidden)
            total = total + self.hparams.free_running["weight"] * losses["free_running"]
        if weights["force_weight"] > 0 and g.edge_forces:
            target_force = self.norm["hidden"](g.physical_hidden(batch["internal_force_end"]))
            losses["force"] = ((hidden[..., : target_force.shape[-1]] - target_force) ** 2).mean()
            total = total + weights["force_weight"] * losses["force"]
        losses["loss"] = total
        if one_step:  # d(n+1) - truth = dt^2 (a - a_true); zero acceleration's error is dt^2 a_true
            accel, _ = self.split_outputs(out, batch_forced.get("external_force"), amplitude)
            true = acceleration(d[:, 1 : forced + 1], d[:, 2 : forced + 2], following[:, :forced], g.dt)
            step = g.dt * g.dt
            for name, error in (("one_step_sq", accel - true), ("zero_acceleration_sq", true)):
                losses[name] = (step * error.double()).masked_fill(g.fixed, 0.0).pow(2).mean()
        return losses

    def _free_running(
        self, batch: dict[str, torch.Tensor], history: torch.Tensor, following: torch.Tensor, hidden: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The loss of the window's last steps run as in a rollout from ``history`` (the
        three states before the first of them) and ``hidden``: each step's input is the
        state the previous step predicted, with the gradient through it, and its target
        the acceleration that brings that state onto the recorded next one, so the loss
        is the rollout's own error. The mean over steps, and the hidden state after them."""
        g, first = self.graph, following.shape[1] - self.free_steps
        spec_out = self.norm["acceleration"].mean.shape[0]
        terms = []
        for j in range(first, following.shape[1]):
            loads = batch["external_force"][:, j] if "external_force" in batch else None
            inputs, amplitude = self.step_inputs(history, loads)
            raw, hidden = self.net.step(inputs, hidden)
            target = acceleration(history[:, 1], history[:, 2], following[:, j], g.dt)
            if self.hparams.loads_through_mass:
                target = target - g.load_acceleration(loads)
            error = (raw[..., :spec_out] - self.norm["acceleration"](target / amplitude)) ** 2
            terms.append(error[..., ~g.fixed].mean())
            accel, _ = self.split_outputs(raw, loads, amplitude)
            reached = torch.where(g.fixed, following[:, j], integrate(history[:, 1], history[:, 2], accel, g.dt))
            history = torch.stack([history[:, 1], history[:, 2], reached], dim=1)
        return torch.stack(terms).mean(), hidden

    @torch.no_grad()
    def fit_closed_form(self, windows: Iterable[dict[str, torch.Tensor]]) -> None:
        """Solve a network that is fitted rather than trained (``net.closed_form``: the
        linear oracle) on ``windows`` (batches of one-step windows), with the targets and
        the free degrees of freedom the loss uses."""

        def rows():
            for batch in windows:
                d = batch["displacement"]
                inputs, targets, _ = self._window(batch, d, d[:, 3:])
                masks = [(~self.graph.fixed).expand_as(targets["acceleration"])]
                masks += [torch.ones_like(targets[name]) for name in self.targets]
                yield self.net.features(inputs), torch.cat(list(targets.values()), -1), torch.cat(masks, -1)

        self.net.fit(rows())

    def _add_noise(self, d: torch.Tensor, following: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Training noise as in GNS / MeshGraphNets: Gaussian noise, fresh every batch, on
        every state the model treats as current (steps s .. s+W-1 of the window, free
        degrees of freedom), and each step's target moved by (1 - gamma) of its noise, so
        the model learns to pull a noisy state back towards the data. For one-step
        windows this is MeshGraphNets' scheme exactly."""
        g = self.graph
        w = following.shape[1]
        scale = self.noise_scale.to(d.dtype)
        if self.hparams.noise.get("relative", False):  # absent from the checkpoints made before the key
            # in proportion to each window's own motion (its RMS step in training standard
            # deviations): amplitude-scaled inputs then see the same noise at every load
            unit = (scale / self.hparams.noise["std"]).clamp_min(torch.finfo(d.dtype).tiny)
            steps = (d[:, 1:] - d[:, :-1]) / unit
            scale = scale * steps.masked_fill(g.fixed, 0.0).square().mean((1, 2, 3), keepdim=True).sqrt()
        eps = torch.randn_like(d[:, 2 : w + 2]) * scale * (~g.fixed)
        noisy = d.clone()
        noisy[:, 2 : w + 2] += eps
        return noisy, following + (1.0 - self.hparams.noise["gamma"]) * eps

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor | None:
        losses = self.window_loss(batch, train=True)
        if not torch.isfinite(losses["loss"]):
            if self._nonfinite("loss", batch, batch_idx):
                return None  # Lightning skips backward and the optimiser step
        for name, value in losses.items():  # train/loss, and its terms as train/loss_<term>
            key = "train/loss" if name == "loss" else f"train/loss_{name}"
            self.log(key, value, prog_bar=name == "loss", batch_size=batch["displacement"].shape[0])
        return losses["loss"]

    def on_before_optimizer_step(self, optimizer) -> None:
        grads = [p.grad for p in self.parameters() if p.grad is not None]
        if grads:  # before clipping (trainer.gradient_clip_val): what the loss asked for
            self.log("train/grad_norm", torch.linalg.vector_norm(torch.stack([g.norm() for g in grads])))
        if grads and not all(torch.isfinite(g).all() for g in grads):
            self._nonfinite("gradient", self._last_batch, self.trainer.fit_loop.epoch_loop.batch_idx)
            for p in self.parameters():
                p.grad = None  # Adam leaves parameters without gradients untouched

    def on_train_batch_start(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        self._last_batch = batch

    def _nonfinite(self, what: str, batch: dict[str, torch.Tensor], batch_idx: int) -> bool:
        """Stop the run (default) or skip the batch; never train on into a NaN model."""
        windows = batch["window"][:4].tolist()
        message = (
            f"non-finite {what} at training step {self.global_step} (batch {batch_idx}; windows "
            f"(trajectory, start) {windows}{' ...' if len(batch['window']) > 4 else ''})"
        )
        if self.hparams.nonfinite == "stop":
            raise TrainingError(f"{message}; the last good checkpoint is kept (train.nonfinite=skip skips them)")
        log.warning(f"skipped: {message}")
        return True

    def on_fit_start(self) -> None:
        self._validation_windows()  # a validation that cannot run is refused before training, not after
        self._segment_start = time.perf_counter()

    def on_fit_end(self) -> None:
        self.train_seconds = self._elapsed()

    def _elapsed(self) -> float:
        return self.train_seconds + (time.perf_counter() - self._segment_start if self._segment_start else 0.0)

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        # The graph, so that the checkpoint alone rolls out; random states and elapsed
        # time, so that a resumed run continues exactly. Stored as tensors and plain
        # numbers: checkpoints load with weights_only=True.
        checkpoint["graph"] = self._graph.to("cpu").state()
        kind, keys, pos, has_gauss, gauss = np.random.get_state()
        version, internal, gauss_next = random.getstate()
        checkpoint["resume"] = {
            "train_seconds": self._elapsed(),
            "torch_rng": torch.get_rng_state(),
            "numpy_rng": [torch.from_numpy(keys.astype(np.int64)), int(pos), int(has_gauss), float(gauss)],
            "python_rng": [int(version), torch.tensor(internal, dtype=torch.int64), gauss_next],
        }

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        self._place(graph_module(self.hparams.scene).GRAPH.from_state(checkpoint["graph"]))
        state = checkpoint.get("resume")
        if state is None:
            return
        self.train_seconds = state["train_seconds"]
        torch.set_rng_state(state["torch_rng"])
        keys, pos, has_gauss, gauss = state["numpy_rng"]
        np.random.set_state(("MT19937", keys.numpy().astype(np.uint32), pos, has_gauss, gauss))
        version, internal, gauss_next = state["python_rng"]
        random.setstate((version, tuple(internal.tolist()), gauss_next))

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        losses = self.window_loss(batch, train=False)
        size = batch["displacement"].shape[0]
        # Under DDP every process validates on the whole split: sync_dist only averages equals.
        self.log("val/loss", losses["loss"], batch_size=size, sync_dist=True)
        for name in self._one_step_sums:
            self._one_step_sums[name] += float(losses[name]) * size
        self._one_step_sums_count += size

    def on_validation_epoch_start(self) -> None:
        """Rollout RMSE over ``val_horizon`` steps from each of ``val_starts`` (by default the
        test's starts) in every validation trajectory: what picks the best checkpoint, so it
        samples the states the test scores, not only each trajectory's quiet beginning. At the
        epoch's start, after the callbacks' own (the weights a weight-averaging callback
        validates are in place until the callbacks' epoch end, which comes before ours)."""
        windows = self._validation_windows()
        truth = windows.displacement[:, 3:]
        pred, _ = rollout(self, windows, start=FIRST_START, steps=truth.shape[1])
        error = rmse(pred, truth)
        self.log("val/rollout_rmse", error, sync_dist=True)
        reference = rmse(zero_acceleration_rollout(windows.displacement, FIRST_START, truth.shape[1]), truth)
        self._rollout_stable = error < reference  # false for a NaN error too
        self._one_step_sums = {"one_step_sq": 0.0, "zero_acceleration_sq": 0.0}
        self._one_step_sums_count = 0

    def on_validation_epoch_end(self) -> None:
        """The one-step RMSE of the validation loss's teacher-forced steps beside zero
        acceleration's (how far training has got), from the validation steps' own
        predictions: no second pass over the split. ``val/stable_one_step_rmse`` is the
        same RMSE where this validation's rollouts stay finite and below zero
        acceleration's error, infinite elsewhere: a checkpoint criterion that asks for
        both (the plate's, docs/learning_study.md)."""
        if not self._one_step_sums_count:
            return
        one, zero = (math.sqrt(v / self._one_step_sums_count) for v in self._one_step_sums.values())
        self.log("val/one_step_rmse", one, sync_dist=True)
        self.log("val/one_step_vs_zero_acceleration", one / zero, sync_dist=True)
        self.log("val/stable_one_step_rmse", one if self._rollout_stable else math.inf, sync_dist=True)

    def _validation_windows(self) -> Trajectories:
        """The validation trajectories cut at ``val_starts``, ``val_horizon`` steps long or as
        long as the trajectories allow."""
        data = self.trainer.datamodule.trajectories("valid")
        starts = self.hparams.val_starts or [FIRST_START]  # checkpoints from before val_starts
        steps = min(self.hparams.val_horizon, data.steps - 1 - max(starts))
        if steps < 1:
            raise ConfigError(f"train.val_starts={starts} leave no step to roll out in validation trajectories "
                              f"of {data.steps} steps")
        return data.windows(starts, steps)

    def configure_optimizers(self):
        opt = self.hparams.optimizer
        adam = torch.optim.Adam(self.parameters(), lr=opt["lr_start"])
        total = max(int(self.trainer.max_steps), 1)
        ratio = opt["lr_end"] / opt["lr_start"]
        # lr_start over the first lr_hold of the run, then exponential decay to lr_end (paper
        # Sec. 4 decays from the first step, lr_hold 0: at a CPU budget of ~1000 steps that
        # leaves most of the run at rates too small to make progress).
        hold = int(opt["lr_hold"] * total)
        schedule = torch.optim.lr_scheduler.LambdaLR(
            adam, lambda step: ratio ** min(max(step - hold, 0) / max(total - hold, 1), 1.0))
        return {"optimizer": adam, "lr_scheduler": {"scheduler": schedule, "interval": "step"}}
