"""Entry-point plumbing shared by the ``python -m src.*`` commands."""

from __future__ import annotations

import functools
import sys
from typing import Callable, TypeVar

from src.errors import HarnessError

T = TypeVar("T")


def user_errors(fn: Callable[..., T]) -> Callable[..., T]:
    """Report a HarnessError as one line on stderr and exit with status 2."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except HarnessError as exc:
            print(f"error: {exc}", file=sys.stderr)
            sys.exit(2)

    return wrapper
