"""Entry-point plumbing shared by the ``python -m src.*`` commands."""

from __future__ import annotations

import functools
import sys
from typing import Callable, TypeVar

from src.errors import HarnessError
from src.memory import keep_freed_memory

T = TypeVar("T")


def command(fn: Callable[..., T]) -> Callable[..., T]:
    """A command's main: run under the process's allocator policy (``src.memory``), a
    HarnessError reported as one line on stderr with exit status 2."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        keep_freed_memory()
        try:
            return fn(*args, **kwargs)
        except HarnessError as exc:
            print(f"error: {exc}", file=sys.stderr)
            sys.exit(2)

    return wrapper
