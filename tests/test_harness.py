"""The harness end to end at the tiny scale: training, rollouts, metrics, reports,
checkpoints, and the errors a bad model, checkpoint or horizon produces."""

from __future__ import annotations

import json
import subprocess
import sys

import h5py
import numpy as np
import pandas as pd
import pytest
import torch

import src.run
from src.common.errors import ConfigError, DataError
from src.common.provenance import ROOT
from src.data.datamodule import TrajectoryDataModule, WindowDataset
from src.harness.build import build_module, signature
from src.kinematics import acceleration
from src.models.module import SimulatorModule
from src.models.rollout import flushing_subnormals, rollout
from src.reports.tables import REFERENCE, collect, format_table, summarise, table_runs, write_tables
from src.run import check_checkpoint, train_and_evaluate
from tests.conftest import compose_config, run_main

VARIANTS = {
    "Piers": ["model=piers"],
    "Baseline I": ["model=baseline1"],
    "Baseline II": ["model=piers", "ablation=zero_hidden"],
    "Baseline III": ["model=piers", "ablation=no_force_loss"],
}


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("data")


def run_config(tmp_path, data_dir, *overrides):
    cfg = compose_config(
        "run", ["scale=tiny", f"paths.data_dir={data_dir}", *overrides, f"paths.output_dir={tmp_path}"]
    )
    return cfg


def datamodule(cfg):
    dm = TrajectoryDataModule(
        cfg.data, cfg.paths.data_dir, int(cfg.model.window), int(cfg.train.stride), int(cfg.model.batch_size), ["test"]
    )
    dm.prepare_data()
    dm.setup()
    return dm


@pytest.fixture(scope="module")
def finished_runs(tmp_path_factory, data_dir):
    """One tiny training + evaluation per model of Table 2."""
    root = tmp_path_factory.mktemp("runs")
    runs = {}
    for label, overrides in VARIANTS.items():
        out = root / label.replace(" ", "_")
        cfg = run_config(out, data_dir, *overrides)
        runs[label] = (cfg, train_and_evaluate(cfg), out)
    return runs


def test_every_model_trains_rolls_out_and_writes_metrics(finished_runs):
    for label, (cfg, metrics, out) in finished_runs.items():
        saved = json.loads((out / "metrics.json").read_text())
        assert saved["label"] == label and saved["train_steps"] == cfg.train.max_steps
        assert set(saved["rollout_rmse"]) == {"10", "20", "40"}
        assert saved["one_step_rmse"] > 0 and saved["solver_seconds_per_step"] > 0
        assert saved["reference"]["one_step_rmse"] > 0 and set(saved["reference"]["rollout_rmse"]) == {"10", "20", "40"}
        assert saved["config"]["model"]["name"] == cfg.model.name and saved["commit"]
        with h5py.File(out / "rollouts.h5") as f:
            n_windows = cfg.data.splits.test.trajectories * len(cfg.eval.starts)
            assert f["prediction"].shape == f["ground_truth"].shape == (n_windows, 40, 11, 3)
            # Each reported RMSE can be recomputed from the saved rollouts.
            pred, truth = f["prediction"][()], f["ground_truth"][()]
        for h, value in saved["rollout_rmse"].items():
            if value is not None:
                assert value == pytest.approx(np.sqrt(np.mean((pred[:, : int(h)] - truth[:, : int(h)]) ** 2)))
        assert (out / "checkpoints" / "last.ckpt").exists() and list((out / "tensorboard").iterdir())


def test_metrics_are_logged_under_lightnings_usual_names(finished_runs):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    cfg, metrics, out = finished_runs["Piers"]
    events = EventAccumulator(str(out / "tensorboard"))
    events.Reload()
    tags = set(events.Tags()["scalars"])
    assert {"train/loss", "train/loss_acceleration", "train/loss_force", "val/loss", "val/rollout_rmse"} <= tags
    assert not any(tag.endswith("/acc") for tag in tags)  # no loss logged as if it were an accuracy
    # The test split's errors through the same logger, as metrics.json has them.
    [one_step] = events.Scalars("test/one_step_rmse")
    assert one_step.value == pytest.approx(metrics["one_step_rmse"]) and one_step.step == cfg.train.max_steps
    finite = {h for h, v in metrics["rollout_rmse"].items() if v is not None}
    assert {t for t in tags if t.startswith("test/rollout_rmse_")} == {f"test/rollout_rmse_{h}" for h in finite}
    assert "test/zero_acceleration/one_step_rmse" in tags


