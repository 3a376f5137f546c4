"""One training + evaluation run, composed by Hydra.

    python -m src.run model=piers data=elastic_beam [ablation=zero_hidden] [scale=tiny]
    python -m src.run experiment=table2            # all four models, a multirun

Trains with Lightning, evaluates the best checkpoint on the test split and writes
``metrics.json`` and ``rollouts.h5`` into the run folder (results/runs/...).
"""

from __future__ import annotations

import json
import logging
import platform
import time
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from hydra.utils import instantiate
from lightning.pytorch.utilities import rank_zero_only
from omegaconf import DictConfig, OmegaConf

from src.common import provenance
from src.common.atomic import write_text
from src.common.errors import ConfigError, UndefinedCombination
from src.data.datamodule import TrajectoryDataModule
from src.evaluate import check_horizons, evaluate
from src.harness.build import build_module, check_combination, check_values
from src.harness.checkpoint_io import AtomicCheckpointIO
from src.harness.cli import command
from src.harness.run_folder import config_hash, held, read_metrics, result_overrides
from src.models.module import SimulatorModule

log = logging.getLogger(__name__)


def check_checkpoint(path: str, expected: dict[str, Any]) -> None:
    try:
        stored = torch.load(path, map_location="cpu", weights_only=False)["hyper_parameters"]["signature"]
    except FileNotFoundError:
        raise ConfigError(f"ckpt_path={path}: no such checkpoint") from None
    except Exception as exc:  # noqa: BLE001 - any unreadable file is "not a checkpoint"
        raise ConfigError(f"ckpt_path={path}: not a checkpoint of this harness ({type(exc).__name__})") from None
    for key, want in expected.items():
        if stored.get(key) != want:
            raise ConfigError(f"ckpt_path={path} was trained with {key}={stored.get(key)!r}; this run has {want!r}")


def finished(out: Path, cfg: DictConfig, full_hash: str) -> dict[str, Any] | None:
    """The metrics of a completed run of this very config in ``out``, if any. A completed
    run of another config there (a folder given by hand: hydra.run.dir=...) is refused
    rather than overwritten or taken for this one."""
    path = out / "metrics.json"
    if not path.exists() or cfg.overwrite:
        return None
    previous = read_metrics(path)
    if previous.get("config_hash") == full_hash:
        return previous
    raise ConfigError(
        f"{out} holds a finished run of another config (config_hash {previous.get('config_hash')} != {full_hash}); "
        "choose another folder or pass overwrite=true"
    )


def eval_split(cfg: DictConfig) -> str:
    split = str(cfg.eval.split)
    if split in ("train", "valid") or split not in cfg.data.splits:
        held_out = [s for s in cfg.data.splits if s not in ("train", "valid")]
        raise ConfigError(f"eval.split={split}: data={cfg.data.name} has the held-out splits {', '.join(held_out)}")
    return split


def sweep_settings(cfg: DictConfig) -> dict[str, Any]:
    """The command-line values that made this run (its sweep's and any other) and the sweep
    it belongs to, for the report's aggregation."""
    if not HydraConfig.initialized():
        return {"overrides": {}, "sweep": None}
    hydra_cfg = HydraConfig.get()
    name = hydra_cfg.runtime.choices.get("sweeps")
    sweep = {"name": name, "study": bool(cfg.sweep.study), "x": cfg.sweep.x, "label": cfg.sweep.label} if name else None
    return {"overrides": result_overrides(list(hydra_cfg.overrides.task)), "sweep": sweep}


def train_and_evaluate(cfg: DictConfig) -> dict[str, Any]:
    """Train (resuming from the run folder's last checkpoint if a killed run left one),
    evaluate and write metrics.json; a run already finished with this config is not
    repeated, so an interrupted multirun re-runs only its unfinished jobs. Under DDP,
    rank 0 evaluates and writes; the other ranks return an empty dict."""
    check_combination(cfg)
    check_values(cfg)
    out = Path(cfg.paths.output_dir)
    full_hash = config_hash(cfg)
    previous = finished(out, cfg, full_hash)
    if previous is not None:
        log.info(f"already finished: {out / 'metrics.json'}")
        return previous
    if rank_zero_only.rank != 0:  # a DDP process Lightning started: rank 0 holds the folder
        return train(cfg, out, full_hash)
    with held(out):
        write_text(out / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))
        return train(cfg, out, full_hash)


