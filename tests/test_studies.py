"""Studies, launchers and figures at the tiny scale: every sweep composes at every scale
as a multirun; each runs, and its results aggregate into a table and a plot; command-line
values win over a sweep's own; the report draws every figure from the saved runs."""

from __future__ import annotations

import json
import logging

import numpy as np
import pandas as pd
import pytest
from hydra.types import RunMode
from PIL import Image

import src.cost
import src.report
import src.run
import src.stability
from src.common.provenance import ROOT
from src.reports.figures import Geometry, draw, frame, view
from src.reports.plotting import plt
from src.reports.studies import format_study, summarise_study
from src.reports.tables import REFERENCE
from tests.conftest import compose_config, invoke, run_main

SWEEPS = sorted(p.stem for p in (ROOT / "sweeps").glob("*.yaml"))
STUDIES = {  # study -> (scene, number of settings at the tiny scale)
    "window_length": ("elastic_beam", 2),
    "message_passing": ("plate", 2),
    "global_attributes": ("elastic_beam", 2),
    "sine_generalization": ("elastic_beam", 5),  # Baseline I or the oracle with a Piers ablation is skipped
    "training_budget": ("elastic_beam", 4),  # two models x two budgets
}
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def studies(tmp_path_factory):
    """Every study and a two-seed table run at the tiny scale, then the report, all in
    this process: a study is mostly start-up, and the interpreter and its imports are the
    largest part of that."""
    root, data = tmp_path_factory.mktemp("studies"), tmp_path_factory.mktemp("data")
    common = ["scale=tiny", f"paths.results_dir={root}", f"paths.data_dir={data}"]
    for study in STUDIES:
        run_main(src.run, f"sweeps={study}", *common)
    run_main(src.run, "sweeps=seeds", "model=baseline1", *common)
    run_main(src.report, "--runs", str(root / "runs"), "--out", str(root / "out"))
    return root, data


@pytest.mark.parametrize("scale", ["tiny", "default", "paper"])
@pytest.mark.parametrize("sweep", SWEEPS)
def test_every_sweep_composes_as_a_multirun_of_keys_that_exist(sweep, scale):
    cfg = compose_config("run", [f"sweeps={sweep}", f"scale={scale}"], return_hydra_config=True)
    assert cfg.hydra.mode == RunMode.MULTIRUN
    params = cfg.hydra.sweeper.params
    assert params, f"sweeps={sweep} at scale={scale} sweeps nothing"
    for key in params:
        assert key in ("model", "ablation", "seed") or key.split(".")[0] in cfg, key
    if sweep in STUDIES:
        assert cfg.data.name == STUDIES[sweep][0]


def test_study_values_depend_on_the_scale():
    values = {
        scale: compose_config("run", ["sweeps=window_length", f"scale={scale}"], return_hydra_config=True)
        .hydra.sweeper.params["model.window"]
        for scale in ("default", "paper")
    }
    assert values["paper"] == "100,250,500,1000,1500" and values["default"] != values["paper"]


@pytest.mark.parametrize("study", STUDIES)
def test_each_study_runs_and_aggregates_into_a_table_and_a_plot(studies, study):
    root, _ = studies
    scene, settings = STUDIES[study]
    base = root / "out" / "studies" / study / f"{scene}_tiny"
    table = pd.read_csv(base.with_suffix(".csv"), index_col=0)
    assert len(table) == settings + 1  # and the zero-acceleration reference
    assert table.index[-1] == "Zero acceleration" and table["one_step_rmse_mean"].notna().all()
    assert (table["seeds_n"] == 1).all()
    assert base.with_suffix(".png").read_bytes().startswith(PNG)
    text = base.with_suffix(".md").read_text()
    assert f"python -m src.run sweeps={study} data={scene} scale=tiny" in text and "- machine:" in text
    runs = list((root / "runs" / "sweeps" / study / scene / "tiny").glob("*/seed*/metrics.json"))
    assert len(runs) == settings
    for path in runs:  # a setting's folder: model, ablation and the values it was given, then its hash
        metrics = json.loads(path.read_text())
        assert metrics["sweep"]["name"] == study and path.parent.name == f"seed{metrics['seed']}"
        named = ",".join(f"{k.rsplit('.', 1)[-1]}={v}" for k, v in metrics["overrides"].items())
        prefix = f"{metrics['model']}-{metrics['ablation']}" + (f",{named}" if named else "")
        assert path.parent.parent.name.startswith(prefix + "-")


