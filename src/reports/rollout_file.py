"""Reading a run's ``rollouts.h5`` (written by ``src.evaluate``) for the figures and the
vibration report: a missing or damaged file is one error naming it, not an h5py traceback."""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import h5py

from src.errors import DataError


@contextmanager
def open_rollouts(run_dir: str | Path) -> Iterator[h5py.File]:
    path = Path(run_dir) / "rollouts.h5"
    try:
        with h5py.File(path, "r") as f:
            yield f
    except (OSError, KeyError) as exc:
        raise DataError(f"{path} is missing or damaged ({exc}); rerun its run with overwrite=true") from None
