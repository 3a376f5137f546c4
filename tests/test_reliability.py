"""Nothing lost, nothing silently wrong: killed runs resume to the same result,
finished runs are not repeated, results are written atomically, training stops on
NaN, and a full disk fails clearly."""
from __future__ import annotations

import errno
import json
import signal
import subprocess
import sys

import pytest
import torch

import src.run
from src.common.atomic import write_text
from src.common.errors import ConfigError, OutputError, TrainingError
from src.common.provenance import ROOT
from src.models.module import SimulatorModule
from src.run import train_and_evaluate
from tests.conftest import compose_config, run_main

PY = sys.executable


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("data")


def tiny(tmp_path, data_dir, *overrides):
    paths = [f"paths.data_dir={data_dir}", f"paths.output_dir={tmp_path}"]
    return compose_config("run", ["scale=tiny", *paths, *overrides])


def run_command(data_dir, out, *extra):
    return ["-m", "src.run", "model=baseline1", "scale=tiny", f"paths.data_dir={data_dir}", "train.max_steps=240",
            "train.val_every=20", f"hydra.run.dir={out}", *extra]


# `python -m src.run ...` that stops at the start of training step 30 (mid-epoch: the last
# checkpoint is step 20's), says so and waits there to be killed.
PAUSED_RUN = """
import sys, time
import src.run
from src.models.module import SimulatorModule
real = SimulatorModule.training_step
def paused(self, batch, batch_idx):
    if self.global_step == 30:
        print("paused at step 30", flush=True)
        time.sleep(600)
    return real(self, batch, batch_idx)
SimulatorModule.training_step = paused
sys.argv = ["src.run", *sys.argv[1:]]
src.run.main()
"""


