"""A new model takes three files (docs/adding_a_model.md): its network
(tests/toy_model/toy.py, in src/models/ for a real one), its config (tests/toy_model/model/toy.yaml,
in conf/model/) and this test. With nothing else changed, it composes at every scale and
trains, rolls out and is scored on every generated scene like the paper's models."""

from __future__ import annotations

import json

import pytest
from omegaconf import OmegaConf

from src.common.provenance import ROOT
from src.harness.build import check_combination, check_values
from src.run import train_and_evaluate
from tests.conftest import compose_config

TOY = ["model=toy", f"hydra.searchpath=[file://{ROOT / 'tests' / 'toy_model'}]"]  # conf/model/ for a real one


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("data")


@pytest.mark.parametrize("scale", ["tiny", "default", "paper"])
@pytest.mark.parametrize("scene", ["elastic_beam", "elastoplastic_beam", "plate", "cloth"])
def test_the_toy_model_composes_everywhere(scene, scale):
    cfg = compose_config("run", [*TOY, f"data={scene}", f"scale={scale}", "paths.output_dir=/x"])
    OmegaConf.to_container(cfg.model, resolve=True, throw_on_missing=True)
    check_combination(cfg)
    check_values(cfg)


@pytest.mark.parametrize("scene", ["elastic_beam", "plate", "cloth"])
def test_the_toy_model_trains_and_is_scored(scene, data_dir, tmp_path):
    cfg = compose_config(
        "run", [*TOY, f"data={scene}", "scale=tiny", f"paths.data_dir={data_dir}", f"paths.output_dir={tmp_path}"]
    )
    metrics = train_and_evaluate(cfg)
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["label"] == "Toy" and saved["train_steps"] == cfg.train.max_steps == metrics["train_steps"]
    assert saved["one_step_rmse"] > 0 and set(saved["rollout_rmse"]) == {str(h) for h in cfg.eval.horizons}
    assert saved["reference"]["one_step_rmse"] > 0 and (tmp_path / "rollouts.h5").exists()