def test_progress_bars_are_shown_at_a_terminal_only(monkeypatch):
    from src.common.progress import interactive

    monkeypatch.delenv("CI", raising=False)
    monkeypatch.setattr(sys.stdout, "isatty", lambda: True)
    assert interactive()
    monkeypatch.setenv("CI", "true")
    assert not interactive()
    monkeypatch.delenv("CI")
    monkeypatch.setattr(sys.stdout, "isatty", lambda: False)
    assert not interactive() and compose_config("run", ["paths.output_dir=/x"]).trainer.enable_progress_bar is False


def test_fixed_degrees_of_freedom_stay_fixed_in_rollouts(finished_runs):
    for _, (cfg, _, out) in finished_runs.items():
        with h5py.File(out / "rollouts.h5") as f:
            pred = f["prediction"][()]
        boundary = np.array([[1, 1, 0]] + [[0, 0, 0]] * 9 + [[0, 1, 0]], bool)
        assert np.all(pred[:, :, boundary] == 0.0)


def test_report_builds_a_table_from_the_runs(finished_runs, tmp_path):
    runs_dir = next(iter(finished_runs.values()))[2].parent
    df, incomplete = collect(runs_dir)
    models = df[df["label"] != REFERENCE]
    assert sorted(models["label"]) == sorted(VARIANTS) and not incomplete
    written = write_tables(df, incomplete, tmp_path)
    assert [p.name for p in written] == ["table2_tiny.md"]
    text = written[0].read_text()
    for label in [*VARIANTS, REFERENCE]:
        assert f"| {label}" in text
    assert "train (s)" in text and "solver (ms/step)" in text and "commits:" in text
    assert (tmp_path / "elastic_beam" / "table2_tiny.csv").exists()
    assert (tmp_path / "elastic_beam" / "table2_tiny.tex").exists()


def test_table_cells_say_how_many_seeds_diverged_before_a_horizon():
    def run(label, seed, rmse_100, diverged_at):
        return {"label": label, "seed": seed, "unit": 1e-3, "one_step_rmse": 1e-4 * (seed + 1), 100: rmse_100,
                "diverged_at": diverged_at, "train_seconds": 10.0 * (seed + 1), "rollout_seconds_per_step": 1e-3,
                "solver_seconds_per_step": 2e-3}

    df = pd.DataFrame(
        [run("Piers", s, None, 57 + s) for s in range(3)]
        + [run("Baseline I", 0, 2e-3, None), run("Baseline I", 1, None, 80), run("Baseline I", 2, 4e-3, None)]
        + [run(REFERENCE, s, 3e-3, None) for s in range(3)]
    )
    table = format_table(summarise(df), [100])
    assert table.loc["Piers", "100-step"] == "diverged at step 57"
    assert table.loc["Baseline I", "100-step"] == "diverged at step 80 (1 of 3 seeds)"
    assert table.loc[REFERENCE, "100-step"] == "3.00"
    assert table.loc["Piers", "1-step"] == "0.20 ± 0.08" and table.loc["Piers", "train (s)"] == "20"
    assert table["seeds"].tolist() == ["3", "3", "-"]  # the reference has no seeds


