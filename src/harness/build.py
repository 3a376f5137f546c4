"""A composed run config -> what it runs: the checks it must pass before any data are
read, and the simulator module it builds. The one place that turns a config into a model,
for training (src.run), the benchmarks (src.bench) and the tests alike."""

from __future__ import annotations

import hashlib
from typing import Any

from omegaconf import DictConfig, OmegaConf

from src.common.checks import non_negative, non_negative_value, positive, within
from src.common.errors import ConfigError, UndefinedCombination
from src.data.datamodule import TrajectoryDataModule
from src.evaluate import check_eval, check_horizons
from src.models.module import SimulatorModule


def check_combination(cfg: DictConfig) -> None:
    """Refuse model / ablation / scene combinations the paper does not define."""
    ablation = cfg.ablation
    if ablation.applies_to is not None and cfg.model.name not in ablation.applies_to:
        raise UndefinedCombination(
            f"ablation={ablation.name} modifies {', '.join(ablation.applies_to)}; "
            f"model={cfg.model.name} has no edge hidden state or force loss to ablate"
        )
    if ablation.needs_edge_forces and not cfg.data.edge_forces:
        raise UndefinedCombination(
            f"ablation={ablation.name} ({ablation.label}) removes the internal-force loss, "
            f"but data={cfg.data.name} has no internal forces along edges, so it is not defined there"
        )


def check_values(cfg: DictConfig) -> None:
    """Refuse the run's own values (seed, threads, training budget, evaluation) before any
    data are read, rather than after training, or inside Lightning or torch, in many lines."""
    non_negative_value(cfg.seed, "seed", integer=True)
    if cfg.threads is not None:
        non_negative_value(cfg.threads, "threads", integer=True)  # 0 or null: torch's default
    for key in ("max_steps", "val_every", "log_every", "stride", "val_horizon"):
        positive(cfg.train, key, "train", integer=True)
    for key in ("lr_start", "lr_end"):
        positive(cfg.train, key, "train")
    non_negative(cfg.train, "gradient_clip", "train")
    within(cfg.train, "lr_hold", "train", 1.0)
    check_model(cfg.model)
    steps = OmegaConf.select(cfg, "data.steps", throw_on_missing=False)  # null: a file's own length (flag_simple)
    if isinstance(steps, int):
        check_horizons(cfg.eval, steps)
    else:
        check_eval(cfg.eval)


NET_SIZES = ("hidden_size", "node_size", "latent", "width", "layers", "message_passing")  # those a network has


def check_model(model: DictConfig) -> None:
    """The network's sizes, the loss weights and the training noise."""
    for key in NET_SIZES:
        if key in model.net:
            positive(model.net, key, "model.net", integer=True)
    positive(model.loss, "acc_weight", "model.loss")
    for key in ("force_weight", "stress_weight"):
        non_negative(model.loss, key, "model.loss")
    non_negative(model.noise, "std", "model.noise")
    within(model.noise, "gamma", "model.noise", 1.0, closed=True)
    if model.get("amplitude"):
        non_negative(model.amplitude, "loss_power", "model.amplitude")
    if model.get("free_running"):  # optional: a model without it is teacher-forced throughout
        steps = non_negative_value(model.free_running.get("steps"), "model.free_running.steps", integer=True)
        non_negative(model.free_running, "weight", "model.free_running")
        if steps >= model.window:
            raise ConfigError(
                f"model.free_running.steps={steps} leaves no teacher-forced step in model.window={model.window}"
            )


def signature(cfg: DictConfig, dm: TrajectoryDataModule) -> dict[str, Any]:
    """What a checkpoint must match to be used with this data and model."""
    topo = hashlib.sha256()
    for name in ("reference", "senders", "receivers", "fixed"):
        topo.update(getattr(dm.graph, name).numpy().tobytes())
    return {
        "data": str(cfg.data.name),
        "scene": str(cfg.data.scene),
        "topology": topo.hexdigest()[:16],
        "model": str(cfg.model.name),
        "features": OmegaConf.to_container(cfg.model.features, resolve=True),
    }


def build_module(cfg: DictConfig, dm: TrajectoryDataModule, train_config: str = "") -> SimulatorModule:
    m = cfg.model
    return SimulatorModule(
        scene=str(cfg.data.scene),
        net=OmegaConf.to_container(m.net, resolve=True),
        features=OmegaConf.to_container(m.features, resolve=True),
        hidden_init=str(m.hidden_init),
        loss=OmegaConf.to_container(m.loss, resolve=True),
        noise=OmegaConf.to_container(m.noise, resolve=True),
        optimizer={key: float(cfg.train[key]) for key in ("lr_start", "lr_end", "lr_hold")},
        val_horizon=int(cfg.train.val_horizon),
        signature={**signature(cfg, dm), "train_config": train_config},
        nonfinite=str(cfg.train.nonfinite),
        targets=list(dm.targets),
        loads_through_mass=bool(m.get("loads_through_mass", False)),
        amplitude=OmegaConf.to_container(m.amplitude, resolve=True) if m.get("amplitude") else None,
        free_running=OmegaConf.to_container(m.free_running, resolve=True) if m.get("free_running") else None,
    )
