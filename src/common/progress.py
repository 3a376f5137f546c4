"""Progress bars for a person at a terminal, and none in CI or when output goes to a file:
Lightning's (``trainer.enable_progress_bar: ${interactive:}``) and tqdm's for data
generation and rollouts alike."""

from __future__ import annotations

import os
import sys
from collections.abc import Iterable
from typing import TypeVar

from tqdm import tqdm

T = TypeVar("T")


def interactive() -> bool:
    return sys.stdout.isatty() and not os.environ.get("CI")


def progress(items: Iterable[T] | None, what: str, total: int | None = None) -> tqdm:
    """A tqdm bar named ``what`` over ``items`` (or counting to ``total`` by ``update``),
    shown where ``interactive()``; elsewhere it only passes the items on."""
    return tqdm(items, desc=what, total=total, disable=not interactive(), leave=False, dynamic_ncols=True)
