"""Every config composes; undefined model / ablation / scene combinations are refused."""

from __future__ import annotations

import itertools
import subprocess
import sys

import pytest
import torch
from omegaconf import OmegaConf

import src.run
from src.common.errors import ConfigError
from src.common.provenance import ROOT
from src.common.schema import check
from src.data.datamodule import WindowDataset
from src.data.trajectories import FIRST_START, Trajectories
from src.harness.build import check_combination, check_values
from src.scenes import scene_module
from tests.conftest import compose_config, invoke

SCENES = sorted(p.stem for p in (ROOT / "conf" / "data").glob("*.yaml"))
MODELS = sorted(p.stem for p in (ROOT / "conf" / "model").glob("*.yaml"))
ABLATIONS = sorted(p.stem for p in (ROOT / "conf" / "ablation").glob("*.yaml"))
SCALES = sorted(p.stem for p in (ROOT / "conf" / "scale").glob("*.yaml"))
EXPERIMENTS = sorted(p.stem for p in (ROOT / "conf" / "experiment").glob("*.yaml"))


def defined(model: str, ablation: str, scene_cfg) -> bool:
    cfg = compose_config("run", [f"model={model}", f"ablation={ablation}", f"data={scene_cfg}", "paths.output_dir=/x"])
    applies = cfg.ablation.applies_to is None or model in cfg.ablation.applies_to
    return applies and (not cfg.ablation.needs_edge_forces or cfg.data.edge_forces)


@pytest.mark.parametrize("scene, scale", list(itertools.product(SCENES, SCALES)))
def test_every_scene_and_scale_composes_for_generation_and_runs_and_passes_the_checks(scene, scale):
    for name, extra in (("generate", []), ("run", ["paths.output_dir=/x"])):
        cfg = compose_config(name, [f"data={scene}", f"scale={scale}", *extra])
        OmegaConf.to_container(cfg.data, resolve=True, throw_on_missing=True)
        assert cfg.data.name == scene and cfg.scale.name == scale
        check(scene_module(cfg.data.scene).Data, cfg.data, "data")  # the scene's declared schema holds
    for model in MODELS:  # every model's budget, sizes and horizons at this scale pass the run's checks
        overrides = [f"data={scene}", f"scale={scale}", f"model={model}", "paths.output_dir=/x"]
        check_values(compose_config("run", overrides))


@pytest.mark.parametrize("scene, model, ablation", list(itertools.product(SCENES, MODELS, ABLATIONS)))
def test_every_defined_combination_composes_and_the_rest_is_refused(scene, model, ablation):
    cfg = compose_config("run", [f"data={scene}", f"model={model}", f"ablation={ablation}", "paths.output_dir=/x"])
    resolved = OmegaConf.to_container(cfg, resolve=True, throw_on_missing=True)
    assert resolved["model"]["name"] == model
    if defined(model, ablation, scene):
        check_combination(cfg)
    else:
        with pytest.raises(ConfigError, match=f"ablation={ablation}"):
            check_combination(cfg)


def test_ablations_patch_piers_only_where_they_should():
    base = compose_config("run", ["model=piers", "paths.output_dir=/x"])
    zero = compose_config("run", ["model=piers", "ablation=zero_hidden", "paths.output_dir=/x"])
    no_force = compose_config("run", ["model=piers", "ablation=no_force_loss", "paths.output_dir=/x"])
    assert base.model.hidden_init == "physical" and base.model.loss.force_weight == 0.01
    assert zero.model.hidden_init == "zero" and zero.model.loss.force_weight == 0.01
    assert no_force.model.hidden_init == "physical" and no_force.model.loss.force_weight == 0.0


def test_baseline_three_is_refused_on_a_scene_without_edge_forces():
    cfg = compose_config("run", ["ablation=no_force_loss", "data.edge_forces=false", "paths.output_dir=/x"])
    with pytest.raises(ConfigError, match="has no internal forces along edges"):
        check_combination(cfg)


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_experiments_are_multiruns_over_every_defined_model(experiment):
    cfg = compose_config("run", [f"experiment={experiment}", "paths.output_dir=/x"], return_hydra_config=True)
    assert cfg.hydra.mode.name == "MULTIRUN"
    params = cfg.hydra.sweeper.params
    pairs = [(m, a) for m in params.model.split(",") for a in params.ablation.split(",")]
    labels = set()
    for model, ablation in pairs:
        run = compose_config(
            "run", [f"experiment={experiment}", f"model={model}", f"ablation={ablation}", "paths.output_dir=/x"]
        )
        if defined(model, ablation, run.data.name):
            labels.add(run.ablation.label or run.model.label)
    run = compose_config("run", [f"experiment={experiment}", "paths.output_dir=/x"])
    # Baseline III removes the force loss, which exists only where forces act along edges.
    expected = {"Piers", "Baseline I", "Baseline II", "Linear oracle"}
    expected |= {"Baseline III"} if run.data.edge_forces else set()
    assert labels == expected


