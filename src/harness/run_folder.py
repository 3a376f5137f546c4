"""Where a run lives and what its folder holds.

A run's identity is its whole resolved config, less what only says where or how fast it
goes (``NOT_RESULTS``). Its folder is

    <results_dir>/runs/[sweeps/<study>/]<scene>/<scale>/<model>-<ablation>[,<overrides>]-<hash>/seed<seed>/

where ``<hash>`` is the identity without the seed, so that the seeds of one setting sit
side by side, and ``<overrides>`` are the command-line values that made it (readable,
shortened; the hash is what tells runs apart). Two configs never share a folder, and
running the same config again finds its finished run there. A multirun's own record
(Hydra's ``multirun.yaml`` and one line per job) goes to ``results/runs/multirun/<time>/``.

The commands that use finished runs read ``metrics.json``, the checkpoints and
``rollouts.h5`` through this module: a missing or damaged file is one error naming it.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator

import h5py
from hydra.experimental.callback import Callback
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from src.common.atomic import write_text
from src.common.errors import ConfigError, DataError
from src.harness.config import without_keys

if TYPE_CHECKING:
    from src.models.module import SimulatorModule

REPAIR = "rerun its run with overwrite=true"
STUDIES = "sweeps"  # runs/<STUDIES>/<study>/...: the runs of a study, reported on their own
# Keys that say where or how fast a run goes, how its checkpoints are kept or how it is
# reported, not what it computes; model.settings is the table the model's values were read
# from (the values count).
NOT_RESULTS = ("paths", "threads", "ckpt_path", "overwrite", "optimized_horizon", "logger", "sweep", "model.settings",
               "callbacks.latest_checkpoint")
IN_PATH = ("data", "scale", "model", "ablation", "seed")  # choices the folder's path names already
# Overrides that pick or place runs rather than change one (their effect is in the config).
PLACING = ("experiment", "sweeps", "launcher", *NOT_RESULTS)
NAME_LENGTH = 60  # characters of overrides in a folder name; the hash tells longer ones apart
HASH_LENGTH = 8


def config_hash(cfg: DictConfig, ignore: tuple[str, ...] = (), length: int = 16) -> str:
    """Hash of everything in a run's config that can change its results. The folders of
    ``paths`` count by name, not place (``<output_dir>/checkpoints``), so a results folder
    moved or copied elsewhere holds the same runs."""
    plain = OmegaConf.to_container(cfg, resolve=False)
    plain.pop("hydra", None)
    named = OmegaConf.create(plain)
    named.paths = {key: f"<{key}>" for key in plain.get("paths", {})}
    kept = without_keys(OmegaConf.to_container(named, resolve=True), (*NOT_RESULTS, *ignore))
    return hashlib.sha256(json.dumps(kept, sort_keys=True, default=str).encode()).hexdigest()[:length]


def result_overrides(task: list[str]) -> dict[str, str]:
    """The command-line overrides (``key=value``) that change what a run computes and that
    its folder's path does not name already: the swept and the set keys of a sweep."""
    found = {}
    for override in task:
        key, _, value = override.partition("=")
        key = key.lstrip("+~")
        if key in IN_PATH or any(key == p or key.startswith(f"{p}.") for p in PLACING):
            continue
        found[key] = value
    return dict(sorted(found.items()))


def run_dir(root: DictConfig) -> Path:
    """A run's folder from its composed config, Hydra's part included."""
    hydra = root.hydra
    overrides = result_overrides(list(hydra.overrides.task))
    named = ",".join(f"{k.rsplit('.', 1)[-1]}={v}" for k, v in overrides.items())
    named = "".join(c for c in named.replace("/", "_") if not c.isspace())[:NAME_LENGTH]
    setting = f"{root.model.name}-{root.ablation.name}" + (f",{named}" if named else "")
    setting += f"-{config_hash(root, ignore=('seed',), length=HASH_LENGTH)}"
    base = Path(root.paths.results_dir) / "runs"
    if root.sweep.get("study"):
        base = base / STUDIES / str(hydra.runtime.choices.sweeps)
    return base / str(root.data.name) / str(root.scale.name) / setting / f"seed{root.seed}"


@contextmanager
def held(out: Path) -> Iterator[None]:
    """The run folder ``out`` for this process alone while it trains: a second job of the
    same config (a sweep listing it twice, run in parallel) is refused instead of writing
    into the same files. The lock goes with the process, however it ends."""
    out.mkdir(parents=True, exist_ok=True)
    with open(out / ".lock", "w") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ConfigError(f"{out} is in use by another job of the same config; run it once") from None
        yield


class SweepRecord(Callback):
    """Each job of a multirun, listed in its sweep's folder beside Hydra's
    ``multirun.yaml`` (``jobs/<num>.yaml``: the job's overrides and run folder), so that
    ``python -m src.report <sweep folder>`` finds exactly that sweep's runs."""

    def on_job_start(self, config: DictConfig, **kwargs: Any) -> None:
        hydra = config.hydra
        if hydra.mode != RunMode.MULTIRUN:
            return
        job = {"run_dir": str(hydra.runtime.output_dir), "overrides": list(hydra.overrides.task)}
        write_text(Path(hydra.sweep.dir) / "jobs" / f"{hydra.job.num}.yaml", OmegaConf.to_yaml(job))


def sweep_runs(sweep_dir: Path) -> list[Path]:
    """The run folders of a multirun's jobs, from its record."""
    jobs = sorted((sweep_dir / "jobs").glob("*.yaml"), key=lambda p: int(p.stem) if p.stem.isdigit() else -1)
    try:
        return [Path(OmegaConf.load(p).run_dir) for p in jobs]
    except Exception as exc:  # noqa: BLE001 - unreadable, not YAML, or no run_dir: a damaged record
        raise DataError(f"{sweep_dir}/jobs is damaged ({exc})") from None


def read_metrics(path: str | Path) -> dict[str, Any]:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:  # ValueError: not JSON, or not text
        raise DataError(f"{path} is missing or damaged ({exc}); {REPAIR}") from None


def load_trained(path: str | Path) -> SimulatorModule:
    """A run's trained module from its checkpoint, on the CPU, in evaluation mode."""
    from src.models.module import SimulatorModule  # here: the reports read run files without Lightning

    try:
        return SimulatorModule.load_from_checkpoint(path, map_location="cpu").eval()
    except Exception as exc:  # noqa: BLE001 - whatever fails to load is not a usable checkpoint
        first = str(exc).strip().splitlines()[:1]  # torch's unpickling errors run to several lines
        reason = ": ".join([type(exc).__name__, *first])
        raise DataError(f"{path} is not a readable checkpoint ({reason}); {REPAIR}") from None


@contextmanager
def open_rollouts(run_dir: str | Path) -> Iterator[h5py.File]:
    path = Path(run_dir) / "rollouts.h5"
    try:
        with h5py.File(path, "r") as f:
            yield f
    except (OSError, KeyError) as exc:
        raise DataError(f"{path} is missing or damaged ({exc}); {REPAIR}") from None
