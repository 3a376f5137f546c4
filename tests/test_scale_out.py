"""Scale-out at the tiny scale: the joblib launcher runs two jobs in parallel processes, the
SLURM launcher composes with its cluster values, and DDP trains with two CPU processes
over gloo, giving a finite loss, one set of checkpoints and one metrics.json."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from src.common.provenance import ROOT
from tests.conftest import compose_config


def run(*args: str) -> subprocess.CompletedProcess:
    """``python ARGS`` in a fresh interpreter, as a user starts it (the launchers under
    test start processes of their own), which must succeed."""
    result = subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    return result


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return tmp_path_factory.mktemp("data")


def test_joblib_launcher_runs_two_jobs_in_parallel_processes_each_in_its_own_folder(data, tmp_path):
    # A sweep over a key outside the folder names: both jobs start at once, in folders of their own.
    run("-m", "src.run", "-m", "launcher=joblib", "model=piers", "data=elastic_beam", "train.max_steps=2,4",
        "scale=tiny", f"paths.results_dir={tmp_path}", f"paths.data_dir={data}")
    runs = [json.loads(p.read_text()) for p in sorted((tmp_path / "runs").rglob("metrics.json"))]
    assert sorted(m["config"]["train"]["max_steps"] for m in runs) == [2, 4]
    assert sorted(m["train_steps"] for m in runs) == [2, 4]
    assert all(m["threads"] == 1 for m in runs)


def test_slurm_launcher_composes_with_partition_gpus_and_time_from_config():
    cfg = compose_config(
        "run",
        ["launcher=slurm", "sweeps=seeds", "hydra.launcher.partition=gpu", "hydra.launcher.gpus_per_node=4"],
        return_hydra_config=True,
    )
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith("SlurmLauncher")
    assert (launcher.partition, launcher.gpus_per_node, launcher.tasks_per_node) == ("gpu", 4, 4)
    assert launcher.timeout_min > 0



def test_ddp_trains_with_two_cpu_processes_over_gloo(data, tmp_path):
    result = run("-m", "src.run", "trainer=ddp", "trainer.devices=2", "trainer.log_every_n_steps=1", "model=baseline1",
                 "scale=tiny",
                 f"paths.results_dir={tmp_path}", f"paths.data_dir={data}")
    assert "distributed_backend=gloo" in result.stdout + result.stderr
    assert "Starting with 2 processes" in result.stdout + result.stderr
    [metrics_file] = (tmp_path / "runs").rglob("metrics.json")
    metrics = json.loads(metrics_file.read_text())
    assert math.isfinite(metrics["one_step_rmse"]) and metrics["train_steps"] == 6
    run_dir = metrics_file.parent
    assert sorted(p.name for p in (run_dir / "checkpoints").iterdir()) == ["last.ckpt", metrics["best_checkpoint"]]
    events = EventAccumulator(str(run_dir / "tensorboard"))
    events.Reload()
    losses = [e.value for e in events.Scalars("train/loss")]
    assert losses and all(math.isfinite(v) for v in losses)