def test_paper_scale_carries_the_paper_hyperparameters():
    cfg = compose_config("run", ["scale=paper", "paths.output_dir=/x"])
    assert cfg.model.window == 1000 and cfg.train.max_steps == 230000
    assert (cfg.train.lr_start, cfg.train.lr_end) == (1e-3, 1e-5)
    assert (cfg.model.loss.acc_weight, cfg.model.loss.force_weight) == (1.0, 0.01)
    assert cfg.data.splits.train.trajectories == 660 and cfg.data.steps == 2002
    plastic = compose_config("run", ["scale=paper", "data=elastoplastic_beam", "paths.output_dir=/x"])
    assert plastic.train.max_steps == 350000
    baseline = compose_config("run", ["scale=paper", "model=baseline1", "paths.output_dir=/x"])
    assert baseline.model.net.message_passing == 10 and baseline.model.window == 1
    # The default scale's departures from the paper (docs/learning_study.md) stay out of it.
    assert cfg.train.lr_hold == 0 and cfg.model.net.hidden_size == 6 and cfg.model.noise.std == 0
    assert list(cfg.model.features.node) == ["prev_displacement", "displacement", "boundary"]
    assert baseline.model.net.layer_norm and baseline.model.noise.std == 0.1
    assert not cfg.model.loads_through_mass and not baseline.model.loads_through_mass
    plate = compose_config("run", ["scale=paper", "data=plate", "model=baseline1", "paths.output_dir=/x"])
    assert (plate.model.net.latent, plate.model.net.message_passing, plate.model.batch_size) == (128, 20, 1)
    assert list(plate.model.amplitude.features) == [] and list(plate.model.features.edge) == ["mesh_edge", "world_edge"]
    assert plate.train.lr_start == 1e-4


@pytest.mark.parametrize("model", ["piers", "baseline1"])
@pytest.mark.parametrize("scene", SCENES)
def test_a_default_run_validates_twenty_times_whatever_its_budget(scene, model):
    """Learning curves with enough points to read, and a fine choice of the best checkpoint;
    a model trained for more steps (model.budget) validates no more often per run."""
    cfg = compose_config("run", [f"data={scene}", f"model={model}", "paths.output_dir=/x"])
    assert cfg.trainer.max_steps // cfg.train.val_every == 20
    twice = compose_config("run", [f"data={scene}", f"model={model}", "++model.budget=2", "paths.output_dir=/x"])
    assert twice.trainer.max_steps == 2 * twice.train.max_steps
    assert twice.trainer.max_steps // twice.train.val_every == 20


def test_the_trainer_runs_each_models_budget_of_the_scales_steps():
    """``model.budget`` multiplies the scale's ``train.max_steps`` (Piers on the beams at
    the default scale: 1.6, the same wall time as Baseline I's budget); models without the
    key train for the scale's steps, and a sweep over train.max_steps scales every model's."""
    def steps(*overrides: str) -> tuple[int, int]:
        cfg = compose_config("run", ["paths.output_dir=/x", *overrides])
        return int(cfg.train.max_steps), int(cfg.trainer.max_steps)

    assert steps("data=elastic_beam", "model=piers") == (1000, 1600)
    assert steps("data=elastoplastic_beam", "model=piers") == (1000, 1000)
    assert steps("data=elastic_beam", "model=baseline1") == (1000, 1000)
    assert steps("data=elastic_beam", "model=piers", "train.max_steps=3000") == (3000, 4800)
    assert steps("data=elastic_beam", "model=piers", "scale=paper")[1] == 230000
    assert steps("data=plate", "model=piers") == (600, 600)
    assert steps("data=elastic_beam", "model=piers", "model.budget=0.5") == (1000, 500)
    from src.harness.schema import Model

    bad = compose_config("run", ["paths.output_dir=/x", "data=elastic_beam", "model=piers", "model.budget=0"])
    with pytest.raises(ConfigError, match="model.budget=0"):
        check(Model, bad.model, "model")


GROUPS = ("trainer", "launcher", "logger")
OPTIONS = [(g, p.stem) for g in GROUPS for p in (ROOT / "conf" / g).glob("*.yaml")]


@pytest.mark.parametrize("group, option", sorted(OPTIONS))
def test_every_trainer_launcher_callback_and_logger_option_composes(group, option):
    cfg = compose_config("run", [f"{group}={option}", "paths.output_dir=/x"], return_hydra_config=True)
    assert cfg.hydra.runtime.choices[group] == option
    OmegaConf.to_container(cfg.trainer, resolve=True, throw_on_missing=True)


USER_GROUPS = ["data", "scale", "model", "ablation", "experiment", "sweeps", "trainer", "logger", "launcher"]


