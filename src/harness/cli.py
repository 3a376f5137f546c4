"""Entry-point plumbing shared by the ``python -m src.*`` commands: every error a user can
cause ends the command with one line on stderr and exit status 2."""

from __future__ import annotations

import functools
import os
import sys
from typing import Any, Callable, TypeVar

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode

from src.common.errors import ConfigError, HarnessError
from src.harness.config import CONF, CONFIG_ERRORS, check_composition, one_line

T = TypeVar("T")


def user_errors(fn: Callable[..., T]) -> Callable[..., T]:
    """Report a HarnessError as one line on stderr and exit with status 2."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except HarnessError as exc:
            _refuse(str(exc))

    return wrapper


def command(config_name: str) -> Callable[[Callable[[Any], T]], Callable[[], T | None]]:
    """``@hydra.main`` on ``conf/<config_name>.yaml`` for a task, with the task's
    HarnessErrors and Hydra's own config errors each reported in one line. Hydra would
    print its config errors in several lines with a hint about HYDRA_FULL_ERROR; a user who
    sets that variable gets Hydra's full report as usual. In a multirun a failed job does
    not stop the others: Hydra runs them all, then raises the first failure, reported here."""

    def wrap(task: Callable[[Any], T]) -> Callable[[], T | None]:
        full_report = {"asked": False}

        @functools.wraps(task)
        def job(cfg: Any) -> T:
            # Config errors met inside the task (a network's constructor refusing its
            # arguments at instantiation) are reported as the task's own.
            try:
                check_composition(cfg)
                return task(cfg)
            except CONFIG_ERRORS as exc:
                if full_report["asked"]:
                    raise
                error: HarnessError = ConfigError(one_line(exc))
            except HarnessError as exc:
                error = exc
            if HydraConfig.get().mode == RunMode.MULTIRUN:
                raise error  # Hydra names the job in a line of its own and goes on with the others
            _refuse(str(error))  # a single run: one line, not Hydra's second one about the job

        hydra_main = hydra.main(version_base="1.3", config_path=str(CONF), config_name=config_name)(job)

        @functools.wraps(task)
        def main() -> T | None:
            full_report["asked"] = bool(os.environ.get("HYDRA_FULL_ERROR"))
            if full_report["asked"]:
                return user_errors(hydra_main)()
            os.environ["HYDRA_FULL_ERROR"] = "1"  # Hydra raises its errors instead of printing them
            try:
                return user_errors(hydra_main)()
            except CONFIG_ERRORS as exc:
                _refuse(one_line(exc))
            finally:
                os.environ.pop("HYDRA_FULL_ERROR", None)

        return main

    return wrap


def positive_int(text: str) -> int:
    """An option's positive integer; argparse names the option and this type if it fails."""
    value = int(text)
    if value < 1:
        raise ValueError(text)
    return value


def fraction(text: str) -> float:
    """An option's number in (0, 1]."""
    value = float(text)
    if not 0 < value <= 1:
        raise ValueError(text)
    return value


def _refuse(message: str) -> None:
    print(f"error: {message}", file=sys.stderr)
    sys.exit(2)