def killed_when_ready(argv: list[str]) -> None:
    """Start ``python argv``, wait for the line saying it reached its known point, SIGKILL it."""
    proc = subprocess.Popen([PY, *argv], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    for line in proc.stdout:
        if line.startswith("paused") or line.startswith("ready"):
            break
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the process ended before it reached the point to be killed at"


def test_killed_training_resumes_and_ends_with_the_same_metrics(tmp_path, data_dir):
    # Baseline I draws fresh training noise every step, so this also checks that the
    # random state is restored, not only weights, optimiser, schedule and data order.
    reference = subprocess.run([PY, *run_command(data_dir, tmp_path / "reference")], cwd=ROOT, capture_output=True,
                               text=True)
    assert reference.returncode == 0, reference.stderr[-2000:]
    killed = tmp_path / "killed"
    killed_when_ready(["-c", PAUSED_RUN, *run_command(data_dir, killed)[2:]])
    assert not (killed / "metrics.json").exists()
    step = torch.load(killed / "checkpoints" / "last.ckpt", weights_only=False)["global_step"]
    assert step == 20  # killed in the epoch after its last checkpoint
    resumed = subprocess.run([PY, *run_command(data_dir, killed)], cwd=ROOT, capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert "resuming from" in resumed.stdout + resumed.stderr
    a = json.loads((tmp_path / "reference" / "metrics.json").read_text())
    b = json.loads((killed / "metrics.json").read_text())
    # Deterministic CPU training: the resumed run must match to the last bit (tolerance 0).
    assert (a["one_step_rmse"], a["rollout_rmse"], a["train_steps"]) == (
        b["one_step_rmse"], b["rollout_rmse"], b["train_steps"])


def test_the_last_checkpoint_is_the_latest_validations_not_the_best(tmp_path, data_dir, monkeypatch):
    """A killed run resumes from last.ckpt, so it must hold the latest validated state even
    when that validation scored worse than an earlier one (here every one does)."""
    import src.models.module as module_file

    scores = iter(range(1, 1000))
    monkeypatch.setattr(module_file, "rmse", lambda pred, truth: torch.tensor(float(next(scores))))
    cfg = tiny(tmp_path, data_dir, "model=baseline1", "train.max_steps=60", "train.val_every=20")
    metrics = train_and_evaluate(cfg)
    assert metrics["best_checkpoint"] == "step_000020.ckpt"
    assert torch.load(tmp_path / "checkpoints" / "last.ckpt", weights_only=False)["global_step"] == 60
    assert sorted(p.name for p in (tmp_path / "checkpoints").iterdir()) == ["last.ckpt", "step_000020.ckpt"]


def test_the_stable_one_step_criterion_passes_over_validations_whose_rollouts_fail(tmp_path, data_dir, monkeypatch):
    """train.checkpoint_by=val/stable_one_step_rmse (the plate's): the best checkpoint is the
    lowest validation one-step error among the validations whose rollouts stay finite and
    below zero acceleration's. Scripted validations at steps 20..100: one-step errors
    falling 5, 4, 3, 2, 1; rollouts NaN at the 1st and 4th, exact at the 2nd and 3rd, worse
    than zero acceleration at the 5th. The 3rd's checkpoint must be kept."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    import src.models.module as module_file

    nan = lambda truth: torch.full_like(truth, float("nan"))  # noqa: E731
    fates = iter([nan, lambda truth: truth, lambda truth: truth, nan, lambda truth: truth + 1.0])
    one_step = iter([5.0, 4.0, 3.0, 2.0, 1.0])
    epoch_end = SimulatorModule.on_validation_epoch_end

    def scripted_rollout(module, windows, start, steps):
        return next(fates)(windows.displacement[:, start + 1 : start + 1 + steps]), {}

    def scripted_one_step(module):
        module._one_step_sums["one_step_sq"] = next(one_step) ** 2 * module._one_step_sums_count
        epoch_end(module)

    monkeypatch.setattr(module_file, "rollout", scripted_rollout)
    monkeypatch.setattr(SimulatorModule, "on_validation_epoch_end", scripted_one_step)
    cfg = tiny(tmp_path, data_dir, "model=baseline1", "train.max_steps=100", "train.val_every=20",
               "train.checkpoint_by=val/stable_one_step_rmse")
    assert train_and_evaluate(cfg)["best_checkpoint"] == "step_000060.ckpt"
    events = EventAccumulator(str(tmp_path / "tensorboard"), size_guidance={"scalars": 0})
    events.Reload()
    inf = float("inf")
    assert [e.value for e in events.Scalars("val/stable_one_step_rmse")] == [inf, 4.0, 3.0, inf, inf]


def test_a_run_with_no_stable_validation_says_which_checkpoint_it_kept(tmp_path, data_dir, monkeypatch, caplog):
    import src.models.module as module_file

    monkeypatch.setattr(module_file, "rollout", lambda module, windows, start, steps: (
        torch.full_like(windows.displacement[:, start + 1 : start + 1 + steps], float("nan")), {}))
    cfg = tiny(tmp_path, data_dir, "model=baseline1", "train.max_steps=40", "train.val_every=20",
               "train.checkpoint_by=val/stable_one_step_rmse")
    assert train_and_evaluate(cfg)["best_checkpoint"] == "step_000020.ckpt"
    assert "no validation scored a finite val/stable_one_step_rmse (train.checkpoint_by): the checkpoint kept, " \
           "step_000020.ckpt, is the first validation's" in caplog.text


def test_finished_run_is_not_repeated_and_another_config_is_not_overwritten(tmp_path, data_dir):
    first = train_and_evaluate(tiny(tmp_path, data_dir))
    stamp = (tmp_path / "metrics.json").stat().st_mtime_ns
    again = train_and_evaluate(tiny(tmp_path, data_dir))
    assert again["date"] == first["date"] and (tmp_path / "metrics.json").stat().st_mtime_ns == stamp
    with pytest.raises(ConfigError, match="holds a finished run of another config"):
        train_and_evaluate(tiny(tmp_path, data_dir, "train.lr_start=3e-3"))
    assert (tmp_path / "metrics.json").stat().st_mtime_ns == stamp
    redone = train_and_evaluate(tiny(tmp_path, data_dir, "train.lr_start=3e-3", "overwrite=true"))
    assert redone["config"]["train"]["lr_start"] == 3e-3


def test_a_finished_run_moved_to_another_folder_is_still_the_same_run(tmp_path, data_dir):
    # The trainer's, logger's and checkpoints' folders lie inside the run's: moving the run
    # (another clone, rearranged study folders) changes them but not what the run computed.
    first = train_and_evaluate(tiny(tmp_path / "here", data_dir))
    (tmp_path / "here").rename(tmp_path / "there")
    again = train_and_evaluate(tiny(tmp_path / "there", data_dir))
    assert again["date"] == first["date"] and again["config_hash"] == first["config_hash"]
    assert first["config"]["trainer"]["default_root_dir"] == str(tmp_path / "here")


def test_interrupted_multirun_reruns_only_unfinished_jobs(tmp_path, data_dir, capsys):
    args = ["experiment=table2", "scale=tiny", f"paths.data_dir={data_dir}", f"paths.results_dir={tmp_path}",
            "train.max_steps=2"]
    run_main(src.run, *args)
    runs = tmp_path / "runs" / "elastic_beam" / "tiny"
    stamps = {p: p.stat().st_mtime_ns for p in runs.glob("*/seed0/metrics.json")}
    [lost] = runs.glob("piers-zero_hidden,max_steps=2-*/seed0/metrics.json")
    lost.unlink()
    capsys.readouterr()
    run_main(src.run, *args)
    again = capsys.readouterr()
    assert (again.out + again.err).count("already finished") == 4
    for path, stamp in stamps.items():
        assert path.exists() and (path == lost or path.stat().st_mtime_ns == stamp)


# Writes a new version of the file and stops at a known point of the write (half the
# temporary written, or all of it just before the rename), says so and waits to be killed.
WRITER = """
import sys, time
from pathlib import Path
from src.common.atomic import atomic_path
path, stop = Path(sys.argv[1]), sys.argv[2]
with atomic_path(path) as tmp:
    with open(tmp, "w") as f:
        f.write("new version, first half")
        f.flush()
        if stop == "writing":
            print("ready", flush=True)
            time.sleep(600)
        f.write(" and second half")
    if stop == "renaming":
        print("ready", flush=True)
        time.sleep(600)
"""


@pytest.mark.parametrize("stop", ["writing", "renaming"])
def test_a_kill_while_results_are_written_never_leaves_a_truncated_file(tmp_path, stop):
    target = tmp_path / "metrics.json"
    write_text(target, "earlier version")
    killed_when_ready(["-c", WRITER, str(target), stop])
    [caught] = [p for p in tmp_path.iterdir() if p != target]  # the killed write, under its temporary name
    assert caught.name.startswith(".metrics.json.") and caught.read_text().startswith("new version")
    assert target.read_text() == "earlier version"  # the final name holds the whole earlier file
    # The next write clears this host's temporary of a dead writer, not another host's.
    other_host = tmp_path / ".metrics.json.another-host.1.tmp"
    other_host.write_text("another host's live write")
    write_text(target, "next version")
    assert target.read_text() == "next version" and sorted(tmp_path.iterdir()) == [other_host, target]


def test_nan_loss_stops_the_run_naming_step_and_batch(tmp_path, data_dir, monkeypatch):
    real = SimulatorModule.window_loss

    def poisoned(self, batch, train):
        losses = real(self, batch, train)
        if train and self.global_step == 3:
            losses["loss"] = losses["loss"] * float("nan")
        return losses

    monkeypatch.setattr(SimulatorModule, "window_loss", poisoned)
    with pytest.raises(TrainingError, match=r"non-finite loss at training step 3 \(batch \d+; windows \(trajectory"):
        train_and_evaluate(tiny(tmp_path / "stop", data_dir))
    assert not (tmp_path / "stop" / "metrics.json").exists()
    metrics = train_and_evaluate(tiny(tmp_path / "skip", data_dir, "train.nonfinite=skip"))
    assert metrics["one_step_rmse"] == metrics["one_step_rmse"]  # finite: the NaN batch was skipped


def test_nan_gradient_stops_the_run(tmp_path, data_dir, monkeypatch):
    real = SimulatorModule.on_before_optimizer_step

    def poison(self, optimizer):
        if self.global_step == 2:
            next(self.parameters()).grad.fill_(float("inf"))
        real(self, optimizer)

    monkeypatch.setattr(SimulatorModule, "on_before_optimizer_step", poison)
    with pytest.raises(TrainingError, match="non-finite gradient at training step 2"):
        train_and_evaluate(tiny(tmp_path, data_dir))


def test_full_disk_fails_clearly_and_keeps_the_earlier_file(tmp_path, monkeypatch):
    target = tmp_path / "table.md"
    write_text(target, "earlier result\n")

    def no_space(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("src.common.atomic.os.replace", no_space)
    with pytest.raises(OutputError, match=r"table.md: cannot write \(No space left on device\); the files already"):
        write_text(target, "new result\n")
    assert target.read_text() == "earlier result\n"
    assert [p.name for p in tmp_path.iterdir()] == ["table.md"]
