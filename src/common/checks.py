"""Config value checks that fail with one line naming the key."""

from __future__ import annotations

from typing import Any, Iterable, Sequence

from src.common.errors import ConfigError


def positive(node: Any, key: str, where: str, integer: bool = False) -> float:
    """``node[key]`` as a positive number (an int when ``integer``)."""
    return positive_value(node.get(key) if hasattr(node, "get") else None, f"{where}.{key}", integer)


def positive_value(value: Any, label: str, integer: bool = False) -> float:
    if not (_is_number(value, integer) and value > 0):
        kind = "a positive integer" if integer else "a positive number"
        raise ConfigError(f"{label}={value!r} must be {kind}")
    return int(value) if integer else float(value)


def non_negative(node: Any, key: str, where: str) -> float:
    return non_negative_value(node.get(key), f"{where}.{key}")


def non_negative_value(value: Any, label: str, integer: bool = False) -> float:
    if not (_is_number(value, integer) and value >= 0):
        raise ConfigError(f"{label}={value!r} must be {'an integer' if integer else 'a number'} >= 0")
    return int(value) if integer else float(value)


def positive_integers(value: Any, label: str, count: int | None = None) -> list[int]:
    """A non-empty list of positive integers, ``count`` of them where given."""
    values = list(value) if isinstance(value, Sequence) and not isinstance(value, str) else []
    length_ok = bool(values) if count is None else len(values) == count
    if not length_ok or not all(_is_number(v, True) and v > 0 for v in values):
        what = "a non-empty list of" if count is None else str(count)
        raise ConfigError(f"{label}={value!r} must be {what} positive integers")
    return [int(v) for v in values]


def within(node: Any, key: str, where: str, high: float, closed: bool = False) -> float:
    """``node[key]`` as a number in ``[0, high)``, or ``[0, high]`` when ``closed``."""
    value = node.get(key)
    if not (_is_number(value, False) and 0 <= value and (value <= high if closed else value < high)):
        raise ConfigError(f"{where}.{key}={value!r} must be a number in [0, {high:g}{']' if closed else ')'}")
    return float(value)


def one_of(value: Any, choices: Iterable[Any], where: str) -> Any:
    choices = list(choices)
    if value not in choices:
        raise ConfigError(f"{where}={value!r} is unknown; expected one of {', '.join(map(str, choices))}")
    return value


def span(node: Any, key: str, where: str) -> tuple[float, float]:
    """A ``[low, high]`` pair of positive numbers with low <= high."""
    value = node.get(key)
    try:
        low, high = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}.{key}={value!r} must be a [low, high] pair of numbers") from None
    if not 0 < low <= high:
        raise ConfigError(f"{where}.{key}={[low, high]} must satisfy 0 < low <= high")
    return low, high


def _is_number(value: Any, integer: bool) -> bool:
    """An int or float (not a bool), whole if ``integer``."""
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    return number and (not integer or float(value).is_integer())
