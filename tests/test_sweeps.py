"""Sweeps that lose no job: one run folder per distinct config, named by it; a rerun reuses
exactly the finished runs; a sweep that cannot run a job fails; each sweep keeps its own
record; and one command turns any sweep into a table (src.report <sweep folder>)."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from omegaconf import OmegaConf

import src.report
import src.run
from src.common.errors import ConfigError
from src.harness.run_folder import held, result_overrides, sweep_runs
from src.reports.tables import REFERENCE
from tests.conftest import call_main, run_main

TINY = ["model=piers", "data=elastic_beam", "scale=tiny"]


def sweep(root, data, *overrides: str) -> None:
    run_main(src.run, "-m", *TINY, *overrides, f"paths.results_dir={root}", f"paths.data_dir={data}")


def finished(root) -> dict:
    """Each finished run's folder -> its metrics."""
    return {p.parent: json.loads(p.read_text()) for p in sorted((root / "runs").rglob("metrics.json"))}


def records(root) -> list:
    return sorted((root / "runs" / "multirun").iterdir())


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return tmp_path_factory.mktemp("data")


@pytest.fixture(scope="module")
def grid(tmp_path_factory, data):
    """A 2 x 2 sweep over two keys outside the run folders' names."""
    root = tmp_path_factory.mktemp("grid")
    sweep(root, data, "train.max_steps=2,4", "train.lr_start=1e-3,2e-3")
    return root


def test_a_sweep_over_a_key_outside_the_folder_name_finishes_one_run_per_value(tmp_path, data):
    sweep(tmp_path, data, "train.max_steps=2,4")  # the command that used to finish one run
    runs = finished(tmp_path)
    assert sorted(m["config"]["train"]["max_steps"] for m in runs.values()) == [2, 4]
    assert sorted(m["train_steps"] for m in runs.values()) == [2, 4]
    for folder, metrics in runs.items():  # readable, and tied to the whole config
        steps = metrics["config"]["train"]["max_steps"]
        assert folder.parent.name.startswith(f"piers-none,max_steps={steps}-") and folder.name == "seed0"
        assert metrics["overrides"] == {"train.max_steps": str(steps)}
        assert f"train.max_steps={steps}" in OmegaConf.load(folder / ".hydra" / "overrides.yaml")
        assert OmegaConf.load(folder / "config.yaml").train.max_steps == steps  # resolved, in the folder
        assert "Piers on elastic_beam: 1-step" in (folder / "run.log").read_text()  # the job's own log


def test_a_rerun_of_a_finished_sweep_trains_nothing(grid, data, capsys):
    before = {folder: (folder / "checkpoints" / "last.ckpt").stat().st_mtime_ns for folder in finished(grid)}
    metrics = {folder: (folder / "metrics.json").read_bytes() for folder in before}
    capsys.readouterr()
    sweep(grid, data, "train.max_steps=2,4", "train.lr_start=1e-3,2e-3")
    printed = capsys.readouterr()
    text = printed.out + printed.err
    assert text.count("already finished") == 4 and "Trainer.fit" not in text
    assert {folder: (folder / "checkpoints" / "last.ckpt").stat().st_mtime_ns for folder in finished(grid)} == before
    assert {folder: (folder / "metrics.json").read_bytes() for folder in before} == metrics


def test_each_sweep_keeps_its_own_record_of_its_jobs(data, tmp_path):
    sweep(tmp_path, data, "train.max_steps=2,4")
    sweep(tmp_path, data, "train.max_steps=3")
    first, second = records(tmp_path)
    assert OmegaConf.load(first / "multirun.yaml").hydra.overrides.task[-3] == "train.max_steps=2,4"
    assert OmegaConf.load(second / "multirun.yaml").hydra.overrides.task[-3] == "train.max_steps=3"
    steps = {folder: m["config"]["train"]["max_steps"] for folder, m in finished(tmp_path).items()}
    assert sorted(steps[folder] for folder in sweep_runs(first)) == [2, 4]
    assert [steps[folder] for folder in sweep_runs(second)] == [3]


def test_one_command_makes_a_table_of_a_sweep_with_a_column_per_swept_key(grid, monkeypatch, capsys):
    record = records(grid)[0]
    assert call_main(src.report, [str(record)], monkeypatch) == 0
    table = pd.read_csv(record / "summary.csv")
    models = table[table["label"] != REFERENCE]
    assert list(table.columns[:3]) == ["label", "train.lr_start", "train.max_steps"]
    assert sorted(zip(models["train.lr_start"], models["train.max_steps"])) == [
        (0.001, 2), (0.001, 4), (0.002, 2), (0.002, 4)
    ]
    assert (models["seeds_n"] == 1).all() and models["one_step_rmse_mean"].notna().all()
    assert len(table) == 5 and "| Piers " in (record / "summary.md").read_text()
    assert f"wrote {record / 'summary.md'}" in capsys.readouterr().out


def test_a_sweep_that_cannot_run_a_job_fails_after_running_the_others(tmp_path, data, monkeypatch, capsys):
    args = ["-m", *TINY, "train.max_steps=2,0", f"paths.results_dir={tmp_path}", f"paths.data_dir={data}"]
    assert call_main(src.run, args, monkeypatch) == 2
    assert "train.max_steps=0: input should be greater than 0" in capsys.readouterr().err.strip().splitlines()[-1]
    assert [m["train_steps"] for m in finished(tmp_path).values()] == [2]


def test_a_run_folder_is_held_by_one_job_at_a_time(tmp_path):
    with held(tmp_path / "run"):
        with pytest.raises(ConfigError, match="is in use by another job of the same config"):
            with held(tmp_path / "run"):
                pass
    with held(tmp_path / "run"):  # released when the job ends
        pass


def test_only_values_that_change_a_run_name_its_folder():
    task = ["model=piers", "seed=2", "data=plate", "train.max_steps=5", "model.net.width=64", "threads=1",
            "paths.data_dir=/d", "launcher=joblib", "sweeps=seeds", "+trainer.detect_anomaly=true"]
    assert result_overrides(task) == {"model.net.width": "64", "train.max_steps": "5", "trainer.detect_anomaly": "true"}
