"""Config values declared as pydantic models and checked in one line naming the first
bad key (``check``): the run's groups (src/harness/schema.py) and each scene's ``data``
(src/scenes/schema.py and the scene modules) are declared this way.

Strict: ``"5"`` is no integer and ``true`` no number. A group may carry more keys than
it declares (labels, report settings): those are read, and checked, where they are used.
"""

from __future__ import annotations

from typing import Annotated, Any, Iterable

from omegaconf import OmegaConf
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, PositiveFloat, ValidationError

from src.common.errors import ConfigError


class Group(BaseModel):
    model_config = ConfigDict(strict=True, extra="allow")


def _ordered(pair: list[float]) -> list[float]:
    if pair[0] > pair[1]:
        raise ValueError("must satisfy low <= high")
    return pair


# a [low, high] range of positive numbers (loads, wind speeds drawn between trajectories)
Span = Annotated[list[PositiveFloat], Field(min_length=2, max_length=2), AfterValidator(_ordered)]


def check(schema: type[BaseModel], values: Any, where: str = "") -> Any:
    """``values`` (a config node, or plain containers) as ``schema``, or a ConfigError
    naming the first bad key, ``where`` its prefix (``data`` for a scene's data)."""
    values = _plain(values)
    if isinstance(values, dict):  # a selection of a config's keys
        values = {key: _plain(value) for key, value in values.items()}
    try:
        return schema.model_validate(values)
    except ValidationError as exc:
        problems = exc.errors(include_url=False)
        more = {1: "", 2: " (and 1 more problem)"}.get(len(problems), f" (and {len(problems) - 1} more problems)")
        raise ConfigError(_line(problems[0], where) + more) from None


def _plain(value: Any) -> Any:
    return OmegaConf.to_container(value, resolve=True) if OmegaConf.is_config(value) else value


def one_of(value: Any, choices: Iterable[Any], where: str) -> Any:
    """``value`` if it is one of ``choices`` (a registry's names), else a ConfigError."""
    choices = list(choices)
    if value not in choices:
        raise ConfigError(f"{where}={value!r} is unknown; expected one of {', '.join(map(str, choices))}")
    return value


def _line(problem: dict[str, Any], where: str) -> str:
    key = where
    for part in problem["loc"]:
        key += f"[{part}]" if isinstance(part, int) else (f".{part}" if key else str(part))
    if problem["type"] == "value_error":  # a validator's own sentence
        reason = str(problem["ctx"]["error"])
        whole_group = isinstance(problem["input"], dict)  # a group's validator names its keys itself
        return reason if whole_group else f"{key}={problem['input']!r}: {reason}"
    message = problem["msg"][0].lower() + problem["msg"][1:]
    if problem["type"] == "missing":
        return f"{key} is missing: {message}"
    return f"{key}={problem['input']!r}: {message}"
