"""Beam scenes (paper Sec. 4.1-4.2): a simply supported beam under random nodal loads,
integrated by the VFIFE solver from static equilibrium under gravity.

Recorded per trajectory and data step: nodal displacement (x, y, rotation) from the
stress-free straight reference, velocity, acceleration, external load, and each
element's end forces on its sender and receiver node in the global frame.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Iterator, Literal

import numpy as np
from omegaconf import OmegaConf
from pydantic import Field, NonNegativeInt, PositiveFloat, PositiveInt, model_validator

from src.common.errors import ConfigError
from src.common.schema import Group, Span, check
from src.data.h5 import Schema, SplitPlan
from src.physics.beam import DOFS, BeamModel, ElementState
from src.physics.explicit import energy_balance_error
from src.physics.materials import make_material
from src.scenes.schema import Split, StructureData
from src.scenes.structure import StructureSetup, cached_setup, response, split_size, structure_setup

# Bump when the solver's output for an unchanged config changes: cached data is keyed on it.
VERSION = 2

FORCING = "external_force"  # the recorded field that drives a trajectory (see ``respond``)

SCHEMA: Schema = {
    "reference_position": (("node", 2), "float64"),
    "elements": (("element", 2), "int64", "index:node"),
    "boundary": (("node", 3), "uint8", "flag"),
    "mass": (("node", 3), "float64"),
    "displacement": (("trajectory", "time", "node", 3), "float64"),
    "velocity": (("trajectory", "time", "node", 3), "float32"),
    "acceleration": (("trajectory", "time", "node", 3), "float32"),
    "external_force": (("trajectory", "time", "node", 3), "float32"),
    "internal_force": (("trajectory", "time", "element", 6), "float32"),
    "load_node": (("trajectory",), "int64", "index:node"),
    "load_dof": (("trajectory",), "int64"),
    "load_scale": (("trajectory",), "float64"),
    "residual_plastic_strain": (("trajectory",), "float64"),  # largest |plastic strain| at the end
}


Dof = Literal[DOFS]  # type: ignore[valid-type]


class Geometry(Group):
    length: PositiveFloat  # m
    elements: PositiveInt
    area: PositiveFloat  # m^2
    inertia: PositiveFloat  # m^4


class Support(Group):
    node: int  # from the end where negative; checked against the element count when built
    fix: list[Dof]


class Material(Group):
    model: Literal["elastic", "bilinear"]
    youngs_modulus: PositiveFloat
    density: PositiveFloat
    hardening_modulus: PositiveFloat | None = None  # bilinear only
    yield_stress: PositiveFloat | None = None
    hardening: Literal["kinematic", "isotropic"] | None = None

    @model_validator(mode="after")
    def _plastic_needs_its_curve(self) -> Material:
        missing = [k for k in ("hardening_modulus", "yield_stress", "hardening") if getattr(self, k) is None]
        if self.model == "bilinear" and missing:
            raise ValueError(f"data.material.model=bilinear needs data.material.{', '.join(missing)}")
        return self


class Section(Group):  # Gauss-Lobatto fibre points: both ends are points, so at least 2
    depth_points: Annotated[int, Field(ge=2)]
    length_points: Annotated[int, Field(ge=2)]


class WhiteNoise(Group):
    dofs: Annotated[list[Dof], Field(min_length=1)]
    force_std: Span  # N
    moment_std: Span  # N m


class Sine(Group):
    node: NonNegativeInt  # checked against the node count when the loads are drawn
    dof: Dof
    frequency: PositiveFloat  # Hz
    amplitude: Span  # N


class Loads(Group):
    white_noise: WhiteNoise
    sine: Sine


class BeamSplit(Split):
    load: Literal["white_noise", "sine"]


class Data(StructureData):
    geometry: Geometry
    supports: list[Support]
    material: Material
    section: Section
    loads: Loads
    splits: dict[str, BeamSplit]


def build_model(data: Any) -> BeamModel:
    check(Data, data, "data")
    g = data.geometry
    n_el = int(g.elements)
    fixed = np.zeros((n_el + 1, 3), dtype=bool)
    for i, support in enumerate(data.supports):
        node = support.node
        if not isinstance(node, int) or not -(n_el + 1) <= node <= n_el:
            raise ConfigError(f"data.supports[{i}].node={node!r} is not a node of a {n_el}-element beam")
        for dof in support.fix:
            fixed[node, DOFS.index(dof)] = True
    section = data.section
    return BeamModel(
        length=float(g.length),
        n_elements=n_el,
        area=float(g.area),
        inertia=float(g.inertia),
        density=float(data.material.density),
        material=make_material(data.material),
        fixed=fixed,
        depth_points=int(section.depth_points),
        length_points=int(section.length_points),
    )


def setup(data: Any) -> StructureSetup:
    """Model, stable substep, damping and static equilibrium for a beam config."""
    return cached_setup(data, _setup, ("loads",))


def _setup(data: Any) -> StructureSetup:
    return structure_setup(data, build_model(data), "beam")


def sample_loads(
    data: Any, kind: str, seed: int, first: int, count: int, steps: int, model: BeamModel
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """External loads ``(count, T, N, 3)`` for trajectories ``first .. first+count``,
    with the loaded node, dof and load scale (std or amplitude) of each.

    Each trajectory draws from its own generator seeded by (seed, index), so a data
    set does not depend on how trajectories are batched."""
    loads = data.loads
    where = f"data.loads.{kind}"
    force = np.zeros((count, steps, model.n_nodes, 3))
    node = np.empty(count, dtype=np.int64)
    dof = np.empty(count, dtype=np.int64)
    scale = np.empty(count)
    t = np.arange(steps) * float(data.dt)
    if kind == "white_noise":
        cfg = loads.white_noise
        allowed = [DOFS.index(d) for d in cfg.dofs]
        candidates = [(n, d) for n in range(model.n_nodes) for d in allowed if not model.fixed[n, d]]
        if not candidates:
            raise ConfigError(f"{where}.dofs={list(cfg.dofs)} are all fixed by data.supports")
        spans = {"force": tuple(cfg.force_std), "moment": tuple(cfg.moment_std)}
        for i in range(count):
            rng = np.random.default_rng([seed, first + i])
            node[i], dof[i] = candidates[rng.integers(len(candidates))]
            low, high = spans["moment" if DOFS[dof[i]] == "rotation" else "force"]
            scale[i] = math.exp(rng.uniform(math.log(low), math.log(high)))
            force[i, :, node[i], dof[i]] = scale[i] * rng.standard_normal(steps)
    elif kind == "sine":
        cfg = loads.sine
        n = cfg.node
        if not isinstance(n, int) or not 0 <= n < model.n_nodes:
            raise ConfigError(f"{where}.node={n!r} is not a node index in 0..{model.n_nodes - 1}")
        d = DOFS.index(cfg.dof)
        if model.fixed[n, d]:
            raise ConfigError(f"{where}: node {n} is fixed in {cfg.dof}")
        low, high = cfg.amplitude
        omega = 2.0 * math.pi * float(cfg.frequency)
        for i in range(count):
            rng = np.random.default_rng([seed, first + i])
            node[i], dof[i] = n, d
            scale[i] = math.exp(rng.uniform(math.log(low), math.log(high)))
            force[i, :, n, d] = scale[i] * np.sin(omega * t)
    else:
        raise ConfigError(f"load type {kind!r} is unknown; expected white_noise or sine")
    return force, node, dof, scale


def plan_split(data: Any, split: str) -> SplitPlan:
    """How to generate one split; integration happens lazily, chunk by chunk."""
    check(Data, data, "data")
    size = split_size(data, split)
    load_kind = str(data.splits[split].load)
    beam = setup(data)
    model = beam.model
    sample_loads(data, load_kind, size.seed, 0, 1, 2, model)  # check data.loads before the file is opened

    def chunks() -> Iterator[tuple[int, dict[str, np.ndarray]]]:
        for first in range(0, size.trajectories, size.batch):
            count = min(size.batch, size.trajectories - first)
            force, node, dof, scale = sample_loads(data, load_kind, size.seed, first, count, size.steps, model)
            record = response(beam, force)
            yield (
                first,
                {
                    "displacement": record.displacement,
                    "velocity": record.velocity,
                    "acceleration": record.acceleration,
                    "external_force": force,
                    "internal_force": record.element_output,
                    "load_node": node,
                    "load_dof": dof,
                    "load_scale": scale,
                    "residual_plastic_strain": _residual_plastic_strain(record.final_state),
                },
            )

    static = {
        "reference_position": model.reference,
        "elements": np.stack([model.senders, model.receivers], axis=1),
        "boundary": model.fixed.astype(np.uint8),
        "mass": model.mass,
    }
    attrs = {
        "dt": beam.dt,
        "gravity": float(data.gravity),
        "substeps": beam.substeps,
        "damping_alpha": beam.stepper.alpha,
        "damping_beta": beam.stepper.beta,
        "natural_frequencies_hz": (beam.frequencies[:6] / (2 * math.pi)).tolist(),
        "load": load_kind,
        "dofs": list(DOFS),
        "geometry": OmegaConf.to_container(data.geometry, resolve=True),
        "material": OmegaConf.to_container(data.material, resolve=True),
        "supports": OmegaConf.to_container(data.supports, resolve=True),
    }
    return SplitPlan(size.trajectories, size.steps, static, attrs, chunks())


def respond(data: Any, forcing: np.ndarray) -> np.ndarray:
    """Displacements ``(B, T, N, 3)`` under given nodal loads (the ``FORCING`` field of
    another discretisation's trajectories, transferred to this mesh)."""
    return response(setup(data), forcing).displacement


def energy_error(data: Any, forcing: np.ndarray) -> float | None:
    """Largest violation of the energy balance over a replay of ``forcing``, relative to
    the largest energy involved; None for a plastic material, whose dissipation the
    balance does not track."""
    if data.material.model != "elastic":
        return None
    return float(energy_balance_error(response(setup(data), forcing, track_energy=True).energy).max())


def solve_seconds(data: Any, split: str, steps: int) -> float:
    """Wall time of the solver integrating a split's trajectories for ``steps`` steps,
    batched as in generation; setup (modal analysis, equilibrium) is not counted."""
    return plan_split(OmegaConf.merge(data, {"steps": steps}), split).solve_seconds()


def _residual_plastic_strain(state: ElementState) -> np.ndarray:
    plastic = state.fibres.get("plastic_strain")
    if plastic is None:
        return np.zeros(state.deformation.shape[0])
    return np.abs(plastic).reshape(plastic.shape[0], -1).max(axis=1)
