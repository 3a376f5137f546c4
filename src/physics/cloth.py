"""Cloth: a triangulated sheet with a co-rotational membrane, dihedral-hinge bending,
lumped mass and aerodynamic wind forces, integrated by explicit central differences.

Membrane (per triangle, constant strain): W = A0 [mu |S - I|^2 + lambda/2 tr(S - I)^2],
with F = R S the polar split of the 3 x 2 deformation gradient from the 2D rest mesh.
The stress is linear in the stretch S, so the membrane does not stiffen under large
strain (a St. Venant-Kirchhoff membrane does, cubically), and the stable step computed
at rest stays valid in strong wind. mu, lambda are the plane-stress Lame constants of a
sheet of stretching stiffness Y = E * thickness (N/m) and Poisson ratio nu.

Bending (per interior edge, flat at rest): W = k_e theta^2 with theta the signed angle
between the normals of the two triangles and k_e = c_b B 3 |e|^2 / (A_1 + A_2), the
hinge energy of discrete shells; c_b (``HINGE_CALIBRATION``) makes a cylinder of
curvature kappa store B/2 kappa^2 per unit area on the criss-cross grid built here.

Wind: each triangle feels 0.5 rho C_n A (v.n)|v.n| n normal to it and 0.5 rho C_t A
|v_t| v_t along it, v = wind - triangle velocity, shared equally by its three nodes.
The velocity at a substep is extrapolated from the two half-step velocities before
it (second order, like the stepper's stiffness damping), so the drag is explicit.

Time stepping: the project's explicit central differences (``CentralDifference``:
leapfrog, Rayleigh damping) with substeps of ``courant`` x its stable limit, computed
from the highest natural frequency at rest; omega_max ~ sqrt(Y / rho_A) / edge, so the
cost grows like cells^1.5 per data step (22 / 45 / 179 substeps per 0.02 s on the tiny /
default / paper meshes). An explicit scheme keeps the flapping undamped by the
integrator (backward Euler at 0.02 s would damp a 3 Hz flap by ~6 % per step) and
batches over trajectories; the price is many cheap substeps.

Forces are analytic energy gradients (tests compare them with finite differences),
vectorised over trajectories and elements, assembled by one sparse product.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from src.physics.explicit import CentralDifference, check_finite

DOFS = ("x", "y", "z")
NORMAL, HANDLE = 0, 3  # MeshGraphNets node types

# A cylinder of curvature kappa bent along either grid direction gives the hinge sum
# 3|e|^2/(A1+A2) theta^2 = 3 kappa^2 per unit area on this criss-cross grid of square
# cells (exactly, away from the free edges: measured by the tests), so this factor
# makes the sheet store the continuum B/2 kappa^2.
HINGE_CALIBRATION = 1.0 / 6.0


def grid_mesh(width: float, height: float, cells_u: int, cells_v: int) -> tuple[np.ndarray, np.ndarray]:
    """Rest coordinates ``(N, 2)`` and triangles ``(T, 3)`` of a ``cells_u x cells_v``
    grid; node ``j * (cells_u + 1) + i`` sits at (i du, j dv). The diagonals alternate
    from cell to cell (criss-cross), so the mesh has no preferred shear direction."""
    i, j = np.meshgrid(np.arange(cells_u + 1), np.arange(cells_v + 1))
    mesh_pos = np.stack([i.ravel() * width / cells_u, j.ravel() * height / cells_v], axis=1)
    ci, cj = (a.ravel() for a in np.meshgrid(np.arange(cells_u), np.arange(cells_v)))
    n00 = cj * (cells_u + 1) + ci
    n10, n01, n11 = n00 + 1, n00 + cells_u + 1, n00 + cells_u + 2
    even = (ci + cj) % 2 == 0
    # Counter-clockwise in (u, v), so every normal starts along u x v.
    first = np.where(even[:, None], np.stack([n00, n10, n11], 1), np.stack([n00, n10, n01], 1))
    second = np.where(even[:, None], np.stack([n00, n11, n01], 1), np.stack([n10, n11, n01], 1))
    return mesh_pos, np.concatenate([first, second]).astype(np.int64)


def interior_hinges(cells: np.ndarray) -> np.ndarray:
    """``(H, 4)`` per interior edge: its ends (a, b), the vertex opposite in the triangle
    where the edge runs a -> b, and the one opposite in the other triangle."""
    a = cells.ravel()
    b = cells[:, [1, 2, 0]].ravel()
    opposite = cells[:, [2, 0, 1]].ravel()
    key = np.minimum(a, b) * (cells.max() + 1) + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    key, a, b, opposite = key[order], a[order], b[order], opposite[order]
    pair = np.flatnonzero(key[1:] == key[:-1])  # an interior edge appears in two triangles
    # In a consistently oriented mesh the two triangles run the edge in opposite directions.
    return np.stack([a[pair], b[pair], opposite[pair], opposite[pair + 1]], axis=1)


@dataclass
class Air:
    """Aerodynamic force coefficients."""

    density: float  # kg/m^3
    normal_drag: float  # C_n
    tangential_drag: float  # C_t


class ClothModel:
    """A pinned cloth sheet as a ``Structure``: displacements ``(B, N, 3)`` from the
    flat ``reference`` (world positions of the stress-free sheet); the element state
    is the displacement itself (the material has no history)."""

    def __init__(
        self,
        mesh_pos: np.ndarray,
        cells: np.ndarray,
        reference: np.ndarray,
        pinned: np.ndarray,
        areal_density: float,
        stretch_stiffness: float,
        poisson: float,
        bending_stiffness: float,
    ) -> None:
        self.mesh_pos, self.cells, self.reference = mesh_pos, cells, reference
        self.n_nodes = len(mesh_pos)
        self.node_type = np.where(pinned, HANDLE, NORMAL).astype(np.int64)
        self.fixed = np.repeat(pinned[:, None], 3, axis=1)
        self.mu = stretch_stiffness / (2.0 * (1.0 + poisson))
        self.lam = stretch_stiffness * poisson / (1.0 - poisson**2)

        rest = mesh_pos[cells]  # (T, 3, 2)
        dm = np.stack([rest[:, 1] - rest[:, 0], rest[:, 2] - rest[:, 0]], axis=2)  # columns: edge vectors
        det = dm[:, 0, 0] * dm[:, 1, 1] - dm[:, 0, 1] * dm[:, 1, 0]
        if (det <= 0).any():
            raise ValueError("cells must be counter-clockwise in mesh_pos and non-degenerate")
        self.area = 0.5 * det
        d = np.stack([np.stack([dm[:, 1, 1], -dm[:, 0, 1]], 1), np.stack([-dm[:, 1, 0], dm[:, 0, 0]], 1)], 1)
        d /= det[:, None, None]  # D = Dm^-1, F = [x1 - x0, x2 - x0] D
        # With the Gram matrix G of the edge vectors, C = F^T F = D^T G D, and the forces
        # on nodes 1, 2 are the edge vectors times Phi = A0 D M D^T for a symmetric 2 x 2 M:
        # both are the same quadratic form of D; its weights of (11, 12 + 21, 22) per entry.
        self._to_c = _quadratic_weights(d.transpose(0, 2, 1))  # C from G
        self._to_phi = _quadratic_weights(d) * self.area[:, None, None]  # Phi from M

        mass = np.zeros(self.n_nodes)
        np.add.at(mass, cells.ravel(), np.repeat(areal_density * self.area / 3.0, 3))
        self.areal_density = areal_density
        self.mass = np.repeat(mass[:, None], 3, axis=1)

        self.hinges = interior_hinges(cells)
        p = mesh_pos[self.hinges]  # (H, 4, 2)
        edge, wing_a, wing_b = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0], p[:, 3] - p[:, 0]
        pair_area = 0.5 * (np.abs(_cross2(edge, wing_a)) + np.abs(_cross2(edge, wing_b)))
        self.k_hinge = HINGE_CALIBRATION * bending_stiffness * 3.0 * (edge**2).sum(1) / pair_area

        # Element slots -> nodes: membrane (3 per triangle) then bending (4 per hinge).
        slots = np.concatenate([cells.T.ravel(), self.hinges.T.ravel()])
        self._assemble = sp.csr_matrix(
            (np.ones(slots.size), (slots, np.arange(slots.size))), shape=(self.n_nodes, slots.size)
        )
        tri_slots = cells.T.ravel()
        self._spread = sp.csr_matrix(  # a triangle's force, a third to each node
            (np.full(tri_slots.size, 1.0 / 3.0), (tri_slots, np.tile(np.arange(len(cells)), 3))),
            shape=(self.n_nodes, len(cells)),
        )

    # --- Structure protocol ---

    def initial_state(self, batch: int) -> np.ndarray:
        return np.zeros((batch, self.n_nodes, 3))

    def internal_forces(self, displacement: np.ndarray, state: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Elastic nodal forces ``(B, N, 3)``; no per-element outputs."""
        x = self._components(displacement)
        n_tri = 3 * len(self.cells)
        slots = np.empty((3, self._assemble.shape[1], x.shape[2]))
        self._membrane(x, slots[:, :n_tri].reshape(3, 3, -1, x.shape[2]))
        self._bending(x, slots[:, n_tri:].reshape(3, 4, -1, x.shape[2]))
        return self._gather(self._assemble, slots), np.zeros((len(displacement), 0)), displacement

    def strain_energy(self, state: np.ndarray) -> np.ndarray:
        return self.energies(state).sum(axis=0)

    # --- energies and forces, on components (3, nodes or elements, B) ---

    def energies(self, displacement: np.ndarray) -> np.ndarray:
        """Membrane and bending energy per trajectory, ``(2, B)``."""
        x = self._components(displacement)
        return np.stack([self._membrane(x).sum(0), self._bending(x).sum(0)])

    def _components(self, displacement: np.ndarray) -> np.ndarray:
        # (3, N, B): each coordinate of each element is then a contiguous (elements, B) block
        return np.ascontiguousarray((self.reference[None] + displacement).transpose(2, 1, 0))

    def _gather(self, matrix: sp.csr_matrix, slots: np.ndarray) -> np.ndarray:
        """Sum element-slot vectors ``(3, M, B)`` into nodal vectors ``(B, N, 3)``."""
        return np.stack([matrix @ slots[k] for k in range(3)]).transpose(2, 1, 0)

    def _membrane(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Energies ``(T, B)``; with ``out`` ``(3, 3 slots, T, B)``, the slot forces too."""
        c = self.cells
        x0 = x[:, c[:, 0]]
        e1, e2 = x[:, c[:, 1]] - x0, x[:, c[:, 2]] - x0
        c11, c12, c22 = _apply(self._to_c, _dot(e1, e1), _dot(e1, e2), _dot(e2, e2))
        # S = sqrt(C) in closed form: S = (C + s I) / tr S with s = sqrt(det C) = det S
        s = np.sqrt(np.maximum(c11 * c22 - c12 * c12, 1e-24))
        tr = np.sqrt(c11 + c22 + 2.0 * s)
        energy = self.area[:, None] * (self.mu * (c11 + c22 - 2.0 * tr + 2.0) + 0.5 * self.lam * (tr - 2.0) ** 2)
        if out is not None:
            # P = dW/dF = 2 mu (F - R) + lambda tr(S - I) R with R = F S^-1, i.e. F M with
            # M = 2 mu I + k S^-1, and S^-1 = ((tr C + s) I - C) / (tr S s).
            k = (self.lam * (tr - 2.0) - 2.0 * self.mu) / (tr * s)
            p11, p12, p22 = _apply(self._to_phi, 2.0 * self.mu + k * (c22 + s), -k * c12, 2.0 * self.mu + k * (c11 + s))
            g1 = e1 * p11 + e2 * p12  # dW/d x1
            g2 = e1 * p12 + e2 * p22  # dW/d x2
            np.negative(g1, out=out[:, 1])
            np.negative(g2, out=out[:, 2])
            np.add(g1, g2, out=out[:, 0])
        return energy

    def _bending(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Energies ``(H, B)``; with ``out`` ``(3, 4 slots, H, B)``, the slot forces too."""
        h = self.hinges
        x0 = x[:, h[:, 0]]
        e, a, b = x[:, h[:, 1]] - x0, x[:, h[:, 2]] - x0, x[:, h[:, 3]] - x0
        na, nb = _cross(e, a), _cross(b, e)  # both along the sheet normal when flat
        len_e2 = _dot(e, e)
        len_e = np.sqrt(len_e2)
        # n_a x n_b = -e (n_a . b), so the sine of theta is -|e| (n_a . b) / (|n_a| |n_b|)
        theta = np.arctan2(-len_e * _dot(na, b), _dot(na, nb))
        k = self.k_hinge[:, None]
        energy = k * theta**2
        if out is not None:
            # Only the normal motion of each wing turns it about the edge: d theta is minus
            # the normal lift of the opposite vertex over the wing's height, less that of
            # the edge point at its foot (fraction t along the edge). Force = -2 k theta grad.
            scale = -2.0 * k * theta * len_e
            fa = na * (-scale / _dot(na, na))  # force on the opposite vertex of wing a
            fb = nb * (-scale / _dot(nb, nb))
            out[:, 2], out[:, 3] = fa, fb
            np.add(fa * (-_dot(a, e) / len_e2), fb * (-_dot(b, e) / len_e2), out=out[:, 1])
            out[:, 0] = -(out[:, 1] + fa + fb)
        return energy

    def aero_forces(self, displacement: np.ndarray, velocity: np.ndarray, wind: np.ndarray, air: Air) -> np.ndarray:
        """Nodal wind forces ``(B, N, 3)`` for free-stream ``wind`` ``(B, 3)``."""
        x = self._components(displacement)
        v = velocity.transpose(2, 1, 0)
        c = self.cells
        x0 = x[:, c[:, 0]]
        n = _cross(x[:, c[:, 1]] - x0, x[:, c[:, 2]] - x0)  # |n| = 2 A
        twice_area = np.sqrt(_dot(n, n))
        n /= twice_area
        rel = wind.T[:, None] - (v[:, c[:, 0]] + v[:, c[:, 1]] + v[:, c[:, 2]]) / 3.0
        vn = _dot(rel, n)
        vt = rel - vn * n
        speed_t = np.sqrt(_dot(vt, vt))
        k = 0.25 * air.density * twice_area
        force = (k * air.normal_drag * vn * np.abs(vn)) * n + (k * air.tangential_drag * speed_t) * vt
        return self._gather(self._spread, force)

    def body_force(self, gravity: np.ndarray) -> np.ndarray:
        return self.mass * np.asarray(gravity, dtype=float)[None]


@dataclass
class ClothRecord:
    """Series at the data rate, ``(B, T, ...)``."""

    displacement: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    energy: dict[str, np.ndarray] | None = None  # kinetic, membrane, bending, gravity, wind_work, dissipated


def drag_rate(air: Air, wind_speed: float, areal_density: float) -> float:
    """Upper estimate of the aerodynamic damping rate (1/s) d(force)/d(velocity) / mass
    of a node, for air speeds up to twice ``wind_speed`` relative to the cloth."""
    return air.density * max(air.normal_drag, air.tangential_drag) * 2.0 * wind_speed / (3.0 * areal_density)


# a blow-up is one SolverError (check_finite after every data step): no numpy warnings first
@np.errstate(over="ignore", invalid="ignore", divide="ignore")
def simulate(
    stepper: CentralDifference,
    wind: np.ndarray,
    gravity_force: np.ndarray,
    air: Air,
    substeps: int,
    track_energy: bool = False,
    out_dtype: type = np.float32,
    start: tuple[np.ndarray, np.ndarray] | None = None,
) -> ClothRecord:
    """Integrate from the flat sheet at rest (or ``start`` = (displacement, velocity))
    under gravity and ``wind`` ``(B, T, 3)``, given at every data step and interpolated
    linearly across substeps; record every data step."""
    model: ClothModel = stepper.model
    batch, steps = wind.shape[:2]
    h = stepper.h
    q = model.initial_state(batch) if start is None else start[0].copy()
    v0 = np.zeros_like(q) if start is None else start[1] * stepper.free

    f0 = gravity_force[None] + model.aero_forces(q, v0, wind[:, 0], air)
    v, history = stepper.start(q, q, f0)
    v = v + v0  # v(-h/2) = v0 - h/2 a(0)
    v_before = v - h * (f0 + history[0]) / model.mass[None] * stepper.free  # v(-3h/2), for the extrapolation
    disp = np.empty((batch, steps, model.n_nodes, 3))
    vel = np.empty(disp.shape, out_dtype)
    acc = np.empty(disp.shape, out_dtype)
    names = ("kinetic", "membrane", "bending", "gravity", "wind_work", "dissipated")
    energy = {k: np.zeros((batch, steps)) for k in names} if track_energy else None
    work = np.zeros((2, batch))  # wind work, damping dissipation up to the current substep
    mass = model.mass[None]

    for n in range(steps):
        nxt = wind[:, min(n + 1, steps - 1)]
        for j in range(substeps):
            w = wind[:, n] + (j / substeps) * (nxt - wind[:, n])
            v_est = 1.5 * v - 0.5 * v_before  # velocity at this substep from the half steps before
            aero = model.aero_forces(q, v_est, w, air)
            q_next, v_next, f_int, f_damp, _, _ = stepper.step(q, v, q, gravity_force[None] + aero, history)
            v_mid = 0.5 * (v + v_next)
            if track_energy:
                step_work = np.stack(
                    [h * _total(aero, v_mid), h * (stepper.alpha * _total(mass * v_mid, v_mid) - _total(f_damp, v_mid))]
                )
            if j == 0:
                disp[:, n] = q
                vel[:, n] = v_mid
                acc[:, n] = (v_next - v) / h
                if track_energy:
                    energy["kinetic"][:, n] = 0.5 * _total(mass * v, v_next)  # the leapfrog's own kinetic energy
                    energy["membrane"][:, n], energy["bending"][:, n] = model.energies(q)
                    energy["gravity"][:, n] = -(q * gravity_force).reshape(batch, -1).sum(axis=1)
                    energy["wind_work"][:, n], energy["dissipated"][:, n] = work + 0.5 * step_work
                if n == steps - 1:
                    break
            if track_energy:
                work += step_work
            q, v_before, v, history = q_next, v, v_next, (f_int, history[0])
        check_finite("cloth integration", n, q, vel[:, n], acc[:, n])
    return ClothRecord(disp, vel, acc, energy)


def energy_balance_error(energy: dict[str, np.ndarray]) -> np.ndarray:
    """Largest violation of kinetic + strain + gravity + dissipated - wind work = const
    over a run, relative to the largest energy involved, per trajectory ``(B,)``."""
    stored = energy["kinetic"] + energy["membrane"] + energy["bending"] + energy["gravity"]
    total = stored + energy["dissipated"] - energy["wind_work"]
    drift = np.abs(total - total[:, :1]).max(axis=1)
    return drift / np.maximum.reduce([np.abs(energy[k]).max(axis=1) for k in ("kinetic", "gravity", "wind_work")])


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot product of component arrays ``(3, ...)``."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _quadratic_weights(d: np.ndarray) -> np.ndarray:
    """``(T, 3, 3)`` weights w with (Y_11, Y_12, Y_22) = w @ (X_11, X_12, X_22) for the
    symmetric Y = D X D^T, D ``(T, 2, 2)``."""
    d00, d01, d10, d11 = d[:, 0, 0], d[:, 0, 1], d[:, 1, 0], d[:, 1, 1]
    rows = [
        [d00 * d00, 2.0 * d00 * d01, d01 * d01],
        [d00 * d10, d00 * d11 + d01 * d10, d01 * d11],
        [d10 * d10, 2.0 * d10 * d11, d11 * d11],
    ]
    return np.stack([np.stack(r, axis=1) for r in rows], axis=1)


def _apply(w: np.ndarray, x11: np.ndarray, x12: np.ndarray, x22: np.ndarray) -> tuple[np.ndarray, ...]:
    """The symmetric 2 x 2 (Y_11, Y_12, Y_22) from weights ``(T, 3, 3)`` and X ``(T, B)``."""
    return tuple(w[:, i, 0, None] * x11 + w[:, i, 1, None] * x12 + w[:, i, 2, None] * x22 for i in range(3))


def _cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _total(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sum of a * b per trajectory for ``(B, ...)`` arrays."""
    return (a * b).reshape(a.shape[0], -1).sum(axis=1)