def train(cfg: DictConfig, out: Path, full_hash: str) -> dict[str, Any]:
    L.seed_everything(int(cfg.seed), workers=True)
    if cfg.threads:
        torch.set_num_threads(int(cfg.threads))
    dm = TrajectoryDataModule(
        cfg.data,
        cfg.paths.data_dir,
        int(cfg.model.window),
        int(cfg.train.stride),
        int(cfg.model.batch_size),
        eval_splits=[eval_split(cfg)],
        steps_per_epoch=cfg.train.val_every,
        seed=int(cfg.seed),
        val_steps=int(cfg.train.val_steps),
    )
    dm.prepare_data()
    dm.setup()
    check_horizons(cfg.eval, dm.trajectories(eval_split(cfg)).steps)  # data.steps null: known only now
    module = build_module(cfg, dm, config_hash(cfg, ignore=("eval",)))
    ckpt_path = cfg.ckpt_path
    last = out / "checkpoints" / "last.ckpt"
    if ckpt_path:
        check_checkpoint(ckpt_path, {k: v for k, v in module.hparams.signature.items() if k != "train_config"})
    elif last.exists() and not cfg.overwrite:
        check_checkpoint(str(last), module.hparams.signature)
        ckpt_path = str(last)
        log.info(f"resuming from {last}")
    module.attach(dm.graph, dm.statistics)

    callbacks = [instantiate(c) for c in (cfg.get("callbacks") or {}).values()]
    loggers = [instantiate(c) for c in (cfg.get("logger") or {}).values()]
    trainer: L.Trainer = instantiate(
        cfg.trainer, callbacks=callbacks, logger=loggers or False, plugins=[AtomicCheckpointIO()]
    )
    if getattr(module.net, "closed_form", False):  # the linear oracle: solved, not trained
        best = solve(module, dm, trainer, out)
    else:
        trainer.fit(module, datamodule=dm, ckpt_path=ckpt_path)
        chosen = trainer.checkpoint_callback
        best = chosen.best_model_path if chosen else ""
        if chosen and chosen.best_model_score is not None and not torch.isfinite(chosen.best_model_score):
            log.warning(f"no validation scored a finite {chosen.monitor} (train.checkpoint_by): the checkpoint kept, "
                        f"{Path(best).name}, is the first validation's")
    if trainer.global_rank != 0:  # under DDP the other processes only train
        return {}
    train_seconds = module.train_seconds
    if best:
        module = SimulatorModule.load_from_checkpoint(best, map_location="cpu")
    results = evaluate(module, dm.trajectories(cfg.eval.split), cfg.eval, cfg.data, out / "rollouts.h5")
    log_test_metrics(trainer, results)
    metrics = {
        "scene": str(cfg.data.name),
        "scale": str(cfg.scale.name),
        "model": str(cfg.model.name),
        "ablation": str(cfg.ablation.name),
        "label": str(cfg.ablation.label or cfg.model.label),
        "seed": int(cfg.seed),
        "split": str(cfg.eval.split),
        **sweep_settings(cfg),
        **results,
        "train_seconds": train_seconds,
        "config_hash": full_hash,
        "train_steps": int(trainer.global_step),
        "best_checkpoint": Path(best).name if best else None,
        "parameters": sum(p.numel() for p in module.net.parameters()),
        "data_hashes": {split: data.attrs["config_hash"] for split, data in dm.sets.items()},
        "config": OmegaConf.to_container(cfg, resolve=True),
        "commit": provenance.git_commit(),
        "machine": provenance.machine(),
        "versions": {
            "python": platform.python_version(),
            "torch": torch.__version__,
            "lightning": L.__version__,
            "numpy": np.__version__,
        },
        "threads": torch.get_num_threads(),
        "date": provenance.now(),
    }
    write_text(out / "metrics.json", json.dumps(metrics, indent=2))
    horizons = ", ".join(
        f"{h}: {v:.3e}" if v is not None else f"{h}: diverged" for h, v in metrics["rollout_rmse"].items()
    )
    log.info(f"{metrics['label']} on {metrics['scene']}: 1-step {metrics['one_step_rmse']:.3e}; rollout {horizons}")
    log.info(f"trained {train_seconds:.0f} s; wrote {out / 'metrics.json'}")
    return metrics


def solve(module: SimulatorModule, dm: TrajectoryDataModule, trainer: L.Trainer, out: Path) -> str:
    """Fit a closed-form model on every training window, validate it as the trained models
    are validated, and checkpoint it (its fit time as the training time)."""
    started = time.perf_counter()
    module.fit_closed_form(dm.every_window("train"))
    module.train_seconds = time.perf_counter() - started
    trainer.validate(module, datamodule=dm, verbose=False)
    path = out / "checkpoints" / "solved.ckpt"
    trainer.save_checkpoint(path)
    return str(path)


def log_test_metrics(trainer: L.Trainer, results: dict[str, Any]) -> None:
    """The evaluation's errors through the run's loggers, as ``test/...`` at the last
    training step (no number where the rollout diverged before a horizon)."""
    metrics = {"test/one_step_rmse": results["one_step_rmse"]}
    metrics |= {f"test/rollout_rmse_{h}": v for h, v in results["rollout_rmse"].items() if v is not None}
    reference = results["reference"]
    metrics["test/zero_acceleration/one_step_rmse"] = reference["one_step_rmse"]
    metrics |= {f"test/zero_acceleration/rollout_rmse_{h}": v for h, v in reference["rollout_rmse"].items()}
    if results["diverged_at"] is not None:
        metrics["test/diverged_at"] = results["diverged_at"]
    for logger in trainer.loggers:
        logger.log_metrics(metrics, step=trainer.global_step)
        logger.save()


def log_to_run_folder() -> None:
    """Lightning's messages and Python's warnings to the handlers Hydra configured, the
    console and the run folder's run.log: Lightning, imported before logging was set up,
    installed a console handler of its own and stopped its messages there."""
    for name in ("lightning", "lightning.pytorch", "lightning.fabric"):
        logger = logging.getLogger(name)
        for handler in list(logger.handlers):
            logger.removeHandler(handler)
        logger.propagate = True
    logging.captureWarnings(True)


@command("run")
def main(cfg: DictConfig) -> float | None:
    log_to_run_folder()
    try:
        metrics = train_and_evaluate(cfg)
    except UndefinedCombination as exc:
        if HydraConfig.get().mode != RunMode.MULTIRUN:
            raise
        # A grid's undefined cell (Baseline I with a Piers ablation) is no lost job: it is
        # skipped, and its folder says why. Any other refused job fails the sweep once
        # every job has run (src.harness.cli.command).
        log.warning(f"skipped: {exc}")
        write_text(Path(cfg.paths.output_dir) / "skipped.txt", f"{exc}\n")
        return None
    if not metrics:  # a DDP process other than rank 0
        return None
    return metrics["rollout_rmse"].get(str(cfg.optimized_horizon))  # what a sweeper minimises


if __name__ == "__main__":
    main()
