"""Batched 2D co-rotational fibre beam in the VFIFE style.

Mass sits at the nodes (translational mass rho A L/2 and the section's rotary inertia
rho I L/2 per element end, i.e. a Rayleigh beam). Each element's deformation is read
in a frame that follows its chord: the chord rotation is tracked incrementally from
one step to the next (the fictitious reverse rotation of VFIFE), which removes rigid
motion however large the rotation. Fibre strains change by the increments of the
co-rotated deformation, and the material advances by those increments, so plastic
history is path dependent. End forces are the virtual-work conjugates of the
deformation, turned back to the global frame.

Degrees of freedom per node: (u_x, u_y, rotation), as displacements from the
stress-free reference line. Arrays carry a leading trajectory (batch) axis B.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from src.physics.materials import Material
from src.physics.quadrature import gauss_lobatto

DOFS = ("x", "y", "rotation")


@dataclass(frozen=True)
class ElementState:
    chord_rotation: np.ndarray  # (B, E) chord angle change from the reference
    deformation: np.ndarray  # (B, E, 3) elongation and end rotations in the chord frame
    fibres: dict[str, np.ndarray]  # (B, E, G, F) material state per fibre

    def repeat(self, batch: int) -> "ElementState":
        """Copy a single-trajectory state (B = 1) to ``batch`` trajectories."""

        def tile(a: np.ndarray) -> np.ndarray:
            return np.repeat(a, batch, axis=0)

        return ElementState(
            tile(self.chord_rotation),
            tile(self.deformation),
            {k: tile(v) for k, v in self.fibres.items()},
        )


class BeamModel:
    """A straight beam of equal elements between ``x = 0`` and ``x = length``."""

    dofs_per_node = 3

    def __init__(
        self,
        length: float,
        n_elements: int,
        area: float,
        inertia: float,
        density: float,
        material: Material,
        fixed: np.ndarray,
        depth_points: int,
        length_points: int,
    ) -> None:
        n_nodes = n_elements + 1
        self.material = material
        self.reference = np.stack([np.linspace(0.0, length, n_nodes), np.zeros(n_nodes)], axis=1)
        self.senders = np.arange(n_elements)
        self.receivers = np.arange(1, n_nodes)
        chord = self.reference[self.receivers] - self.reference[self.senders]
        self.rest_length = np.linalg.norm(chord, axis=1)  # (E,)
        self.rest_angle = np.arctan2(chord[:, 1], chord[:, 0])

        half = 0.5 * self.rest_length
        mass = np.zeros((n_nodes, 3))
        for end in (self.senders, self.receivers):
            np.add.at(mass[:, 0], end, density * area * half)
            np.add.at(mass[:, 2], end, density * inertia * half)
        mass[:, 1] = mass[:, 0]
        self.mass = mass
        self.fixed = np.asarray(fixed, dtype=bool)
        self.incidence = np.zeros((n_nodes, n_elements, 2))  # node <- (element, end)
        self.incidence[self.senders, np.arange(n_elements), 0] = 1.0
        self.incidence[self.receivers, np.arange(n_elements), 1] = 1.0

        # A rectangle of height h = sqrt(12 I / A) and width A / h has exactly A and I;
        # Lobatto points through the depth integrate its linear elastic stress exactly.
        depth = np.sqrt(12.0 * inertia / area)
        eta, w_depth = gauss_lobatto(depth_points)
        y = (eta - 0.5) * depth
        xi, w_len = gauss_lobatto(length_points)
        self.fibre_y = y
        self.station_xi = xi
        # Strain operator: eps[g, f] = d_u / L - y_f * kappa_g, with the Hermite
        # curvature kappa = ((6 xi - 4) th1 + (6 xi - 2) th2) / L.
        L = self.rest_length[:, None, None]
        op = np.empty((n_elements, xi.size, y.size, 3))
        op[..., 0] = 1.0 / L
        op[..., 1] = -y[None, None, :] * (6 * xi - 4)[None, :, None] / L
        op[..., 2] = -y[None, None, :] * (6 * xi - 2)[None, :, None] / L
        self.strain_operator = op
        self.fibre_volume = L * w_len[None, :, None] * (area * w_depth)[None, None, :]
        # Generalised forces q_k = sum over fibres of volume * stress * d eps / d def_k.
        self.force_operator = op * self.fibre_volume[..., None]

    @property
    def n_nodes(self) -> int:
        return self.reference.shape[0]

    @property
    def n_elements(self) -> int:
        return self.rest_length.size

    def initial_state(self, batch: int) -> ElementState:
        shape = (batch, self.n_elements, self.station_xi.size, self.fibre_y.size)
        return ElementState(
            np.zeros((batch, self.n_elements)),
            np.zeros((batch, self.n_elements, 3)),
            self.material.initial_state(shape),
        )

    def element_forces(self, displacement: np.ndarray, state: ElementState) -> tuple[np.ndarray, ElementState]:
        """Forces each element exerts on its sender and receiver nodes.

        Returns ``(B, E, 6)`` = (sender fx, fy, moment, receiver fx, fy, moment) in the
        global frame, and the element state advanced to ``displacement``.
        """
        pos = self.reference[None] + displacement[..., :2]
        rot = displacement[..., 2]
        chord = pos[:, self.receivers] - pos[:, self.senders]  # (B, E, 2)
        length = np.linalg.norm(chord, axis=-1)
        angle = self.rest_angle + state.chord_rotation
        old = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
        # Rotation of the chord since the last step, well defined for |step| < pi.
        cross = old[..., 0] * chord[..., 1] - old[..., 1] * chord[..., 0]
        dot = (old * chord).sum(-1)
        chord_rotation = state.chord_rotation + np.arctan2(cross, dot)

        deformation = np.stack(
            [
                length - self.rest_length,
                rot[:, self.senders] - chord_rotation,
                rot[:, self.receivers] - chord_rotation,
            ],
            axis=-1,
        )
        d_strain = np.einsum("egfk,bek->begf", self.strain_operator, deformation - state.deformation)
        fibres = self.material.update(state.fibres, d_strain)
        q = np.einsum("egfk,begf->bek", self.force_operator, fibres["stress"])

        c = chord[..., 0] / length
        s = chord[..., 1] / length
        zero = np.zeros_like(c)
        # Rows: d(deformation_k) / d(sender x, y, rot, receiver x, y, rot).
        b_axial = np.stack([-c, -s, zero, c, s, zero], axis=-1)
        b_rot = np.stack([-s / length, c / length, zero, s / length, -c / length, zero], axis=-1)
        resisting = q[..., 0:1] * b_axial + (q[..., 1:2] + q[..., 2:3]) * b_rot
        resisting[..., 2] += q[..., 1]
        resisting[..., 5] += q[..., 2]
        return -resisting, ElementState(chord_rotation, deformation, fibres)

    def nodal_forces(self, end_forces: np.ndarray) -> np.ndarray:
        """Sum element end forces into the nodes: ``(B, E, 6) -> (B, N, 3)``."""
        ends = end_forces.reshape(*end_forces.shape[:-1], 2, 3)
        return np.einsum("nej,bejk->bnk", self.incidence, ends)

    def internal_forces(
        self, displacement: np.ndarray, state: ElementState
    ) -> tuple[np.ndarray, np.ndarray, ElementState]:
        end_forces, new_state = self.element_forces(displacement, state)
        return self.nodal_forces(end_forces), end_forces, new_state

    def strain_energy(self, state: ElementState) -> np.ndarray:
        """Recoverable strain energy sum(V sigma^2 / 2E) per trajectory, ``(B,)``."""
        sigma = state.fibres["stress"]
        return np.einsum("egf,begf->b", self.fibre_volume, sigma**2) / (2 * self.material.youngs_modulus)

    def body_force(self, gravity: float) -> np.ndarray:
        """Nodal weight ``(N, 3)`` under gravity along -y."""
        force = np.zeros((self.n_nodes, 3))
        force[:, 1] = -self.mass[:, 0] * gravity
        return force
