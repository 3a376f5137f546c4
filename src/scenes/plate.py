"""Plate scene (paper Sec. 4.3, Table 4): a thin elastic plate clamped along one short
edge, under random nodal forces in x, y and z at every node, integrated by the nonlinear
shell of ``src.physics.shell`` from its static equilibrium under gravity.

Recorded per trajectory and data step: nodal displacement (x, y, z) from the flat
reference, velocity, acceleration, external load, and the von Mises stress per node.
Static fields follow the MeshGraphNets conventions (``mesh_pos``, ``cells``,
``node_type``).
"""

from __future__ import annotations

import math
import time
from typing import Annotated, Any, Iterator, Literal

import numpy as np
from omegaconf import OmegaConf
from pydantic import Field, PositiveFloat, PositiveInt

from src.common.errors import ConfigError
from src.common.schema import Group, Span, check
from src.data.h5 import Schema, SplitPlan
from src.physics.explicit import CentralDifference, energy_balance_error, simulate
from src.physics.memory import keep_freed_memory
from src.physics.modal import choose_substep, highest_frequency
from src.physics.shell import DOFS, NODE_CLAMPED, NODE_NORMAL, ShellModel, rectangle_mesh
from src.scenes.mesh_fields import MESH_SCHEMA
from src.scenes.schema import Split, StructureData
from src.scenes.structure import StructureSetup, cached_setup, response, split_size, structure_setup

# Bump when the solver's output for an unchanged config changes: cached data is keyed on it.
VERSION = 1

FORCING = "external_force"  # the recorded field that drives a trajectory (see ``respond``)

SCHEMA: Schema = {
    **MESH_SCHEMA,
    "external_force": (("trajectory", "time", "node", 3), "float32"),
    "stress": (("trajectory", "time", "node"), "float32"),  # von Mises, Pa
    "load_scale": (("trajectory",), "float64"),  # std of the nodal forces, N
}

# Which edge of the rectangle is clamped: (mesh coordinate, at its low or high end).
CLAMPS = {"x_min": (0, False), "x_max": (0, True), "y_min": (1, False), "y_max": (1, True), "none": None}


PoissonRatio = Annotated[float, Field(ge=0, lt=0.5)]  # 0.5: incompressible, no plane-stress shell


class Geometry(Group):
    length: PositiveFloat  # m, along x
    width: PositiveFloat  # m, along y
    thickness: PositiveFloat  # m


class Mesh(Group):
    length_divisions: PositiveInt
    width_divisions: PositiveInt


class Supports(Group):
    clamped_edge: Literal[tuple(CLAMPS)]  # type: ignore[valid-type]


class Material(Group):
    youngs_modulus: PositiveFloat
    poissons_ratio: PoissonRatio
    density: PositiveFloat


class WhiteNoise(Group):
    dofs: Annotated[list[Literal[DOFS]], Field(min_length=1)]  # type: ignore[valid-type]
    force_std: Span  # N per node and direction
    stratified: bool  # trajectory k of a split's n draws its std from the k-th of n equal log-bins


class Loads(Group):
    white_noise: WhiteNoise


class PlateSplit(Split):
    load: Literal["white_noise"]


class Data(StructureData):
    geometry: Geometry
    mesh: Mesh
    supports: Supports
    material: Material
    loads: Loads
    splits: dict[str, PlateSplit]


def build_model(data: Any) -> ShellModel:
    check(Data, data, "data")
    keep_freed_memory(bool(data.solver.get("keep_freed_memory")))  # the opt-in: process-wide
    g, mesh, mat = data.geometry, data.mesh, data.material
    length, width = float(g.length), float(g.width)
    pos, cells = rectangle_mesh(length, width, int(mesh.length_divisions), int(mesh.width_divisions))
    clamp = CLAMPS[data.supports.clamped_edge]
    clamped = np.zeros(pos.shape[0], dtype=bool)
    if clamp is not None:
        axis, high = clamp
        end = (length, width)[axis] if high else 0.0
        clamped = np.isclose(pos[:, axis], end, rtol=0.0, atol=1e-9 * max(length, width))
    return ShellModel(
        pos,
        cells,
        thickness=float(g.thickness),
        youngs_modulus=float(mat.youngs_modulus),
        poissons_ratio=float(mat.poissons_ratio),
        density=float(mat.density),
        clamped=clamped,
    )


def setup(data: Any) -> StructureSetup:
    """Model, stable substep, damping and static equilibrium for a plate config."""
    return cached_setup(data, _setup, ("loads",))


def _setup(data: Any) -> StructureSetup:
    model = build_model(data)
    if not model.clamped.any():
        raise ConfigError("data.supports.clamped_edge=none leaves the plate free to move as a rigid body")
    return structure_setup(data, model, "plate")


def sample_loads(
    data: Any, seed: int, first: int, count: int, steps: int, model: ShellModel, total: int
) -> tuple[np.ndarray, np.ndarray]:
    """White-noise nodal forces ``(count, T, N, 3)`` for trajectories ``first ..
    first+count`` of a split of ``total`` and their standard deviations: fresh Gaussian
    forces at every data step on every free node in the listed directions, one std per
    trajectory drawn log-uniformly, over the whole span or, ``stratified``, within the
    trajectory's own of ``total`` equal bins of it (so that a split of four trajectories
    still spans the three decades). Each trajectory has its own generator seeded by
    (seed, index), so a data set does not depend on how trajectories are batched."""
    cfg = data.loads.white_noise
    dofs = [DOFS.index(d) for d in cfg.dofs]
    low, high = math.log(cfg.force_std[0]), math.log(cfg.force_std[1])
    mask = np.zeros((model.n_nodes, 3))
    mask[:, dofs] = 1.0
    mask *= ~model.fixed
    force = np.empty((count, steps, model.n_nodes, 3))
    scale = np.empty(count)
    for i in range(count):
        rng = np.random.default_rng([seed, first + i])
        u = (first + i + rng.uniform()) / total if cfg.stratified else rng.uniform()
        scale[i] = math.exp(low + u * (high - low))
        force[i] = scale[i] * rng.standard_normal((steps, model.n_nodes, 3)) * mask
    return force, scale