def test_help_lists_the_groups_a_user_chooses_and_no_other():
    done = subprocess.run([sys.executable, "-m", "src.run", "--help"], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0
    listed = done.stdout.split("== Config groups (group=option) ==")[1].split("==")[0].split()
    groups = [word[:-1] for word in listed if word.endswith(":")]
    assert groups == USER_GROUPS
    assert "sweeps: global_attributes, message_passing, seeds" in done.stdout  # the top-level sweeps/ folder


@pytest.mark.parametrize("override, message", [
    ("data/scale=cloth_tiny", "Could not override 'data/scale'"),
    ("scale/cloth=tiny", "Could not override 'scale/cloth'"),
    ("+scale/cloth=tiny", "the sizes of data=cloth are mixed into data=plate"),
])
def test_another_scenes_sizes_cannot_be_chosen(override, message, monkeypatch, capsys, tmp_path):
    code, err = invoke(src.run, ["data=plate", override, f"hydra.run.dir={tmp_path}"], monkeypatch, capsys)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1
    assert [p.name for p in tmp_path.iterdir()] in ([], [".hydra"])  # refused before the run began


def test_a_models_settings_follow_the_scene_and_scale_and_the_command_line_wins():
    def model(*overrides):
        return compose_config("run", [*overrides, "paths.output_dir=/x"]).model

    assert (model().window, model().batch_size, model().net.message_passing) == (20, 30, 2)  # the beam, default scale
    assert (model("scale=paper").window, model("scale=paper").batch_size) == (1000, 1)
    plastic = model("data=elastoplastic_beam")  # the beams share a recipe but for the elastic one's windows
    assert (plastic.window, plastic.batch_size, plastic.budget) == (50, 12, 1.0)
    assert (model("scale=tiny").window, model("scale=tiny").batch_size) == (10, 4)
    # the messages turned by the chord on the beam, as the paper's Piers does not at its own scale
    frames = [dict(model(*o).features.frame) for o in ([], ["scale=paper"], ["data=plate"])]
    assert frames == [{"chord": [0, 1]}, {}, {}]
    plate, paper_plate = model("data=plate"), model("data=plate", "scale=paper")
    assert (plate.net.message_passing, plate.net.node_size, paper_plate.net.message_passing) == (3, 32, 20)
    assert (paper_plate.net.hidden_size, paper_plate.net.node_size, model("data=cloth").net.node_size) == (6, 9, 9)
    assert list(model("data=cloth").features.node) == ["velocity", "node_type"]
    assert model("data=plate", "model.window=7").window == 7
    assert model("model=baseline1", "data=flag_simple").net.message_passing == 15  # flag_simple's own entry
    assert model("model=baseline1", "data=cloth").noise.std == 0.1  # from `all`


def test_make_run_regenerates_the_committed_table_with_its_seeds():
    committed = (ROOT / "results" / "elastic_beam" / "table2.md").read_text()
    command = committed.split("- command: `")[1].split("`")[0]  # python -m src.run sweeps=seeds experiment=table2 ...
    recipe = (ROOT / "Makefile").read_text().split("\nrun:")[1].split("\n\n")[0]
    made = next(line.strip() for line in recipe.splitlines() if "src.run" in line)
    # The launcher runs the same jobs in parallel; a run's results do not depend on it.
    assert made.replace("$(PY)", "python").replace(" launcher=joblib", "") + " scale=default" == command
    seeds = compose_config("run", ["sweeps=seeds", "experiment=table2"], return_hydra_config=True).hydra.sweeper.params
    assert seeds.seed == "0,1,2" and "| Piers" in committed and "seeds" in committed


# Scenes whose default windows still skip steps: on the elastic beam and the cloth covering
# every step did not help in the seed tried (docs/learning_study.md, the plate's Table 5).
NOT_COVERED = {
    "elastic_beam": "stride 25: Baseline I's one-step windows predict 1 step in 25, Piers' 20-step 20 in 25",
    "elastoplastic_beam": "stride 25: Baseline I predicts 1 step in 25; Piers' 50-step windows miss the last steps",
    "cloth": "stride 10: Baseline I predicts 1 step in 10; Piers' 20-step windows miss a trajectory's last steps",
    "flag_simple": "stride 10: Baseline I predicts 1 step in 10; Piers' 20-step windows miss a trajectory's last steps",
}


@pytest.mark.parametrize("model", ["piers", "baseline1"])
@pytest.mark.parametrize(
    "scene",
    [pytest.param(s, marks=pytest.mark.xfail(strict=True, reason=NOT_COVERED[s])) if s in NOT_COVERED else s
     for s in SCENES],
)
def test_the_default_training_windows_predict_every_step_of_a_trajectory(scene, model):
    """A training step left out of every window is data the model never trains on: at
    the plate's former stride of 10, Baseline I's one-step windows saw a tenth of the
    steps (seed 1: 100-step error 0.87 -> 0.68 x zero acceleration with a window at every step)."""
    cfg = compose_config("run", [f"data={scene}", f"model={model}", "paths.output_dir=/x"])
    steps = int(cfg.data.steps or 400)  # FLAGSIMPLE's is null (its files' length): any length shows a gap
    windows = WindowDataset(Trajectories(torch.zeros(1, steps, 1, 1), None, None), int(cfg.model.window),
                            int(cfg.train.stride))
    predicted = {s + k for _, s in windows.index for k in range(windows.window)}
    missed = set(range(FIRST_START, steps - 1)) - predicted
    assert not missed, f"{len(missed)} of {steps - 1 - FIRST_START} steps never predicted"
