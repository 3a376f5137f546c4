"""The run's own values declared once: pydantic models of the seed, the threads and the
``train``, ``model`` and ``eval`` groups, checked as a run is composed, before any data
are read, with one line naming the first bad key (``check``).

Strict: ``"5"`` is no integer and ``true`` no number. Every group may carry more keys
than declared here (a network's own options, a scene's labels): those are checked where
they are used. A size a network may lack (``Net``) defaults to None, which pydantic does
not validate, while a null given on the command line is refused.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    PositiveInt,
    ValidationError,
    model_validator,
)

from src.common.errors import ConfigError

FIRST_START = 2  # a rollout needs two recorded steps before its start


class Group(BaseModel):
    model_config = ConfigDict(strict=True, extra="allow")


class Train(Group):
    max_steps: PositiveInt
    val_every: PositiveInt
    log_every: PositiveInt
    stride: PositiveInt
    val_horizon: PositiveInt
    lr_start: PositiveFloat
    lr_end: PositiveFloat
    lr_hold: Annotated[float, Field(ge=0, lt=1)]  # the run's share at lr_start: some decay must be left
    gradient_clip: NonNegativeFloat
    nonfinite: Literal["stop", "skip"]


class Net(Group):
    hidden_size: PositiveInt = None  # type: ignore[assignment]
    node_size: PositiveInt = None  # type: ignore[assignment]
    latent: PositiveInt = None  # type: ignore[assignment]
    width: PositiveInt = None  # type: ignore[assignment]
    layers: PositiveInt = None  # type: ignore[assignment]
    message_passing: PositiveInt = None  # type: ignore[assignment]


class Loss(Group):
    acc_weight: PositiveFloat
    force_weight: NonNegativeFloat
    stress_weight: NonNegativeFloat


class Noise(Group):
    std: NonNegativeFloat
    gamma: Annotated[float, Field(ge=0, le=1)]


class Amplitude(Group):
    floor: PositiveFloat
    loss_power: NonNegativeFloat


class FreeRunning(Group):
    steps: NonNegativeInt
    weight: NonNegativeFloat


class Model(Group):
    window: PositiveInt
    batch_size: PositiveInt
    net: Net
    loss: Loss
    noise: Noise
    amplitude: Amplitude | None = None  # optional: a model without it sees raw inputs
    free_running: FreeRunning | None = None  # optional: a model without it is teacher-forced throughout

    @model_validator(mode="after")
    def _some_teacher_forcing(self) -> Model:
        if self.free_running is not None and self.free_running.steps >= self.window:
            raise ValueError(
                f"model.free_running.steps={self.free_running.steps} leaves no teacher-forced step in "
                f"model.window={self.window}"
            )
        return self


class Eval(Group):
    horizons: Annotated[list[PositiveInt], Field(min_length=1)]
    starts: Annotated[list[PositiveInt], Field(min_length=1)]
    divergence_factor: PositiveFloat

    @model_validator(mode="after")
    def _history_before_starts(self) -> Eval:
        if min(self.starts) < FIRST_START:
            raise ValueError(f"eval.starts={self.starts}: a rollout needs two recorded steps before its start")
        return self


class Run(Group):
    seed: NonNegativeInt
    threads: NonNegativeInt | None  # 0 or null: torch's default
    train: Train
    model: Model
    eval: Eval


def check(schema: type[Group], values: Any, where: str = "") -> Any:
    """``values`` (plain containers) as ``schema``, or a ConfigError naming the first bad
    key, ``where`` its prefix (``eval`` for an Eval group)."""
    try:
        return schema.model_validate(values)
    except ValidationError as exc:
        problems = exc.errors(include_url=False)
        more = f" ({len(problems) - 1} more problems)" if len(problems) > 1 else ""
        raise ConfigError(_line(problems[0], where) + more) from None


def _line(problem: dict[str, Any], where: str) -> str:
    if problem["type"] == "value_error":  # our validators' own sentence
        return str(problem["ctx"]["error"])
    key = where
    for part in problem["loc"]:
        key += f"[{part}]" if isinstance(part, int) else (f".{part}" if key else str(part))
    message = problem["msg"][0].lower() + problem["msg"][1:]
    if problem["type"] == "missing":
        return f"{key} is missing: {message}"
    return f"{key}={problem['input']!r}: {message}"
