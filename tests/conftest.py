"""Shared fixtures: configs composed exactly as the entry points compose them, and the
entry points run in-process."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from types import ModuleType

import pytest
import torch
from hydra.core.global_hydra import GlobalHydra
from omegaconf import DictConfig, open_dict

from src.harness.config import compose


def pytest_configure(config: pytest.Config) -> None:
    """Under pytest-xdist every worker gets one core: one torch thread, and one OpenMP
    thread in the processes its tests start, so that the workers share the cores instead
    of spinning against each other."""
    if "PYTEST_XDIST_WORKER" in os.environ:
        os.environ["OMP_NUM_THREADS"] = "1"
        torch.set_num_threads(1)


def compose_config(
    name: str = "generate", overrides: list[str] | None = None, return_hydra_config: bool = False
) -> DictConfig:
    return compose(name, overrides or [], return_hydra_config)


def call_main(module: ModuleType, argv: list[str], monkeypatch: pytest.MonkeyPatch) -> int:
    """``python -m MODULE ARGV`` run in this process (no interpreter to start, and what
    it prints stays in pytest's capture): its exit status."""
    GlobalHydra.instance().clear()
    monkeypatch.setattr(sys, "argv", [module.__name__, *argv])
    try:
        module.main()
    except SystemExit as exc:
        if exc.code is None:
            return 0
        return exc.code if isinstance(exc.code, int) else 1  # a message: Python prints it and exits 1
    return 0


def run_main(module: ModuleType, *argv: str) -> None:
    """``call_main`` for a command that must succeed (what it printed shows with the
    failure)."""
    with pytest.MonkeyPatch.context() as monkeypatch:
        assert call_main(module, list(argv), monkeypatch) == 0, f"python -m {module.__name__} {' '.join(argv)} failed"


def invoke(module: ModuleType, argv: list[str], monkeypatch, capsys) -> tuple[int, str]:
    """``call_main``'s exit status and what the command wrote to stderr."""
    return call_main(module, argv, monkeypatch), capsys.readouterr().err


@pytest.fixture
def tiny_beam(tmp_path: Path):
    """``make(overrides) -> cfg`` for a tiny beam whose data go under ``tmp_path``."""

    def make(*overrides: str, scene: str = "elastic_beam") -> DictConfig:
        cfg = compose_config("generate", [f"data={scene}", "scale=tiny", *overrides])
        with open_dict(cfg):
            cfg.paths.data_dir = str(tmp_path / "data")
        return cfg

    return make
