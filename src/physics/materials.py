"""Uniaxial fibre material laws, vectorised over arrays of fibres.

A law maps a strain increment to the new fibre state by a return-mapping step, so
the beam element never needs to know which material it carries. States are dicts of
arrays that all share the fibre shape; ``stress`` is always present.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

State = dict[str, np.ndarray]


class Material(Protocol):
    youngs_modulus: float

    def initial_state(self, shape: tuple[int, ...]) -> State: ...

    def update(self, state: State, d_strain: np.ndarray) -> State: ...


@dataclass(frozen=True)
class Elastic:
    youngs_modulus: float

    def initial_state(self, shape: tuple[int, ...]) -> State:
        return {"stress": np.zeros(shape)}

    def update(self, state: State, d_strain: np.ndarray) -> State:
        return {"stress": state["stress"] + self.youngs_modulus * d_strain}


@dataclass(frozen=True)
class BilinearPlastic:
    """Bilinear elastoplastic law with linear hardening (paper Eq. 14, Fig. 6).

    ``hardening_modulus`` is H, the slope of yield stress against plastic strain, so
    the stress-strain slope after yield is E_p = E H / (E + H) as in the paper. The
    paper's Eq. 14 writes the plastic strain increment as d_eps / (1 + E/H); the
    increment consistent with E_p is d_eps / (1 + H/E), which is what is used here.
    ``kinematic`` hardening moves the elastic range with the stress (closed bilinear
    loops under cyclic strain, Fig. 6); ``isotropic`` widens it (yield stress grows).
    """

    youngs_modulus: float
    hardening_modulus: float
    yield_stress: float
    hardening: str = "kinematic"

    def initial_state(self, shape: tuple[int, ...]) -> State:
        return {
            "stress": np.zeros(shape),
            "back_stress": np.zeros(shape),
            "yield_stress": np.full(shape, self.yield_stress),
            "plastic_strain": np.zeros(shape),
        }

    def update(self, state: State, d_strain: np.ndarray) -> State:
        e, h = self.youngs_modulus, self.hardening_modulus
        trial = state["stress"] + e * d_strain
        relative = trial - state["back_stress"]
        excess = np.abs(relative) - state["yield_stress"]
        # Radial return is exact for linear hardening in 1D, however large the step.
        d_plastic = np.maximum(excess, 0.0) / (e + h) * np.sign(relative)
        new = {
            "stress": trial - e * d_plastic,
            "back_stress": state["back_stress"],
            "yield_stress": state["yield_stress"],
            "plastic_strain": state["plastic_strain"] + d_plastic,
        }
        if self.hardening == "kinematic":
            new["back_stress"] = state["back_stress"] + h * d_plastic
        else:
            new["yield_stress"] = state["yield_stress"] + h * np.abs(d_plastic)
        return new


def make_material(cfg) -> Material:
    """The material named by ``cfg.model`` from a ``data.material`` config node, as the
    beam scene has checked it (src/scenes/beam.py ``Material``)."""
    if cfg.model == "elastic":
        return Elastic(float(cfg.youngs_modulus))
    return BilinearPlastic(
        float(cfg.youngs_modulus), float(cfg.hardening_modulus), float(cfg.yield_stress), str(cfg.hardening)
    )