def test_a_study_gives_mean_and_spread_over_seeds_and_how_many_diverged():
    def run(value, seed, rmse_100, diverged_at, label="Piers"):
        return {"label": label, "seed": seed, "overrides": {"model.window": value}, "scene": "elastic_beam",
                "scale": "tiny", "sweep_x": "model.window", "sweep_label": "window", "one_step_rmse": 1e-4 * (seed + 1),
                100: rmse_100, "diverged_at": diverged_at, "train_seconds": 10.0 * (seed + 1),
                "rollout_seconds_per_step": 1e-3, "solver_seconds_per_step": 2e-3}

    runs = pd.DataFrame(
        [run("25", s, 1e-2 * (s + 1), None) for s in range(3)]  # listed before 10: sorted by value
        + [run("10", 0, 3e-2, None), run("10", 1, None, 70), run("10", 2, None, 60)]
        + [run("10", s, 5e-2, None, label=REFERENCE) for s in range(3)]
    )
    table = summarise_study(runs)
    assert list(table.index) == ["10", "25", REFERENCE] and table.index.name == "window"
    assert table.loc["25", ("seeds", "n")] == 3 and table.loc[REFERENCE, ("seeds", "n")] == 1
    shown = format_study(table, [100])
    assert shown.loc["10", "100-step"] == "diverged at step 60 (2 of 3 seeds)"
    assert shown.loc["25", "100-step"] == "2.000e-02 ± 8.2e-03" and shown.loc["25", "train (s)"] == "20"
    assert shown.loc[REFERENCE, "100-step"] == "5.000e-02" and shown.loc[REFERENCE, "seeds"] == "-"


def test_a_study_shows_the_linear_oracle_of_its_scenes_table():
    from src.reports.studies import with_oracle
    from src.reports.tables import DISPLACEMENT, ORACLE

    def run(label, scene, split, study, paper, rmse):
        return {"label": label, "scene": scene, "scale": "default", "split": split, "study": study, "paper": paper,
                "quantity": DISPLACEMENT, "sweep_x": "model.window" if study else None, "sweep_label": None,
                "one_step_rmse": rmse}

    study = pd.DataFrame([run("Piers", "elastic_beam", "test", "window_length", False, 1.0)])
    df = pd.concat([study, pd.DataFrame([
        run(ORACLE, "elastic_beam", "test", None, True, 2.0),  # the one
        run(ORACLE, "elastic_beam", "sine", None, True, 3.0),  # another split
        run(ORACLE, "plate", "test", None, True, 4.0),  # another scene
    ])])
    shown = with_oracle(study, df)
    assert list(shown["one_step_rmse"]) == [1.0, 2.0] and list(shown["study"]) == ["window_length"] * 2


def test_sine_study_scores_the_unseen_sine_loads(studies):
    root, _ = studies
    for path in (root / "runs" / "sweeps" / "sine_generalization").rglob("metrics.json"):
        assert json.loads(path.read_text())["split"] == "sine"


def test_studies_stay_out_of_the_papers_tables(studies):
    root, _ = studies
    table = (root / "out" / "elastic_beam" / "table2_tiny.md").read_text()
    assert "| Baseline I " in table and "| Piers " not in table  # only the seeds run is a table run
    assert "± " in table and "sweeps=seeds" in table  # two seeds: mean +- spread


def test_report_draws_every_figure_and_indexes_it(studies):
    root, _ = studies
    out = root / "out"
    figures = [out / "elastic_beam" / f"{name}_tiny.png" for name in ("learning_curves", "snapshots", "time_histories")]
    for study, (scene, _) in STUDIES.items():
        figures += [out / "studies" / study / f"{name}_{scene}_tiny.png" for name in ("snapshots", "time_histories")]
    for path in figures:
        assert path.read_bytes().startswith(PNG) and path.stat().st_size > 10_000, path
    animations = [out / "elastic_beam" / "animation_tiny.gif"]
    animations.append(out / "studies" / "message_passing" / "animation_plate_tiny.gif")
    for path in animations:
        assert path.read_bytes().startswith(b"GIF89a") and path.stat().st_size > 10_000, path
        with Image.open(path) as gif:  # the states move: the frames painted over the still axes differ
            gif.seek(0)
            first = np.asarray(gif.convert("RGB"))
            gif.seek(gif.n_frames - 1)
            assert gif.n_frames > 10 and not np.array_equal(first, np.asarray(gif.convert("RGB"))), path
    vibration = (out / "elastic_beam" / "vibration_tiny.md").read_text()
    assert "| Baseline I " in vibration and "phase (deg)" in vibration
    index = (out / "README.md").read_text()
    for path in [*figures, *animations]:
        assert str(path.relative_to(out)) in index
    assert "studies/window_length/elastic_beam_tiny.md" in index and "elastic_beam/vibration_tiny.md" in index


def test_a_beam_keeps_its_bounds_at_equal_axes_without_a_warning(caplog):
    geometry = Geometry(np.array([[0.0, 0.0], [35.0, 0.0], [70.0, 0.0]]), np.array([[0, 1], [1, 2]]), 2)
    truth = np.zeros((3, 3, 3))
    truth[:, 1, 1] = [-1.0, -2.0, -3.0]
    rollout = {"ground_truth": truth, "prediction": 1.1 * truth}
    shown = view(geometry, rollout)
    fig = plt.figure(figsize=(3.4, shown.height(3.4, 3.2)))
    ax = fig.add_subplot()
    frame(ax, geometry, shown)
    assert len(draw(ax, geometry, shown, rollout, 2, "Piers")) == 2
    with caplog.at_level(logging.WARNING):
        fig.canvas.draw()
    plt.close(fig)
    assert not caplog.records
    assert np.allclose([ax.get_xlim(), ax.get_ylim()], shown.bounds.T) and shown.height(3.4, 3.2) < 3.2


