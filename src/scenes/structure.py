"""What the scenes with a solver share: the sizes of a split, the setup cache every
scene keys on its physics config, and, for the beam and the plate, a structure with
Rayleigh damping set from its natural frequencies, integrated by central differences
from its static equilibrium under gravity.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any, Callable, TypeVar

import numpy as np
from omegaconf import OmegaConf

from src.common.errors import ConfigError
from src.physics.explicit import CentralDifference, Record, relax_to_equilibrium, simulate
from src.physics.modal import choose_substep, natural_frequencies, rayleigh_coefficients, stable_step

Setup = TypeVar("Setup")

# Keys of every data config that size a data set without changing its physics.
_SIZE_KEYS = ("splits", "steps", "name")
_SETUPS: dict[str, Any] = {}


@dataclass(frozen=True)
class SplitSize:
    """How much of a split to make, and how."""

    trajectories: int
    steps: int
    batch: int  # trajectories integrated at once
    seed: int  # with a trajectory's index, seeds its own generator


def split_size(data: Any, split: str) -> SplitSize:
    """The sizes of ``data.splits[split]``, which the scene's ``Data`` has checked."""
    spec = data.splits[split]
    return SplitSize(int(spec.trajectories), int(data.steps), int(data.solver.batch), int(spec.seed))


def cached_setup(data: Any, make: Callable[[Any], Setup], size_keys: tuple[str, ...] = ()) -> Setup:
    """``make(data)``, computed once per physics config (``data`` without its size keys,
    the scene's ``size_keys`` and the solver's batch) and shared by its splits."""
    physics = {
        k: v for k, v in OmegaConf.to_container(data, resolve=True).items() if k not in _SIZE_KEYS + size_keys
    }
    physics["solver"].pop("batch", None)  # how many trajectories run at once changes no physics
    key = json.dumps([make.__module__, physics], sort_keys=True)
    if key not in _SETUPS:
        _SETUPS[key] = make(data)
    return _SETUPS[key]


@dataclass
class StructureSetup:
    """A beam or plate ready to integrate: model, stepper and the gravity equilibrium."""

    model: Any  # BeamModel or ShellModel
    stepper: CentralDifference
    substeps: int
    dt: float
    gravity_force: np.ndarray  # (N, 3)
    equilibrium: np.ndarray  # (1, N, 3)
    equilibrium_state: Any  # the model's element state, B = 1
    frequencies: np.ndarray  # rad/s, ascending, at the stress-free reference


def structure_setup(data: Any, model: Any, what: str) -> StructureSetup:
    """Damping, stable substep and static equilibrium under gravity of ``model`` (the
    ``what`` of ``data``, named in errors)."""
    solver = data.solver
    dt = float(data.dt)
    reference = model.initial_state(1)
    fd_step = float(solver.fd_step)
    omega = natural_frequencies(model, np.zeros(model.mass.shape), reference, fd_step)
    if omega[0] <= 0:
        raise ConfigError(f"data.supports leave the {what} free to move as a rigid body")
    alpha, beta = damping_coefficients(data.damping, omega)
    requested = None if solver.substep == "auto" else float(solver.substep)
    limit = stable_step(omega, alpha, beta)
    substeps = choose_substep(dt, limit, float(solver.courant), requested, "data.solver.substep")
    h = dt / substeps
    gravity = model.body_force(float(data.gravity))
    stepper = CentralDifference(model, h, alpha, beta)

    eq = solver.equilibrium
    if gravity.any():
        period = 2.0 * math.pi / omega[0]
        relax = CentralDifference(model, h, 2.0 * omega[0])  # critical damping of mode 1
        q_eq, state_eq = relax_to_equilibrium(
            relax,
            reference,
            gravity,
            ramp_steps=int(eq.ramp_periods * period / h),
            tolerance=float(eq.tolerance),
            max_steps=int(eq.max_periods * period / h),
        )
    else:
        q_eq, state_eq = np.zeros((1, *model.mass.shape)), reference
    return StructureSetup(model, stepper, substeps, dt, gravity, q_eq, state_eq, omega)


def damping_coefficients(cfg: Any, omega: np.ndarray) -> tuple[float, float]:
    """Rayleigh damping C = alpha M + beta K from ``data.damping``: ``rayleigh`` gives
    the ratio at both listed modes (1-based, in the ascending frequencies of the
    linearised structure); ``mass`` gives it at the first listed mode with beta = 0, so
    higher modes are almost undamped."""
    ratio = float(cfg.ratio)
    modes = list(cfg.modes)
    if not all(1 <= m <= omega.size for m in modes) or modes[0] >= modes[1]:
        raise ConfigError(f"data.damping.modes={modes} must be two increasing mode numbers in 1..{omega.size}")
    wi, wj = omega[modes[0] - 1], omega[modes[1] - 1]
    if cfg.kind == "mass":
        return 2.0 * ratio * wi, 0.0
    return rayleigh_coefficients(ratio, wi, wj)


def response(structure: StructureSetup, force: np.ndarray, track_energy: bool = False) -> Record:
    """The motion of a structure from its gravity equilibrium under nodal loads
    ``(B, T, N, 3)``."""
    count = force.shape[0]
    return simulate(
        structure.stepper,
        np.repeat(structure.equilibrium, count, axis=0),
        structure.equilibrium_state.repeat(count),
        force,
        structure.gravity_force,
        structure.substeps,
        track_energy=track_energy,
    )
