"""A composed run config -> what it runs: the checks it must pass before any data are
read, and the simulator module it builds. The one place that turns a config into a model,
for training (src.run), the benchmarks (src.bench) and the tests alike."""

from __future__ import annotations

import hashlib
from typing import Any

from omegaconf import DictConfig, OmegaConf

from src.common.errors import UndefinedCombination
from src.common.schema import check
from src.data.datamodule import TrajectoryDataModule
from src.evaluate import check_horizons
from src.harness.schema import Run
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
    """Refuse the run's own values (seed, threads, training budget, model, evaluation:
    src/harness/schema.py) before any data are read, rather than after training, or
    inside Lightning or torch, in many lines."""
    check(Run, {key: cfg[key] for key in Run.model_fields})
    steps = OmegaConf.select(cfg, "data.steps", throw_on_missing=False)  # null: a file's own length (flag_simple)
    if isinstance(steps, int):
        check_horizons(cfg.eval, steps)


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
        val_starts=[int(s) for s in cfg.train.val_starts],
        signature={**signature(cfg, dm), "train_config": train_config},
        nonfinite=str(cfg.train.nonfinite),
        targets=list(dm.targets),
        loads_through_mass=bool(m.get("loads_through_mass", False)),
        amplitude=OmegaConf.to_container(m.amplitude, resolve=True) if m.get("amplitude") else None,
        free_running=OmegaConf.to_container(m.free_running, resolve=True) if m.get("free_running") else None,
    )
