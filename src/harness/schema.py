"""The run's own values declared once: pydantic models of the seed, the threads and the
``train``, ``model`` and ``eval`` groups, checked (src/common/schema.py ``check``) as a
run is composed, before any data are read. A size a network may lack (``Net``) defaults
to None, which pydantic does not validate, while a null given on the command line is
refused."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, NonNegativeFloat, NonNegativeInt, PositiveFloat, PositiveInt, model_validator

from src.common.schema import Group
from src.data.trajectories import FIRST_START


def _after_history(key: str, starts: list[int]) -> None:
    if min(starts) < FIRST_START:
        raise ValueError(f"{key}={starts}: a rollout needs two recorded steps before its start")


class Train(Group):
    max_steps: PositiveInt
    val_every: PositiveInt
    log_every: PositiveInt
    stride: PositiveInt
    val_horizon: PositiveInt
    checkpoint_by: Literal["val/rollout_rmse", "val/stable_one_step_rmse"]  # logged by src/models/module.py
    val_starts: Annotated[list[PositiveInt], Field(min_length=1)]
    val_steps: PositiveInt
    lr_start: PositiveFloat
    lr_end: PositiveFloat
    lr_hold: Annotated[float, Field(ge=0, lt=1)]  # the run's share at lr_start: some decay must be left
    gradient_clip: NonNegativeFloat
    nonfinite: Literal["stop", "skip"]

    @model_validator(mode="after")
    def _history_before_starts(self) -> Train:
        _after_history("train.val_starts", self.val_starts)
        return self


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
    relative: bool = False  # std in proportion to each window's own motion (a model may leave it out)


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
    budget: PositiveFloat = 1.0  # optional: training steps as a multiple of train.max_steps (training_steps)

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
        _after_history("eval.starts", self.starts)
        return self


class Run(Group):
    seed: NonNegativeInt
    threads: NonNegativeInt | None  # 0 or null: torch's default
    eval: Eval  # before train: train.val_starts defaults to eval.starts, whose error names the key a user set
    train: Train
    model: Model