def test_checkpoint_reloads_and_gives_the_same_predictions(finished_runs):
    cfg, metrics, out = finished_runs["Piers"]
    dm = datamodule(cfg)
    # Self-contained: the checkpoint alone rolls out (it carries its graph).
    module = SimulatorModule.load_from_checkpoint(str(out / "checkpoints" / metrics["best_checkpoint"]))
    windows = dm.trajectories("test").windows(list(cfg.eval.starts), max(cfg.eval.horizons))
    with h5py.File(out / "rollouts.h5") as f:
        saved = torch.from_numpy(f["prediction"][()])
    assert torch.equal(rollout(module, windows, 2, max(cfg.eval.horizons))[0], saved)
    # The standardisation statistics travel inside the checkpoint (those of what the network
    # learns: the accelerations less the loads' own where they go through the mass).
    target = "acceleration_less_loads" if module.hparams.loads_through_mass else "acceleration"
    assert torch.equal(module.norm["acceleration"].mean, dm.statistics[target][0])


class Oracle(torch.nn.Module):
    """Returns the recorded accelerations (standardised) step by step."""

    hidden_size = 0

    def __init__(self, accelerations):
        super().__init__()
        self.accelerations, self.k = accelerations, 0

    def step(self, inputs, hidden):
        out = self.accelerations[:, self.k]
        self.k += 1
        return out, hidden


def _with_exact_accelerations(tmp_path, data_dir, *overrides):
    """A Piers module for the tiny beam, its test split and the split's recorded
    accelerations (less the loads' own, where the model learns only the rest),
    standardised as the network would output them."""
    cfg = run_config(tmp_path, data_dir, "model=piers", *overrides)
    dm = datamodule(cfg)
    module = build_module(cfg, dm)
    module.attach(dm.graph, dm.statistics)
    test = dm.trajectories("test")
    d = test.displacement
    exact = acceleration(d[:, 1:-2], d[:, 2:-1], d[:, 3:], dm.graph.dt)
    if module.hparams.loads_through_mass:
        exact = exact - dm.graph.load_acceleration(test.external_force[:, 2:-1])
    return module, test, module.norm["acceleration"](exact)


@pytest.mark.parametrize("loads", ["false", "true"])
def test_rollout_of_exact_accelerations_reproduces_the_ground_truth(tmp_path, data_dir, loads):
    module, test, exact = _with_exact_accelerations(tmp_path, data_dir, f"model.loads_through_mass={loads}")
    d = test.displacement
    module.net = Oracle(exact)
    pred, _ = rollout(module, test, 2, test.steps - 3)
    # Only the float32 standardisation of the accelerations separates them.
    assert (pred - d[:, 3:]).abs().max() < 1e-6 * d.abs().max()


class FlushProbe(Oracle):
    """An oracle that notes, at every step, whether subnormals are flushed."""

    def step(self, inputs, hidden):
        self.seen = [*getattr(self, "seen", []), flushing_subnormals()]
        return super().step(inputs, hidden)


def test_rollouts_flush_subnormals_and_leave_the_mode_as_they_found_it(tmp_path, data_dir):
    if not torch.set_flush_denormal(False):
        pytest.skip("this CPU cannot flush subnormals")
    module, test, exact = _with_exact_accelerations(tmp_path, data_dir)
    try:
        for before in (False, True):
            torch.set_flush_denormal(before)
            module.net = FlushProbe(exact)
            rollout(module, test, 2, 3)
            assert module.net.seen == [True] * 3 and flushing_subnormals() == before
    finally:
        torch.set_flush_denormal(False)


def test_loss_decreases_when_overfitting_one_batch(tmp_path, data_dir):
    cfg = run_config(tmp_path, data_dir, "model=piers")
    dm = datamodule(cfg)
    torch.manual_seed(0)
    module = build_module(cfg, dm)
    module.attach(dm.graph, dm.statistics)
    batch = next(iter(torch.utils.data.DataLoader(WindowDataset(dm.trajectories("train"), 10, 10), batch_size=4)))
    opt = torch.optim.Adam(module.parameters(), lr=3e-3)
    losses = []
    for _ in range(60):
        loss = module.window_loss(batch, train=True)["loss"]
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert losses[-1] < 0.2 * losses[0]


