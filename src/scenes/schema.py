"""What a scene's ``data`` config holds, declared as pydantic models: the parts the scenes
share (a split's size, the explicit solver, structural damping); each scene module
declares its own ``Data`` from them and checks it (src/common/schema.py ``check``) before
it builds or writes anything. Checks that need the built model (a support's node, the
damped modes, the stable substep) stay where the model is built."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, NonNegativeFloat, NonNegativeInt, PlainValidator, PositiveFloat, PositiveInt

from src.common.schema import Group

Steps = Annotated[int, Field(ge=3)]  # recorded states per trajectory: two history steps and a target
Courant = Annotated[float, Field(gt=0, le=1)]  # a fraction of the stable limit


def _auto_or_seconds(value: Any) -> Any:
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if value == "auto" or (number and value > 0):
        return value
    raise ValueError("must be auto or a positive number of seconds")


Substep = Annotated[Literal["auto"] | float, PlainValidator(_auto_or_seconds)]  # one line for either form


class Split(Group):
    trajectories: PositiveInt
    seed: NonNegativeInt  # with a trajectory's index, seeds its own generator


class Equilibrium(Group):  # dynamic relaxation to the static state under gravity
    ramp_periods: PositiveFloat
    tolerance: PositiveFloat
    max_periods: PositiveFloat


class Solver(Group):
    substep: Substep
    courant: Courant
    batch: PositiveInt
    fd_step: PositiveFloat
    keep_freed_memory: bool = False


class StructureSolver(Solver):
    equilibrium: Equilibrium


class StructureDamping(Group):
    ratio: NonNegativeFloat
    kind: Literal["rayleigh", "mass"]
    modes: Annotated[list[PositiveInt], Field(min_length=2, max_length=2)]  # 1-based, increasing


class StructureData(Group):  # what the beam and the plate share, integrated by src/scenes/structure.py
    damping: StructureDamping
    gravity: NonNegativeFloat  # m/s^2, along the scene's downward axis
    dt: PositiveFloat  # s between recorded states
    steps: Steps
    solver: StructureSolver
