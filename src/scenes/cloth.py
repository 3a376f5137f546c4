"""Cloth scene (paper Sec. 4.4): a flag pinned along its pole in gusty wind under
gravity, in the fields of MeshGraphNets' FLAGSIMPLE.

Each trajectory starts from the flat, stress-free flag at rest (so the displacement
at t0 is zero and ``reference_position`` is the world position at t0) and records
the sag and flapping that follow. Recorded per trajectory and data step:
displacement (x, y, z) from ``reference_position``, velocity and acceleration of the
solver, and the free-stream wind. As in MeshGraphNets the wind is not a model input,
so there is no external force field.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Annotated, Any, Iterator

import numpy as np
from omegaconf import OmegaConf
from pydantic import Field, FiniteFloat, NonNegativeFloat, PositiveFloat, PositiveInt

from src.common.errors import SolverError
from src.common.schema import Group, Span, check
from src.data.h5 import Schema, SplitPlan
from src.physics.cloth import DOFS, Air, ClothModel, drag_rate, energy_balance_error, grid_mesh, simulate
from src.physics.explicit import CentralDifference
from src.physics.memory import keep_freed_memory
from src.physics.modal import choose_substep, highest_frequency, stable_step
from src.scenes.mesh_fields import MESH_SCHEMA
from src.scenes.schema import Solver, Split, Steps
from src.scenes.structure import cached_setup, split_size

# Bump when the solver's output for an unchanged config changes: cached data is keyed on it.
VERSION = 1

FORCING = "wind"  # the recorded field that drives a trajectory (see ``respond``)

SCHEMA: Schema = {
    **MESH_SCHEMA,
    "wind": (("trajectory", "time", 3), "float32"),
}

# The explicit drag is stable well below h * rate = 2; this keeps it accurate too.
_DRAG_STEP_LIMIT = 0.5


class Geometry(Group):
    width: PositiveFloat  # m, away from the pole
    height: PositiveFloat  # m, along the pole
    cells: Annotated[list[PositiveInt], Field(min_length=2, max_length=2)]  # along width, along height


class Material(Group):
    areal_density: PositiveFloat  # kg/m^2
    stretch_stiffness: PositiveFloat  # N/m
    poisson: Annotated[float, Field(ge=0, lt=0.5)]  # 0.5: incompressible, no plane-stress sheet
    bending_stiffness: NonNegativeFloat  # N m


class Damping(Group):  # Rayleigh C = alpha M + beta K
    mass: NonNegativeFloat  # alpha, 1/s
    stiffness: NonNegativeFloat  # beta, s


class AirConfig(Group):
    density: NonNegativeFloat
    normal_drag: NonNegativeFloat
    tangential_drag: NonNegativeFloat


class Wind(Group):
    speed: Span  # m/s, the mean speed's range between trajectories
    spread: NonNegativeFloat  # deg
    gust_intensity: NonNegativeFloat
    gust_time: PositiveFloat  # s
    ramp: NonNegativeFloat  # s


class Data(Group):
    geometry: Geometry
    material: Material
    damping: Damping
    gravity: Annotated[list[FiniteFloat], Field(min_length=3, max_length=3)]  # m/s^2, a world vector
    air: AirConfig
    wind: Wind
    dt: PositiveFloat
    steps: Steps
    solver: Solver
    splits: dict[str, Split]


@dataclass
class ClothSetup:
    """A flag ready to integrate: model, stepper, air and the stable substep."""

    model: ClothModel
    stepper: CentralDifference
    substeps: int
    dt: float
    gravity: np.ndarray  # (3,) m/s^2
    gravity_force: np.ndarray  # (N, 3)
    air: Air
    omega_max: float  # rad/s, highest natural frequency at rest
    limit: float  # s, stable substep of the scheme at rest


def build_model(data: Any) -> ClothModel:
    check(Data, data, "data")
    keep_freed_memory(bool(data.solver.get("keep_freed_memory")))  # the opt-in: process-wide
    g, mat = data.geometry, data.material
    width, height = float(g.width), float(g.height)
    mesh_pos, tri = grid_mesh(width, height, *map(int, g.cells))
    reference = np.stack([mesh_pos[:, 0], np.zeros(len(mesh_pos)), mesh_pos[:, 1]], axis=1)
    return ClothModel(
        mesh_pos,
        tri,
        reference,
        pinned=mesh_pos[:, 0] == 0.0,
        areal_density=float(mat.areal_density),
        stretch_stiffness=float(mat.stretch_stiffness),
        poisson=float(mat.poisson),
        bending_stiffness=float(mat.bending_stiffness),
    )


def setup(data: Any) -> ClothSetup:
    """Model, stable substep and stepper for a cloth config."""
    return cached_setup(data, _setup, ("wind", "report"))


def _setup(data: Any) -> ClothSetup:
    model = build_model(data)
    solver = data.solver
    dt = float(data.dt)
    alpha, beta = float(data.damping.mass), float(data.damping.stiffness)
    gravity = np.array([float(v) for v in data.gravity])
    air = Air(
        density=float(data.air.density),
        normal_drag=float(data.air.normal_drag),
        tangential_drag=float(data.air.tangential_drag),
    )
    omega = highest_frequency(model, float(solver.fd_step))
    limit = stable_step(np.array([omega]), alpha, beta)
    requested = None if solver.substep == "auto" else float(solver.substep)
    substeps = choose_substep(dt, limit, float(solver.courant), requested, "data.solver.substep")
    stepper = CentralDifference(model, dt / substeps, alpha, beta)
    return ClothSetup(model, stepper, substeps, dt, gravity, model.body_force(gravity), air, omega, limit)


def sample_wind(data: Any, seed: int, first: int, count: int, steps: int) -> np.ndarray:
    """Free-stream wind ``(count, T, 3)`` for trajectories ``first .. first+count``: a
    mean of random speed and horizontal direction plus Ornstein-Uhlenbeck gusts in
    every component (stationary from t0), faded in by a half-cosine ramp.

    Each trajectory draws from its own generator seeded by (seed, index), so a data
    set does not depend on how trajectories are batched."""
    cfg = data.wind
    low, high = cfg.speed
    spread = math.radians(float(cfg.spread))
    intensity = float(cfg.gust_intensity)
    tau = float(cfg.gust_time)
    ramp_time = float(cfg.ramp)
    dt = float(data.dt)
    t = np.arange(steps) * dt
    ramp = 0.5 * (1.0 - np.cos(np.pi * np.clip(t / ramp_time, 0.0, 1.0))) if ramp_time > 0 else np.ones(steps)
    keep = math.exp(-dt / tau)  # exact OU update over one data step
    wind = np.empty((count, steps, 3))
    for i in range(count):
        rng = np.random.default_rng([seed, first + i])
        speed = rng.uniform(low, high)
        azimuth = rng.uniform(-spread, spread)
        sigma = intensity * speed
        noise = rng.standard_normal((steps, 3))
        gust = np.empty((steps, 3))
        gust[0] = sigma * noise[0]
        for n in range(1, steps):
            gust[n] = keep * gust[n - 1] + sigma * math.sqrt(1.0 - keep * keep) * noise[n]
        mean = speed * np.array([math.cos(azimuth), math.sin(azimuth), 0.0])
        wind[i] = ramp[:, None] * (mean + gust)
    return wind


def check_drag(cloth: ClothSetup, wind: np.ndarray) -> None:
    """Refuse wind whose explicit drag would be inaccurate or unstable at the substep."""
    peak = float(np.sqrt((wind**2).sum(-1)).max(initial=0.0))
    rate = drag_rate(cloth.air, peak, cloth.model.areal_density)
    if rate * cloth.stepper.h > _DRAG_STEP_LIMIT:
        raise SolverError(
            f"data.wind: gusts up to {peak:.3g} m/s damp the cloth at {rate:.3g} 1/s, too fast for the explicit drag "
            f"at the substep {cloth.stepper.h:.3g} s (needs <= {_DRAG_STEP_LIMIT / rate:.3g} s; data.solver.substep)"
        )


def plan_split(data: Any, split: str) -> SplitPlan:
    """How to generate one split; integration happens lazily, chunk by chunk."""
    check(Data, data, "data")
    size = split_size(data, split)
    cloth = setup(data)
    model = cloth.model

    def chunks() -> Iterator[tuple[int, dict[str, np.ndarray]]]:
        for first in range(0, size.trajectories, size.batch):
            count = min(size.batch, size.trajectories - first)
            wind = sample_wind(data, size.seed, first, count, size.steps)
            check_drag(cloth, wind)
            record = simulate(cloth.stepper, wind, cloth.gravity_force, cloth.air, cloth.substeps)
            yield (
                first,
                {
                    "displacement": record.displacement,
                    "velocity": record.velocity,
                    "acceleration": record.acceleration,
                    "wind": wind,
                },
            )

    static = static_fields(model)
    attrs = {
        "dt": cloth.dt,
        "gravity": cloth.gravity.tolist(),
        "substeps": cloth.substeps,
        "solver": "explicit central differences (leapfrog), explicit aerodynamic drag",
        "stable_substep_s": cloth.limit,
        "max_frequency_hz": cloth.omega_max / (2 * math.pi),
        "damping_alpha": cloth.stepper.alpha,
        "damping_beta": cloth.stepper.beta,
        "dofs": list(DOFS),
        "n_nodes": model.n_nodes,
        "n_cells": len(model.cells),
        "geometry": OmegaConf.to_container(data.geometry, resolve=True),
        "material": OmegaConf.to_container(data.material, resolve=True),
        "air": OmegaConf.to_container(data.air, resolve=True),
        "wind": OmegaConf.to_container(data.wind, resolve=True),
    }
    return SplitPlan(size.trajectories, size.steps, static, attrs, chunks())


def static_fields(model: ClothModel) -> dict[str, np.ndarray]:
    """The fields of a split that do not change over time: the mesh and its handles."""
    return {
        "reference_position": model.reference,
        "mesh_pos": model.mesh_pos,
        "cells": model.cells,
        "node_type": model.node_type,
        "boundary": model.fixed.astype(np.uint8),
        "mass": model.mass,
    }


def respond(data: Any, forcing: np.ndarray) -> np.ndarray:
    """Displacements ``(B, T, N, 3)`` under a given free-stream wind ``(B, T, 3)`` (the
    ``FORCING`` field of another discretisation's trajectories: it has no node axis)."""
    cloth = setup(data)
    check_drag(cloth, forcing)
    return simulate(cloth.stepper, forcing, cloth.gravity_force, cloth.air, cloth.substeps).displacement


def energy_error(data: Any, forcing: np.ndarray) -> float:
    """Largest violation of the energy balance over a replay of the wind ``forcing``,
    relative to the largest energy involved."""
    cloth = setup(data)
    record = simulate(cloth.stepper, forcing, cloth.gravity_force, cloth.air, cloth.substeps, track_energy=True)
    return float(energy_balance_error(record.energy).max())


def substep_cost(data: Any, batch: int, timed: int) -> tuple[float, int]:
    """Seconds per trajectory and substep on ``data``'s mesh (``timed`` substeps of
    ``batch`` flags in still air, drag included: a substep costs the same in any state)
    and the substeps per data step its stable limit demands."""
    cloth = setup(data)  # matrix-free already: the highest frequency by Lanczos
    begin = time.perf_counter()
    simulate(cloth.stepper, np.zeros((batch, 2, 3)), cloth.gravity_force, cloth.air, timed)
    return (time.perf_counter() - begin) / (batch * (timed + 1)), cloth.substeps


def solve_seconds(data: Any, split: str, steps: int) -> float:
    """Wall time of the solver integrating a split's trajectories for ``steps`` steps,
    batched as in generation; setup (the highest frequency) is not counted."""
    return plan_split(OmegaConf.merge(data, {"steps": steps}), split).solve_seconds()