def test_checkpoint_from_another_scene_or_feature_set_is_refused(finished_runs, tmp_path, data_dir):
    cfg, _, out = finished_runs["Piers"]
    ckpt = str(out / "checkpoints" / "last.ckpt")
    dm = datamodule(cfg)
    expected = signature(cfg, dm)
    check_checkpoint(ckpt, expected)
    with pytest.raises(ConfigError, match="was trained with data='elastic_beam'"):
        check_checkpoint(ckpt, {**expected, "data": "elastoplastic_beam"})
    with pytest.raises(ConfigError, match="was trained with features="):
        check_checkpoint(ckpt, {**expected, "features": {"node": ["displacement"]}})
    with pytest.raises(ConfigError, match="was trained with model='piers'"):
        check_checkpoint(ckpt, signature(run_config(tmp_path, data_dir, "model=baseline1"), dm))
    with pytest.raises(ConfigError, match="no such checkpoint"):
        check_checkpoint(str(tmp_path / "missing.ckpt"), expected)
    (tmp_path / "junk.ckpt").write_bytes(b"junk")
    with pytest.raises(ConfigError, match="not a checkpoint of this harness"):
        check_checkpoint(str(tmp_path / "junk.ckpt"), expected)


def test_impossible_window_or_horizon_is_refused(tmp_path, data_dir):
    with pytest.raises(ConfigError, match="window 500 needs trajectories of at least 503 steps"):
        cfg = run_config(tmp_path, data_dir, "model.window=500")
        datamodule(cfg).train_dataloader()
    cfg = run_config(tmp_path, data_dir, "eval.horizons=[100]")
    with pytest.raises(ConfigError, match="eval.horizons up to 100"):
        train_and_evaluate(cfg)


def test_unknown_feature_name_is_refused(tmp_path, data_dir):
    cfg = run_config(tmp_path, data_dir, "model.features.node=[displacement,stress]")
    with pytest.raises(ConfigError, match="model.features.node names 'stress'"):
        build_module(cfg, datamodule(run_config(tmp_path, data_dir)))


def test_missing_data_file_is_named(tmp_path):
    from src.data.h5 import read_split
    from src.scenes.beam import SCHEMA

    with pytest.raises(DataError, match="data file not found"):
        read_split(tmp_path / "absent.h5", SCHEMA, {})


@pytest.mark.parametrize(
    "args, message",
    [
        # The real entry point; tests/test_bad_inputs.py runs the full table in-process.
        (["model=transformer"], "Could not find 'model/transformer'"),
        (["model=baseline1", "ablation=zero_hidden"], "error: ablation=zero_hidden modifies piers"),
    ],
)
def test_command_line_errors_name_the_culprit(tmp_path, data_dir, args, message):
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "src.run",
            "scale=tiny",
            f"paths.data_dir={data_dir}",
            f"hydra.run.dir={tmp_path}",
            *args,
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert done.returncode != 0 and message in done.stderr
    if message.startswith("error:"):
        assert done.returncode == 2 and done.stderr.strip().splitlines()[-1].startswith("error:")


def table2_multirun(results_dir, data_dir, max_steps, capsys) -> str:
    """Table 2 at the tiny scale as one multirun in this process; what it printed."""
    run_main(src.run, "experiment=table2", "scale=tiny", f"paths.data_dir={data_dir}",
             f"paths.results_dir={results_dir}", f"train.max_steps={max_steps}")
    printed = capsys.readouterr()
    return printed.out + printed.err