def plan_split(data: Any, split: str) -> SplitPlan:
    """How to generate one split; integration happens lazily, chunk by chunk."""
    check(Data, data, "data")
    size = split_size(data, split)
    load_kind = str(data.splits[split].load)
    plate = setup(data)
    model = plate.model
    sample_loads(data, size.seed, 0, 1, 2, model, size.trajectories)  # check data.loads before the file is opened

    def chunks() -> Iterator[tuple[int, dict[str, np.ndarray]]]:
        for first in range(0, size.trajectories, size.batch):
            count = min(size.batch, size.trajectories - first)
            force, scale = sample_loads(data, size.seed, first, count, size.steps, model, size.trajectories)
            record = response(plate, force)
            yield (
                first,
                {
                    "displacement": record.displacement,
                    "velocity": record.velocity,
                    "acceleration": record.acceleration,
                    "external_force": force,
                    "stress": nodal_stress(model, record.element_output),
                    "load_scale": scale,
                },
            )

    static = static_fields(model)
    attrs = {
        "dt": plate.dt,
        "gravity": float(data.gravity),
        "substeps": plate.substeps,
        "damping_alpha": plate.stepper.alpha,
        "damping_beta": plate.stepper.beta,
        "natural_frequencies_hz": (plate.frequencies[:6] / (2 * math.pi)).tolist(),
        "load": load_kind,
        "dofs": list(DOFS),
        "node_types": {"normal": NODE_NORMAL, "clamped": NODE_CLAMPED},
        "geometry": OmegaConf.to_container(data.geometry, resolve=True),
        "mesh": OmegaConf.to_container(data.mesh, resolve=True),
        "material": OmegaConf.to_container(data.material, resolve=True),
        "supports": OmegaConf.to_container(data.supports, resolve=True),
    }
    return SplitPlan(size.trajectories, size.steps, static, attrs, chunks())


def static_fields(model: ShellModel) -> dict[str, np.ndarray]:
    """The fields of a split that do not change over time: the mesh and its supports."""
    return {
        "reference_position": model.reference,
        "mesh_pos": model.mesh_pos,
        "cells": model.cells,
        "node_type": np.where(model.clamped, NODE_CLAMPED, NODE_NORMAL),
        "boundary": model.fixed.astype(np.uint8),
        "mass": model.mass,
    }


def nodal_stress(model: ShellModel, element_output: np.ndarray, block: int = 64) -> np.ndarray:
    """Von Mises stress per node ``(B, T, N)`` float32 from the recorded per-triangle
    membrane stresses and moments ``(B, T, E, 6)``, a few time steps at a time to bound
    the float64 temporaries."""
    batch, steps = element_output.shape[:2]
    out = np.empty((batch, steps, model.n_nodes), dtype=np.float32)
    for t in range(0, steps, block):
        out[:, t : t + block] = model.nodal_von_mises(element_output[:, t : t + block])
    return out


def respond(data: Any, forcing: np.ndarray) -> np.ndarray:
    """Displacements ``(B, T, N, 3)`` under given nodal loads (the ``FORCING`` field of
    another discretisation's trajectories, transferred to this mesh)."""
    return response(setup(data), forcing).displacement


def energy_error(data: Any, forcing: np.ndarray) -> float:
    """Largest violation of the energy balance over a replay of ``forcing``, relative to
    the largest energy involved."""
    return float(energy_balance_error(response(setup(data), forcing, track_energy=True).energy).max())


def substep_cost(data: Any, batch: int, timed: int) -> tuple[float, int]:
    """Seconds per trajectory and substep on ``data``'s mesh (``timed`` substeps of
    ``batch`` trajectories from the flat plate: a substep costs the same in any state)
    and the substeps per data step at the undamped stable limit. Matrix-free, for meshes
    too large to make data on in a benchmark's time."""
    model = build_model(data)
    dt = float(data.dt)
    omega = highest_frequency(model, float(data.solver.fd_step))
    substeps = choose_substep(dt, 2.0 / omega, float(data.solver.courant), None)
    stepper = CentralDifference(model, dt / substeps, 1.0)  # the damping's value does not change the cost
    rest = np.zeros((batch, *model.mass.shape))
    begin = time.perf_counter()
    simulate(stepper, rest, model.initial_state(batch), np.zeros((batch, 2, *model.mass.shape)),
             model.body_force(float(data.gravity)), timed)
    return (time.perf_counter() - begin) / (batch * (timed + 1)), substeps


def solve_seconds(data: Any, split: str, steps: int) -> float:
    """Wall time of the solver integrating a split's trajectories for ``steps`` steps,
    batched as in generation; setup (modal analysis, equilibrium) is not counted."""
    return plan_split(OmegaConf.merge(data, {"steps": steps}), split).solve_seconds()
