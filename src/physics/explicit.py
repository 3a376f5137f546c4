"""Explicit central-difference time stepping with Rayleigh damping.

M a + (alpha M + beta K) v = F in the leapfrog form: half-step velocities, the mass
term on their average, the stiffness term from the rate of change of the internal
forces (beta K v = -beta d(f_int)/dt, valid for any material and objective under
rotation), extrapolated from the last two substeps to keep the scheme second order.
Fixed degrees of freedom are held at zero. Loads are given at the data rate and
interpolated linearly across substeps, so the recorded series do not depend on how
many substeps the stability limit demanded.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from src.common.errors import SolverError
from src.physics.structure import Structure


@dataclass
class Record:
    """Series at the data rate, ``(B, T, ...)``."""

    displacement: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    element_output: np.ndarray
    final_state: Any
    energy: dict[str, np.ndarray] | None = None  # kinetic, strain, internal/external work, damping


class CentralDifference:
    def __init__(self, model: Structure, substep: float, mass_damping: float, stiffness_damping: float = 0.0) -> None:
        self.model = model
        self.h = substep
        self.c_plus = 1.0 + 0.5 * mass_damping * substep
        self.c_minus = 1.0 - 0.5 * mass_damping * substep
        self.alpha = mass_damping
        self.beta = stiffness_damping
        self.free = ~model.fixed
        self.h_over_m = substep / model.mass

    def start(self, q: np.ndarray, state: Any, applied: np.ndarray) -> tuple[np.ndarray, tuple]:
        """Half-step velocity before ``q`` for a start at rest, v(-h/2) = -h/2 a(0),
        which keeps the scheme second order from a deformed or loaded start; and the
        internal-force history of a structure at rest at ``q``."""
        f_int, _, _ = self.model.internal_forces(q, state)
        return -0.5 * self.h_over_m * (applied + f_int) * self.free, (f_int, f_int)

    def step(self, q: np.ndarray, v_half: np.ndarray, state: Any, applied: np.ndarray, history: tuple):
        """One substep from q; ``history`` holds the internal forces of the two substeps
        before. Returns (next q, next half-step velocity, internal force at q,
        stiffness damping force, element outputs at q, element state at q)."""
        f_int, elem, state = self.model.internal_forces(q, state)
        f1, f2 = history
        # d(f_int)/dt at q: 3/2 of the last change minus 1/2 of the one before.
        if self.beta:
            f_damp = (self.beta / (2.0 * self.h)) * (3.0 * (f_int - f1) - (f1 - f2))
            total = applied + f_int + f_damp
        else:  # mass-proportional damping only: skip the arithmetic on the hot path
            f_damp = np.zeros_like(f_int)
            total = applied + f_int
        v_next = (self.c_minus * v_half + self.h_over_m * total) / self.c_plus
        v_next = v_next * self.free
        return q + self.h * v_next, v_next, f_int, f_damp, elem, state


def check_finite(what: str, step: int, *records: np.ndarray) -> None:
    """A SolverError naming the trajectories (the first axis) whose state or records at
    ``step`` are not finite: the records too, as float32 overflows long before float64."""
    finite = np.stack([np.isfinite(x).reshape(x.shape[0], -1).all(axis=1) for x in records]).all(axis=0)
    if not finite.all():
        raise SolverError(
            f"{what} diverged at step {step} in trajectories {np.flatnonzero(~finite).tolist()[:8]}: "
            "the substep is above the stable limit for this state"
        )


# a blow-up is one SolverError (check_finite after every sample): no numpy warnings first
@np.errstate(over="ignore", invalid="ignore", divide="ignore")
def simulate(
    stepper: CentralDifference,
    q0: np.ndarray,
    state0: Any,
    load: np.ndarray,
    body_force: np.ndarray,
    substeps: int,
    track_energy: bool = False,
    out_dtype: type = np.float32,
) -> Record:
    """Integrate from rest at ``q0`` under ``load`` ``(B, T, N, D)`` (sampled every
    ``substeps`` substeps) plus the constant ``body_force``; record every sample."""
    batch, steps = load.shape[:2]
    model, h = stepper.model, stepper.h
    q, state = q0.copy(), state0
    v, history = stepper.start(q, state, body_force[None] + load[:, 0])
    disp = np.empty((batch, steps, *q.shape[1:]))
    vel = np.empty(disp.shape, out_dtype)
    acc = np.empty(disp.shape, out_dtype)
    elem_out = None
    work = {k: np.zeros(batch) for k in ("internal_work", "external_work", "damping")}
    energy = {k: np.zeros((batch, steps)) for k in ("kinetic", "strain", *work)} if track_energy else None
    mass = model.mass[None]

    for n in range(steps):
        nxt = load[:, min(n + 1, steps - 1)]
        for j in range(substeps):
            applied = body_force[None] + load[:, n] + (j / substeps) * (nxt - load[:, n])
            q_next, v_next, f_int, f_damp, elem, state = stepper.step(q, v, state, applied, history)
            v_mid = 0.5 * (v + v_next)
            if track_energy:
                # The leapfrog's own energy identity: the force at substep i works on
                # h * v_i over [i - 1/2, i + 1/2]; half of that lies before time i.
                step_work = {
                    "internal_work": h * _dot(f_int, v_mid),
                    "external_work": h * _dot(applied, v_mid),
                    "damping": h * (stepper.alpha * _dot(mass * v_mid, v_mid) - _dot(f_damp, v_mid)),
                }
            if j == 0:
                disp[:, n] = q
                vel[:, n] = v_mid
                acc[:, n] = (v_next - v) / h
                if elem_out is None:
                    elem_out = np.empty((batch, steps, *elem.shape[1:]), out_dtype)
                elem_out[:, n] = elem
                if track_energy:
                    energy["kinetic"][:, n] = 0.5 * _dot(mass * v_mid, v_mid)
                    energy["strain"][:, n] = model.strain_energy(state)
                    for k in work:
                        energy[k][:, n] = work[k] + 0.5 * step_work[k]
                if n == steps - 1:
                    break
            if track_energy:
                for k in work:
                    work[k] += step_work[k]
            q, v, history = q_next, v_next, (f_int, history[0])
        check_finite("integration", n, q, vel[:, n], acc[:, n], elem_out[:, n])
    return Record(disp, vel, acc, elem_out, state, energy)


def energy_balance_error(energy: dict[str, np.ndarray]) -> np.ndarray:
    """Largest violation of kinetic + strain + damped - external work = const over a
    run, relative to the largest energy involved, per trajectory ``(B,)``. Meaningful
    for elastic materials, whose strain energy is all the internal work."""
    total = energy["kinetic"] + energy["strain"] + energy["damping"] - energy["external_work"]
    drift = np.abs(total - total[:, :1]).max(axis=1)
    scale = np.maximum.reduce([np.abs(energy[k]).max(axis=1) for k in ("kinetic", "strain", "external_work")])
    return drift / scale


def relax_to_equilibrium(
    stepper: CentralDifference,
    state0: Any,
    body_force: np.ndarray,
    ramp_steps: int,
    tolerance: float,
    max_steps: int,
    check_every: int = 100,
) -> tuple[np.ndarray, Any]:
    """Static equilibrium under ``body_force`` by dynamic relaxation: the load is ramped
    in smoothly (so a path-dependent material sees a quasi-static loading path) and the
    heavily damped motion runs until the out-of-balance force falls below
    ``tolerance`` times the largest load. Returns ``(q, state)`` for one trajectory."""
    model = stepper.model
    q = np.zeros((1, *model.mass.shape))
    v = np.zeros_like(q)
    state = state0
    scale = np.abs(body_force).max()
    _, history = stepper.start(q, state, 0.0 * body_force[None])
    for i in range(max_steps):
        ramp = 0.5 * (1.0 - np.cos(np.pi * min(i / ramp_steps, 1.0)))
        q_next, v_next, f_int, _, _, state = stepper.step(q, v, state, ramp * body_force[None], history)
        if i >= ramp_steps and i % check_every == 0:
            residual = np.abs((body_force[None] + f_int) * stepper.free).max()
            if residual <= tolerance * scale:
                return q, state
        q, v, history = q_next, v_next, (f_int, history[0])
    raise SolverError(
        f"static equilibrium not reached in {max_steps} steps "
        f"(out-of-balance {residual / scale:.2e} of the load > tolerance {tolerance:.0e})"
    )


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a * b).reshape(a.shape[0], -1).sum(axis=1)