def test_table_experiment_runs_as_a_multirun_and_skips_undefined_pairs(tmp_path, data_dir, capsys):
    def settings(pattern):  # the run folders' names without their hashes
        return sorted(p.parent.parent.name.rsplit("-", 1)[0] for p in runs.glob(pattern))

    table2_multirun(tmp_path, data_dir, 2, capsys)
    runs = tmp_path / "runs" / "elastic_beam" / "tiny"
    models = ["baseline1-none", "linear_oracle-none", "piers-no_force_loss", "piers-none", "piers-zero_hidden"]
    assert settings("*/seed0/metrics.json") == [f"{m},max_steps=2" for m in models]
    undefined = ["baseline1-no_force_loss", "baseline1-zero_hidden", "linear_oracle-no_force_loss",
                 "linear_oracle-zero_hidden"]
    assert settings("*/seed0/skipped.txt") == [f"{m},max_steps=2" for m in undefined]
    # The same grid with another config: runs of their own beside the first grid's, which
    # stay as they were.
    before = {p: p.read_bytes() for p in runs.glob("*/seed0/metrics.json")}
    table2_multirun(tmp_path, data_dir, 3, capsys)
    assert settings("*/seed0/metrics.json") == sorted(f"{m},max_steps={n}" for m in models for n in (2, 3))
    assert {p: p.read_bytes() for p in before} == before
    table, _ = collect(tmp_path / "runs")
    assert sorted(set(table["label"]) - {REFERENCE}) == ["Baseline I", "Baseline II", "Baseline III", "Linear oracle",
                                                         "Piers"]


def test_a_table_rerun_with_another_config_replaces_the_old_configs_runs(finished_runs, tmp_path):
    """A default changed and the table rerun: the new config's folder (another hash) lies
    beside the old one. The table, the stress cases and the cost report take the newest
    config's seeds only, never an average of both; the old folder is named as replaced."""
    metrics = json.loads((finished_runs["Piers"][2] / "metrics.json").read_text())
    table = tmp_path / "runs" / "elastic_beam" / "tiny"
    for folder, date, error, seeds in (("piers-none-0ld", "2026-01-01T00:00:00+00:00", 1.0, (0, 1)),
                                       ("piers-none-new", "2026-02-01T00:00:00+00:00", 3.0, (0,))):
        for seed in seeds:
            (table / folder / f"seed{seed}").mkdir(parents=True)
            record = metrics | {"date": date, "one_step_rmse": error, "seed": seed, "overrides": {}}
            (table / folder / f"seed{seed}" / "metrics.json").write_text(json.dumps(record))
    df, _ = collect(tmp_path / "runs")
    piers = df[(df["label"] == "Piers") & (df["quantity"] == "displacement")]
    assert list(piers.loc[piers["paper"], "one_step_rmse"]) == [3.0]
    assert set(piers.loc[~piers["paper"], "superseded_by"]) == {str(table / "piers-none-new")}
    assert summarise(df[df["paper"]]).loc["Piers", ("seeds", "n")] == 1
    assert [(r["dir"].parent.name, r["one_step_rmse"]) for r in table_runs(tmp_path, "elastic_beam", "tiny")] == [
        ("piers-none-new", 3.0)]
    study = tmp_path / "runs" / "sweeps" / "s" / "elastic_beam" / "tiny" / "piers-none-std" / "seed0"
    study.mkdir(parents=True)  # a study's run of the same model, older: neither replaced nor replacing
    (study / "metrics.json").write_text(json.dumps(metrics | {"date": "2025-01-01T00:00:00+00:00", "seed": 0,
                                                              "sweep": {"name": "s", "study": True}}))
    df, _ = collect(tmp_path / "runs")
    assert df.loc[df["run_dir"] == str(study), "superseded_by"].isna().all()


def test_a_folder_holding_another_configs_run_is_refused(tmp_path, data_dir):
    train_and_evaluate(run_config(tmp_path, data_dir, "model=baseline1", "train.max_steps=2"))
    before = (tmp_path / "metrics.json").read_bytes()
    with pytest.raises(ConfigError, match="holds a finished run of another config"):
        train_and_evaluate(run_config(tmp_path, data_dir, "model=baseline1", "train.max_steps=3"))
    assert (tmp_path / "metrics.json").read_bytes() == before


def test_runs_are_deterministic(tmp_path, data_dir):
    one = train_and_evaluate(run_config(tmp_path / "a", data_dir, "model=piers"))
    two = train_and_evaluate(run_config(tmp_path / "b", data_dir, "model=piers"))
    assert one["one_step_rmse"] == two["one_step_rmse"] and one["rollout_rmse"] == two["rollout_rmse"]
