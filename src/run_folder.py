"""Reading a run folder's files (``metrics.json``, the checkpoints, ``rollouts.h5``) for
the commands that use finished runs: a missing or damaged file is one error naming it."""

from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator

import h5py

from src.errors import DataError

if TYPE_CHECKING:
    from src.models.module import SimulatorModule

REPAIR = "rerun its run with overwrite=true"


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