def test_a_command_line_value_wins_over_the_sweeps_own(studies, tmp_path):
    _, data = studies
    run_main(src.run, "sweeps=window_length", "model.window=7", "scale=tiny", f"paths.results_dir={tmp_path}",
        f"paths.data_dir={data}")
    runs = list((tmp_path / "runs" / "sweeps" / "window_length").rglob("metrics.json"))
    assert [json.loads(p.read_text())["overrides"] for p in runs] == [{"model.window": "7"}]
    assert runs[0].parent.parent.name.startswith("piers-none,window=7-")


def test_unknown_eval_split_is_refused_naming_the_key(studies, tmp_path, monkeypatch, capsys):
    _, data = studies
    code, err = invoke(src.run, ["data=plate", "eval.split=sine", "scale=tiny", f"paths.results_dir={tmp_path}",
                                 f"paths.data_dir={data}"], monkeypatch, capsys)
    assert code == 2
    assert "eval.split=sine: data=plate has the held-out splits test" in err.strip().splitlines()[-1]


def test_stability_rolls_every_table_model_out_on_every_stress_case(studies):
    root, data = studies
    run_main(src.stability, "data=elastic_beam", "scale=tiny", f"paths.results_dir={root}",
        f"paths.data_dir={data}")
    table = pd.read_csv(root / "elastic_beam" / "stability_tiny.csv", index_col=0)
    assert list(table.index) == ["Reference solver", "Baseline I", "Baseline I (seed 1)"]
    assert list(table.columns) == ["loads_3x", "loads_10x", "stiffer_material", "undamped"]
    balance = r"substep \S+ s \(\d+ per data step\), finite, energy balance within (\S+)$"
    solver = table.loc["Reference solver"].str.extract(balance)
    assert solver[0].notna().all() and (solver[0].astype(float) < 0.05).all()
    assert table.loc["Reference solver", "stiffer_material"] != table.loc["Reference solver", "loads_3x"]
    assert table.drop(index="Reference solver").stack().str.match(r"(stable for 80 steps|diverged at step \d+)$").all()


def test_error_against_run_time_places_the_table_models_beside_the_solver_variants(studies, capsys):
    root, data = studies
    run_main(src.cost, "data=elastic_beam", "scale=tiny", "timing_seconds=0.2", f"paths.results_dir={root}",
        f"paths.data_dir={data}")
    base = root / "elastic_beam" / "cost_tiny"
    table = pd.read_csv(base.with_suffix(".csv"), index_col="method")
    variants = compose_config("cost", ["scale=tiny"]).variants
    assert list(table.index) == [f"Solver: {v}" for v in variants] + ["Baseline I", "Baseline I (seed 1)"]
    assert (table.loc["Solver: finest", ["rmse_10", "rmse_20", "rmse_40"]] == 0).all()
    assert table.loc["Solver: mesh_quarter", "nodes"] < table.loc["Solver: data", "nodes"]
    assert table.loc["Solver: mesh_quarter", "rmse_40"] > table.loc["Solver: data", "rmse_40"] > 0
    assert (table["seconds_per_step"] > 0).all() and table.loc["Baseline I", "train_seconds"] > 0
    assert base.with_suffix(".png").read_bytes().startswith(PNG)
    assert "| Solver: mesh_half" in base.with_suffix(".md").read_text()
    assert "command: `python -m src.cost" in capsys.readouterr().out


def test_error_against_run_time_needs_a_solver(studies, monkeypatch, capsys):
    root, _ = studies
    code, err = invoke(src.cost, ["data=flag_simple", "scale=tiny", f"paths.results_dir={root}"], monkeypatch, capsys)
    assert code == 2
    assert "data=flag_simple has no solver to compare with" in err.strip().splitlines()[-1]


def test_a_stress_case_scales_lists_and_scalars_and_names_an_unknown_key():
    from src.common.errors import ConfigError
    from src.stability import stressed

    data = compose_config("generate", ["data=plate", "scale=tiny"]).data
    case = compose_config("stability", ["data=plate", "scale=tiny"]).stress_cases.plate
    louder = stressed(data, case.loads_10x, "loads_10x", 90)
    assert list(louder.loads.white_noise.force_std) == pytest.approx([0.03, 30.0]) and louder.steps == 90
    assert stressed(data, case.stiffer_material, "s", 90).material.youngs_modulus == pytest.approx(2.1e10)
    with pytest.raises(ConfigError, match="stress_cases.plate.bad: data=plate has no key material.stiffness"):
        stressed(data, {"scale": {"material.stiffness": 2.0}}, "bad", 90)
