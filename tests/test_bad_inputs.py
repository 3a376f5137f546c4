"""Table-driven bad inputs at the command line: every case exits non-zero with a
message naming the culprit, and no file written before it changes."""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
from hydra.errors import MissingConfigException

import src.cost
import src.generate
import src.report
import src.run
import src.stability
from src.data.store import ensure_split
from src.run import train_and_evaluate
from tests.conftest import compose_config, invoke
from tests.test_beam_data import BAD_FILES


def snapshot(*folders):
    return {p: (p.stat().st_size, p.stat().st_mtime_ns) for f in folders for p in sorted(f.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """Tiny data for both beams and three finished runs whose checkpoints the cases use."""
    root = tmp_path_factory.mktemp("world")
    data = root / "data"
    runs = {}
    for name, overrides in {
        "piers": ["model=piers"],
        "baseline1": ["model=baseline1"],
        "plastic": ["model=piers", "data=elastoplastic_beam"],
    }.items():
        out = root / "runs" / name
        train_and_evaluate(compose_config("run", ["scale=tiny", f"paths.data_dir={data}", f"paths.output_dir={out}",
                                                  *overrides]))
        runs[name] = out / "checkpoints" / "last.ckpt"
    return root, data, runs


GENERATE_CONFIG_CASES = {
    "unknown scene": (["data=tower"], "Could not find 'data/tower'"),
    "unknown key": (["data.youngs=1"], "Key 'youngs' is not in struct"),
    "unknown material": (["data.material.model=steel"],
                         "data.material.model='steel': input should be 'elastic' or 'bilinear'"),
    "negative modulus": (["data.material.youngs_modulus=-1"],
                         "data.material.youngs_modulus=-1: input should be greater than 0"),
    "zero area": (["data.geometry.area=0"], "data.geometry.area=0: input should be greater than 0"),
    "fractional elements": (["data.geometry.elements=2.5"],
                            "data.geometry.elements=2.5: input should be a valid integer"),
    "unstable step": (["data.solver.substep=0.01"], "data.solver.substep=0.01 s is above the stable limit"),
    "bad damping modes": (["data.damping.modes=[4,1]"], "data.damping.modes=[4, 1] must be two increasing"),
    "force not a boolean": (["force=maybe"], "force='maybe' must be true or false"),
    "unknown split": (["splits=tests"], "split 'tests' is not in data.splits"),
}

RUN_CONFIG_CASES = {
    "unknown model": (["model=transformer"], "Could not find 'model/transformer'"),
    "unknown ablation": (["ablation=no_gru"], "Could not find 'ablation/no_gru'"),
    "ablation of baseline": (["model=baseline1", "ablation=zero_hidden"], "ablation=zero_hidden modifies piers"),
    "no edge forces": (["ablation=no_force_loss", "data.edge_forces=false"], "has no internal forces along edges"),
    "window too long": (["model.window=500"], "window 500 needs trajectories of at least 503 steps"),
    "horizon too long": (["eval.horizons=[1000]"], "eval.horizons up to 1000"),
    "start too early": (["eval.starts=[1]"], "eval.starts=[1]: a rollout needs two recorded steps"),
    "validation start too early": (["train.val_starts=[1]"], "train.val_starts=[1]: a rollout needs two recorded"),
    "unknown feature": (["model.features.node=[stress]"], "model.features.node names 'stress'"),
    "frame not an edge input": (["model.features.frame={displacement: null}"],
                                "model.features.frame names ['displacement'], which are not among model.features.edge"),
    "frame channel beyond": (["model.features.frame={chord: [3]}"],
                             "model.features.frame.chord=[3]: chord has channels 0 to 2"),
    "unknown nan policy": (["train.nonfinite=maybe"], "train.nonfinite='maybe': input should be 'stop' or 'skip'"),
    "zero batch": (["model.batch_size=0"], "model.batch_size=0: input should be greater than 0"),
    "seed not a number": (["seed=abc"], "seed='abc': input should be a valid integer"),
    "negative threads": (["threads=-1"], "threads=-1: input should be greater than or equal to 0"),
    "negative budget": (["train.max_steps=-5"], "train.max_steps=-5: input should be greater than 0"),
    "no validation rollout": (["train.val_horizon=0"], "train.val_horizon=0: input should be greater than 0"),
    "negative learning rate": (["train.lr_start=-1"], "train.lr_start=-1: input should be greater than 0"),
    "learning rate as a boolean": (["train.lr_start=true"], "train.lr_start=True: input should be a valid number"),
    "no budget": (["~train.max_steps"], "train.max_steps is missing: field required"),
    "zero final learning rate": (["train.lr_end=0"], "train.lr_end=0: input should be greater than 0"),
    "learning rate held past the end": (["train.lr_hold=1.0"], "train.lr_hold=1.0: input should be less than 1"),
    "negative clip": (["train.gradient_clip=-1"], "train.gradient_clip=-1: input should be greater than or equal to 0"),
    "zero horizon": (["eval.horizons=[0]"], "eval.horizons[0]=0: input should be greater than 0"),
    "no horizons": (["eval.horizons=[]"], "eval.horizons=[]: list should have at least 1 item"),
    "zero divergence factor": (["eval.divergence_factor=0"],
                               "eval.divergence_factor=0: input should be greater than 0"),
    "start beyond the data": (["eval.starts=[500]"], "from eval.starts up to 500 need test trajectories of"),
    "validation start beyond the data": (["train.val_starts=[500]"], "train.val_starts=[500] leave no step to roll"),
    "zero width": (["model.net.width=0"], "model.net.width=0: input should be greater than 0"),
    "zero latent": (["model=baseline1", "model.net.latent=0"], "model.net.latent=0: input should be greater than 0"),
    "negative layers": (["model.net.layers=-1"], "model.net.layers=-1: input should be greater than 0"),
    "no acceleration loss": (["model.loss.acc_weight=0"], "model.loss.acc_weight=0: input should be greater than 0"),
    "negative force weight": (["model.loss.force_weight=-1"],
                              "model.loss.force_weight=-1: input should be greater than or equal to 0"),
    "negative noise": (["model.noise.std=-1"], "model.noise.std=-1: input should be greater than or equal to 0"),
    "noise correction above one": (["model.noise.gamma=2"],
                                   "model.noise.gamma=2: input should be less than or equal to 1"),
    "free running the whole window": (["model.window=4", "model.free_running.steps=4"],
                                      "model.free_running.steps=4 leaves no teacher-forced step in model.window=4"),
    "fractional free running": (["model.free_running.steps=1.5"],
                                "model.free_running.steps=1.5: input should be a valid integer"),
    "unknown network argument": (["+model.net.depth=3"], "unexpected keyword argument 'depth'"),
}


@pytest.mark.parametrize("case", sorted(GENERATE_CONFIG_CASES))
def test_bad_generation_config(case, world, monkeypatch, capsys):
    root, data, _ = world
    args, message = GENERATE_CONFIG_CASES[case]
    before = snapshot(root)
    got, err = invoke(src.generate, ["scale=tiny", f"paths.data_dir={data}", *args], monkeypatch, capsys)
    assert got == 2 and message in err and err.strip().splitlines()[-1].startswith("error:")
    assert snapshot(root) == before


def test_a_file_where_the_data_folder_should_be_is_one_line(monkeypatch, capsys, tmp_path):
    in_the_way = tmp_path / "data"
    in_the_way.write_text("not a folder")
    got, err = invoke(src.generate, ["scale=tiny", f"paths.data_dir={in_the_way}", "splits=train"], monkeypatch, capsys)
    assert got == 2 and f"{in_the_way}/elastic_beam/" in err and "cannot write (Not a directory)" in err
    assert in_the_way.read_text() == "not a folder" and sorted(tmp_path.iterdir()) == [in_the_way]


@pytest.mark.parametrize("case", sorted(RUN_CONFIG_CASES))
def test_bad_run_config(case, world, monkeypatch, capsys, tmp_path):
    root, data, _ = world
    args, message = RUN_CONFIG_CASES[case]
    before = snapshot(root)
    got, err = invoke(src.run, ["scale=tiny", f"paths.data_dir={data}", f"hydra.run.dir={tmp_path}", *args],
                      monkeypatch, capsys)
    assert got == 2 and message in err and err.strip().splitlines()[-1].startswith("error:")
    assert "Error executing job" not in err  # Hydra's own second line
    assert not list(tmp_path.rglob("*.ckpt"))  # refused before training
    assert snapshot(root) == before


def test_hydras_full_report_stays_available_on_request(world, monkeypatch, capsys, tmp_path):
    root, data, _ = world
    args = ["scale=tiny", f"paths.data_dir={data}", f"hydra.run.dir={tmp_path}", "model=transformer"]
    assert invoke(src.run, args, monkeypatch, capsys)[0] == 2
    assert "HYDRA_FULL_ERROR" not in os.environ  # set only while the command runs
    monkeypatch.setenv("HYDRA_FULL_ERROR", "1")
    with pytest.raises(MissingConfigException, match="model/transformer"):
        invoke(src.run, args, monkeypatch, capsys)


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_data_file(case, world, monkeypatch, capsys, tmp_path):
    root, data, _ = world
    local = tmp_path / "data"
    shutil.copytree(data, local)
    cfg = compose_config("generate", ["scale=tiny", f"paths.data_dir={local}"])
    path = ensure_split(cfg.data, "train", local).path
    damage, message = BAD_FILES[case]
    damage(path)
    before = snapshot(local, root)
    got, err = invoke(src.generate, ["scale=tiny", f"paths.data_dir={local}", "splits=[train]"], monkeypatch, capsys)
    assert got == 2 and message in err and str(path) in err
    assert snapshot(local, root) == before  # the damaged file is reported, not replaced


def checkpoint_cases(runs, tmp_path):
    junk = tmp_path / "junk.ckpt"
    junk.write_bytes(b"not a checkpoint")
    return {
        "missing checkpoint": ([f"ckpt_path={tmp_path / 'absent.ckpt'}"], "no such checkpoint"),
        "junk checkpoint": ([f"ckpt_path={junk}"], "not a checkpoint of this harness"),
        "other scene": ([f"ckpt_path={runs['plastic']}"], "was trained with data='elastoplastic_beam'"),
        "other model": ([f"ckpt_path={runs['baseline1']}"], "was trained with model='baseline1'"),
        "other features": (
            [f"ckpt_path={runs['piers']}", "model.features.globals=[]"],
            "was trained with features=",
        ),
    }


@pytest.mark.parametrize(
    "case", ["missing checkpoint", "junk checkpoint", "other scene", "other model", "other features"]
)
def test_bad_checkpoint(case, world, monkeypatch, capsys, tmp_path):
    root, data, runs = world
    args, message = checkpoint_cases(runs, tmp_path)[case]
    before = snapshot(root)
    got, err = invoke(src.run, ["scale=tiny", f"paths.data_dir={data}", f"hydra.run.dir={tmp_path / 'run'}", *args],
                      monkeypatch, capsys)
    assert got == 2 and message in err
    assert snapshot(root) == before


def test_the_report_names_a_damaged_rollout_file_and_an_unreadable_run(world, capsys, tmp_path):
    _, _, runs = world
    for name in ("piers", "baseline1"):
        shutil.copytree(runs[name].parent.parent, tmp_path / "runs" / name, ignore=shutil.ignore_patterns("*.ckpt"))
    report = ["--runs", str(tmp_path / "runs"), "--out", str(tmp_path / "out")]
    (tmp_path / "runs" / "baseline1" / "metrics.json").write_text("{not json")
    src.report.main([*report, "--data-dir", str(tmp_path / "no_data")])  # the other run is reported, this one listed
    out = capsys.readouterr().out
    assert f"incomplete (unreadable metrics.json): {tmp_path / 'runs' / 'baseline1'}" in out
    assert f"no snapshots or animation for {tmp_path / 'runs' / 'piers'}: its test data are not under" in out
    damaged = tmp_path / "runs" / "piers" / "rollouts.h5"
    damaged.write_bytes(b"not hdf5")
    with pytest.raises(SystemExit) as exit_info:
        src.report.main(report)
    err = capsys.readouterr().err.strip()
    assert exit_info.value.code == 2 and len(err.splitlines()) == 1 and f"{damaged} is missing or damaged" in err


COMMAND_VALUE_CASES = {  # refused before any run is read or any data made
    "stability, zero horizon factor": (src.stability, ["horizon_factor=0"],
                                       "horizon_factor=0: input should be greater than 0"),
    "stability, zero horizon": (src.stability, ["eval.horizons=[0]"],
                                "eval.horizons[0]=0: input should be greater than 0"),
    "cost, negative timing": (src.cost, ["timing_seconds=-1"], "timing_seconds=-1: input should be greater than 0"),
    "cost, no plot panel": (src.cost, ["plot_horizons=0"], "plot_horizons=0: input should be greater than 0"),
    "cost, empty mesh": (src.cost, ["variants.mesh_half.mesh=0"],
                         "variants.mesh_half.mesh=0: input should be greater than 0"),
}


@pytest.mark.parametrize("case", sorted(COMMAND_VALUE_CASES))
def test_a_bad_value_of_cost_or_stability_is_refused_first(case, monkeypatch, capsys, tmp_path):
    module, args, message = COMMAND_VALUE_CASES[case]
    where = [f"paths.results_dir={tmp_path / 'results'}", f"paths.data_dir={tmp_path / 'data'}"]
    got, err = invoke(module, ["scale=tiny", *where, *args], monkeypatch, capsys)
    assert got == 2 and message in err and len(err.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("option, value, kind", [("--vibration-active", "0", "fraction"),
                                                 ("--vibration-active", "1.5", "fraction"),
                                                 ("--psd-bands", "0", "positive_int")])
def test_a_bad_report_option_is_refused_before_anything_is_written(option, value, kind, capsys, tmp_path):
    with pytest.raises(SystemExit) as exit_info:
        src.report.main([option, value, "--runs", str(tmp_path / "runs"), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and f"argument {option}: invalid {kind} value: '{value}'" in err
    assert not list(tmp_path.iterdir())


RUN_FILE_CASES = {  # command, damaged file in the finished run -> what the one-line error names
    "cost, metrics": (src.cost, "metrics.json", "metrics.json is missing or damaged"),
    "stability, metrics": (src.stability, "metrics.json", "metrics.json is missing or damaged"),
    "stability, checkpoint": (src.stability, "best checkpoint", "ckpt is not a readable checkpoint"),
    "rerun, metrics": (src.run, "metrics.json", "metrics.json is missing or damaged"),
}


@pytest.mark.parametrize("case", sorted(RUN_FILE_CASES))
def test_a_damaged_file_of_a_finished_run_is_named(case, world, monkeypatch, capsys, tmp_path):
    _, data, runs = world
    module, damaged, message = RUN_FILE_CASES[case]
    run_dir = tmp_path / "runs" / "elastic_beam" / "tiny" / "piers-none" / "seed0"
    shutil.copytree(runs["piers"].parent.parent, run_dir)
    if damaged == "best checkpoint":
        damaged = Path("checkpoints") / json.loads((run_dir / "metrics.json").read_text())["best_checkpoint"]
    (run_dir / damaged).write_bytes(b"\x00 damaged")
    before = snapshot(tmp_path)
    where = [f"hydra.run.dir={run_dir}", "hydra.output_subdir=null"] if module is src.run else [
        f"paths.results_dir={tmp_path}"]
    got, err = invoke(module, ["scale=tiny", f"paths.data_dir={data}", *where], monkeypatch, capsys)
    assert got == 2 and message in err and str(run_dir) in err and len(err.strip().splitlines()) == 1
    assert snapshot(tmp_path) == before
