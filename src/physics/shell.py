"""Geometrically nonlinear thin shell on a flat triangle mesh, with translational DOFs only.

Membrane: constant-strain triangles, Green-Lagrange strain and the St. Venant-Kirchhoff
plane-stress law, so any rigid rotation leaves them stress free.

Bending: a rotation-free triangle of the BST family. Each triangle carries one constant
curvature tensor ``kappa`` (components in the flat reference coordinates) fitted to the
rotations of its three edges:

- interior edge: the signed dihedral angle with the neighbour across it;
- clamped edge: the angle with a ghost neighbour held at rest in the clamp plane;
- free edge: no rotation, but the natural condition that the normal bending moment
  ``n . M n`` vanishes there.

For a quadratic deflection the slope jump across an edge is an exact linear function
``g : kappa`` of its curvature (see ``_edge_rows``), so the fit reproduces every constant
curvature on any mesh, twist included; a dihedral-hinge energy, which only sees the
curvature across each edge, has no torsional stiffness in the continuum limit. Bending
energy: the Kirchhoff plate law ``U = A/2 kappa . D kappa``. Internal forces are the exact
negative gradients of both energies, evaluated analytically and vectorised over
triangles, edges and trajectories.

Validated (tests/test_plate_mechanics.py) against a converged Kirchhoff-plate Ritz
solution (cantilever bending and torsion frequencies, self-weight sag), beam theory and
the elastica for a strip, rigid motion, closed-form stresses and energy conservation.
Mesh: the uniform-diagonal grid of ``rectangle_mesh`` (see there for why not criss-cross).

Arrays of the hot path are laid out component first and trajectory last, ``(3, items,
B)``, so each vector component is one contiguous block; edges are built from reference
edges plus displacement differences, so strains keep relative precision at any
coordinate offset. The public interface follows ``src.physics.structure``: ``(B, N, 3)``
displacements from the flat reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

DOFS = ("x", "y", "z")
NODE_NORMAL, NODE_CLAMPED = 0, 3  # MeshGraphNets node_type codes


@dataclass(frozen=True)
class ShellState:
    """An elastic shell has no history: the state only carries the strain energy of the
    last configuration, for the energy balance."""

    energy: np.ndarray  # (B,)

    def repeat(self, batch: int) -> "ShellState":
        return ShellState(np.repeat(self.energy, batch, axis=0))


def rectangle_mesh(length: float, width: float, nx: int, ny: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes ``(N, 2)`` and counter-clockwise triangles ``(2 nx ny, 3)`` of an ``nx`` x ``ny``
    grid of rectangles on ``[0, length] x [0, width]``; node ``i (ny + 1) + j`` sits at grid
    column i, row j, so neighbours have close numbers.

    Every diagonal runs the same way. On the checkerboard pattern (diagonals alternating)
    this family of rotation-free triangles converges to a plate that is too soft (first
    cantilever frequency 22 % low at any refinement), while the uniform pattern, also
    with randomly shifted nodes, converges to the Kirchhoff solution."""
    x, y = np.meshgrid(np.linspace(0.0, length, nx + 1), np.linspace(0.0, width, ny + 1), indexing="ij")
    pos = np.stack([x.ravel(), y.ravel()], axis=1)
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    p00 = (i * (ny + 1) + j).ravel()
    p10, p01 = p00 + ny + 1, p00 + 1
    p11 = p10 + 1
    cells = np.concatenate([np.stack([p00, p10, p11], 1), np.stack([p00, p11, p01], 1)])
    return pos, cells.astype(np.int64)


class ShellModel:
    """A flat plate of triangles in the xy-plane (z = 0 at rest), clamped at some nodes."""

    dofs_per_node = 3

    def __init__(
        self,
        mesh_pos: np.ndarray,
        cells: np.ndarray,
        thickness: float,
        youngs_modulus: float,
        poissons_ratio: float,
        density: float,
        clamped: np.ndarray,
    ) -> None:
        self.mesh_pos = np.asarray(mesh_pos, dtype=float)
        self.cells = np.asarray(cells, dtype=np.int64)
        self.reference = np.concatenate([self.mesh_pos, np.zeros((self.n_nodes, 1))], axis=1)
        self.thickness, self.youngs_modulus, self.poissons_ratio = thickness, youngs_modulus, poissons_ratio
        self.clamped = np.asarray(clamped, dtype=bool)
        self.fixed = np.repeat(self.clamped[:, None], 3, axis=1)
        # Plane-stress St. Venant-Kirchhoff, S = lam tr(E) I + 2 mu E, and the plate's D.
        self.lam = youngs_modulus * poissons_ratio / (1 - poissons_ratio**2)
        self.two_mu = youngs_modulus / (1 + poissons_ratio)
        self.bending_rigidity = youngs_modulus * thickness**3 / (12 * (1 - poissons_ratio**2))
        self._build_membrane(density)
        self._build_hinges()
        self._build_bending_operator()
        self._build_assembly()
        self._buffers: dict[int, tuple] = {}

    # ------------------------------------------------------------------ set-up

    def _build_membrane(self, density: float) -> None:
        """Areas, lumped masses and the per-triangle maps of the constant-strain membrane."""
        ref = self.reference[self.cells]  # (T, 3 vertices, 3)
        r1, r2 = ref[:, 1] - ref[:, 0], ref[:, 2] - ref[:, 0]
        dm = np.stack([r1[:, :2], r2[:, :2]], axis=2)  # reference edges as columns
        self.area = 0.5 * np.linalg.det(dm)
        if (self.area <= 0).any():
            raise ValueError("cells must be counter-clockwise triangles of positive area")
        per_node = np.bincount(self.cells.ravel(), np.repeat(density * self.thickness * self.area / 3, 3), self.n_nodes)
        self.mass = np.repeat(per_node[:, None], 3, axis=1)
        self._ref_edges = np.stack([r1.T, r2.T])[..., None]  # (2, 3, T, 1)
        self._ref_gram = np.stack([(r1 * r1).sum(1), (r2 * r2).sum(1), (r1 * r2).sum(1)])[..., None]  # (3, T, 1)
        d = np.linalg.inv(dm)  # F = [e1 e2] d
        d00, d01, d10, d11 = d[:, 0, 0], d[:, 0, 1], d[:, 1, 0], d[:, 1, 1]
        # (C11, C22, C12) of C = F^T F = d^T G d from the edges' Gram matrix (G11, G22, G12).
        self._gram_to_c = np.stack(
            [
                np.stack([d00**2, d10**2, 2 * d00 * d10], 1),
                np.stack([d01**2, d11**2, 2 * d01 * d11], 1),
                np.stack([d00 * d01, d10 * d11, d00 * d11 + d10 * d01], 1),
            ],
            1,
        )[..., None]
        # dU/d[e1 e2] = A t [e1 e2] Q, Q = d S d^T: (Q11, Q22, Q12) from (S11, S22, S12).
        self._s_to_q = (self.thickness * self.area)[:, None, None, None] * np.stack(
            [
                np.stack([d00**2, d01**2, 2 * d00 * d01], 1),
                np.stack([d10**2, d11**2, 2 * d10 * d11], 1),
                np.stack([d00 * d10, d01 * d11, d00 * d11 + d01 * d10], 1),
            ],
            1,
        )[..., None]

    def _build_hinges(self) -> None:
        """Edges as hinges: interior ones between two triangles, clamped ones between a
        triangle and the ghost at rest; free edges carry no hinge."""
        cells, n = self.cells, self.n_nodes
        # Local edge k of a triangle runs from vertex k+1 to k+2 (counter-clockwise), facing vertex k.
        a, b = cells[:, [1, 2, 0]], cells[:, [2, 0, 1]]
        key = (np.minimum(a, b) * n + np.maximum(a, b)).ravel()
        order = np.argsort(key, kind="stable")
        _, start, count = np.unique(key[order], return_index=True, return_counts=True)
        if count.max() > 2:
            raise ValueError("the mesh is not a manifold: an edge has more than two triangles")
        one = order[start]  # first (triangle * 3 + k) slot of every edge
        two = order[np.minimum(start + 1, key.size - 1)]
        inner = count == 2
        s1, s2 = one[inner], two[inner]
        if (a.ravel()[s1] != b.ravel()[s2]).any():
            raise ValueError("cells are not consistently oriented")
        boundary = one[~inner]
        clamp = self.clamped[a.ravel()[boundary]] & self.clamped[b.ravel()[boundary]]
        sc = boundary[clamp]
        # Interior hinge h: edge a -> b as seen from triangle t1, opposite vertices c (t1), d (t2).
        self.h_t1, self.h_t2 = s1 // 3, s2 // 3
        self.h_a, self.h_b = a.ravel()[s1], b.ravel()[s1]
        self.h_c, self.h_d = cells.ravel()[s1], cells.ravel()[s2]
        self.c_t, self.c_a, self.c_b, self.c_c = sc // 3, a.ravel()[sc], b.ravel()[sc], cells.ravel()[sc]
        self.n_hinges = s1.size + sc.size
        # The same sides as indices k T + t into per-local-edge arrays (edge k of all triangles first).
        n_cells = cells.shape[0]
        self.h_side1, self.h_side2, self.c_side = ((s % 3) * n_cells + s // 3 for s in (s1, s2, sc))
        # Hinge of each triangle's local edges; -1 on free edges.
        self.tri_hinge = np.full(cells.size, -1, dtype=np.int64)
        self.tri_hinge[s1] = np.arange(s1.size)
        self.tri_hinge[s2] = np.arange(s1.size)
        self.tri_hinge[sc] = s1.size + np.arange(sc.size)
        self.tri_hinge = self.tri_hinge.reshape(-1, 3)
        self._slot_neighbour = np.full(cells.size, -1, dtype=np.int64)  # opposite vertex across the edge
        self._slot_neighbour[s1] = self.h_d
        self._slot_neighbour[s2] = self.h_c

    def _edge_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """Rows ``G`` (T, 3, 3) of the curvature fit ``G kappa = rhs`` and which local edges
        carry a rotation (T, 3) bool; ``kappa = (k11, k22, k12)`` are tensor components.

        Across an edge a -> b (unit tangent t, outward normal n in the plane) with
        opposite vertices c inside and d beyond, at heights h_c, h_d from the edge line
        and abscissae s along t (s_a = 0, s_b = l), the linear interpolants of a
        quadratic w with Hessian K have normal slopes whose jump is exactly
            theta = 1/2 (h_c + h_d) n.K n + (s_d - s_c) n.K t
                    + 1/2 [s_d (s_d - l) / h_d + s_c (s_c - l) / h_c] t.K t,
        (expand w about the feet of c and d on the edge line; the linear part cancels).
        A clamped edge compares the triangle's slope with the true slope on the edge
        (zero), which drops the d terms and puts the ghost's foot at c's. A free edge
        gives the row of the normal moment, (1 - nu) n.K n + nu tr K = 0."""
        pos, cells, nu = self.mesh_pos, self.cells, self.poissons_ratio
        xa, xb, xc = pos[cells[:, [1, 2, 0]]], pos[cells[:, [2, 0, 1]]], pos[cells]  # (T, 3, 2)
        length = np.linalg.norm(xb - xa, axis=-1)
        t = (xb - xa) / length[..., None]
        n = np.stack([t[..., 1], -t[..., 0]], axis=-1)  # outward for counter-clockwise cells
        h_c = ((xa - xc) * n).sum(-1)
        s_c = ((xc - xa) * t).sum(-1)
        neighbour = self._slot_neighbour.reshape(-1, 3)
        xd = pos[np.maximum(neighbour, 0)]
        h_d = ((xd - xa) * n).sum(-1)
        s_d = ((xd - xa) * t).sum(-1)
        interior = neighbour >= 0
        hinge = self.tri_hinge >= 0
        with np.errstate(divide="ignore", invalid="ignore"):
            c_nn = np.where(interior, 0.5 * (h_c + h_d), 0.5 * h_c)
            c_nt = np.where(interior, s_d - s_c, 0.0)
            c_tt = 0.5 * np.where(interior, s_d * (s_d - length) / h_d, 0.0) + 0.5 * s_c * (s_c - length) / h_c

        def rows(nn, nt, tt):  # coefficients of (k11, k22, k12) in nn n.K n + nt n.K t + tt t.K t
            return np.stack(
                [
                    nn * n[..., 0] ** 2 + nt * n[..., 0] * t[..., 0] + tt * t[..., 0] ** 2,
                    nn * n[..., 1] ** 2 + nt * n[..., 1] * t[..., 1] + tt * t[..., 1] ** 2,
                    2 * nn * n[..., 0] * n[..., 1]
                    + nt * (n[..., 0] * t[..., 1] + n[..., 1] * t[..., 0])
                    + 2 * tt * t[..., 0] * t[..., 1],
                ],
                axis=-1,
            )

        fitted = rows(c_nn, c_nt, c_tt)
        zero = np.zeros_like(c_nn)
        moment = rows(1 - nu + zero, zero, zero) + nu * np.array([1.0, 1.0, 0.0])
        return np.where(hinge[..., None], fitted, moment), hinge

    def _build_bending_operator(self) -> None:
        """Linear maps from hinge angles to curvature, moments and hinge moments."""
        g, hinge = self._edge_rows()
        cond = np.linalg.cond(g)
        if not np.isfinite(cond).all() or cond.max() > 1e8:
            raise ValueError(
                "a triangle's curvature cannot be fitted from its edges (two free edges and no "
                "neighbour, or a degenerate patch); refine the mesh"
            )
        fit = np.linalg.inv(g) * hinge[:, None, :]  # kappa = fit @ theta_local; free columns unused
        nu, d = self.poissons_ratio, self.bending_rigidity
        # Energy density 1/2 D [k11^2 + k22^2 + 2 nu k11 k22 + 2 (1 - nu) k12^2].
        energy = d * np.array([[1, nu, 0], [nu, 1, 0], [0, 0, 2 * (1 - nu)]])
        moment = d * np.array([[1, nu, 0], [nu, 1, 0], [0, 0, 1 - nu]])  # M11, M22, M12 per unit width
        k_local = self.area[:, None, None] * np.einsum("tki,kl,tlj->tij", fit, energy, fit)
        h = np.maximum(self.tri_hinge, 0)
        rows = np.repeat(h[:, :, None], 3, axis=2)
        cols = np.repeat(h[:, None, :], 3, axis=1)
        used = hinge[:, :, None] & hinge[:, None, :]
        nh = self.n_hinges
        self.hinge_stiffness = sp.csr_matrix((k_local[used], (rows[used], cols[used])), shape=(nh, nh))

        def to_triangles(op: np.ndarray) -> sp.csr_matrix:  # (T, 3, 3) on local angles -> (3T, hinges)
            r = np.arange(op.shape[0] * 3).reshape(-1, 3)[:, :, None].repeat(3, axis=2)
            c = np.repeat(h[:, None, :], 3, axis=1)
            keep = np.repeat(hinge[:, None, :], 3, axis=1)
            return sp.csr_matrix((op[keep], (r[keep], c[keep])), shape=(op.shape[0] * 3, nh))

        self.curvature_map = to_triangles(fit)
        self.moment_map = to_triangles(np.einsum("kl,tlj->tkj", moment, fit))

    def _build_assembly(self) -> None:
        """Sum of per-slot forces into nodes (all three components in one sparse product)
        and the area-weighted averaging of triangle values to nodes."""
        slots = np.concatenate([*self.cells.T, self.h_c, self.h_d, self.h_b, self.h_a, self.c_c, self.c_b, self.c_a])
        one = sp.csr_matrix((np.ones(slots.size), (slots, np.arange(slots.size))), shape=(self.n_nodes, slots.size))
        self._n_slots = slots.size
        self._scatter = sp.kron(sp.identity(3), one, format="csr")
        weights = np.zeros((self.n_nodes, self.n_cells))
        for k in range(3):
            weights[self.cells[:, k], np.arange(self.n_cells)] += self.area
        self._node_average = weights / weights.sum(axis=1, keepdims=True)

    # ------------------------------------------------------------- public API

    @property
    def n_nodes(self) -> int:
        return self.mesh_pos.shape[0]

    @property
    def n_cells(self) -> int:
        return self.cells.shape[0]

    def initial_state(self, batch: int) -> ShellState:
        return ShellState(np.zeros(batch))

    def body_force(self, gravity: float) -> np.ndarray:
        """Nodal weight ``(N, 3)`` under gravity along -z."""
        force = np.zeros((self.n_nodes, 3))
        force[:, 2] = -self.mass[:, 2] * gravity
        return force

    def internal_forces(self, displacement: np.ndarray, state: ShellState) -> tuple[np.ndarray, np.ndarray, ShellState]:
        """Nodal forces ``(B, N, 3)``; per triangle ``(B, T, 6)`` the membrane stress
        (S11, S22, S12; second Piola-Kirchhoff, Pa) and the bending moments per unit
        width (M11, M22, M12; N m / m) in reference axes; the strain energy in the state."""
        batch = displacement.shape[0]
        slots, coef, ref = self._workspace(batch)
        nt, nh, nc = self.n_cells, self.h_a.size, self.c_a.size
        e1, e2, gram, change = self._edges(displacement, ref)
        stress, membrane_energy = self._membrane(e1, e2, change, coef, slots[:, : 3 * nt].reshape(3, 3, nt, batch))
        theta, interior, clamped = self._hinges(e1, e2, gram)
        moment = self.hinge_stiffness @ theta  # dU/dtheta per hinge
        _hinge_forces(moment[:nh], *interior, out=slots[:, 3 * nt : 3 * nt + 4 * nh].reshape(3, 4, nh, batch))
        _hinge_forces(moment[nh:], *clamped, out=slots[:, 3 * nt + 4 * nh :].reshape(3, 3, nc, batch))

        force = (self._scatter @ slots.reshape(-1, batch)).reshape(3, self.n_nodes, batch)
        bending = (self.moment_map @ theta).reshape(nt, 3, batch)
        out = np.concatenate([stress, bending.transpose(1, 0, 2)]).transpose(2, 1, 0)  # (B, T, 6)
        energy = membrane_energy + 0.5 * np.einsum("hb,hb->b", theta, moment)
        return np.ascontiguousarray(force.transpose(2, 1, 0)), out, ShellState(energy)

    def strain_energy(self, state: ShellState) -> np.ndarray:
        return state.energy

    def curvature(self, displacement: np.ndarray) -> np.ndarray:
        """Curvature tensor components ``(B, T, 3)`` = (k11, k22, k12) of each triangle."""
        theta = self.hinge_angles(displacement)
        return (self.curvature_map @ theta).reshape(self.n_cells, 3, -1).transpose(2, 0, 1)

    def hinge_angles(self, displacement: np.ndarray) -> np.ndarray:
        """Signed edge rotations ``(hinges, B)``: interior hinges first, then clamped ones."""
        return self._hinges(*self._edges(displacement, self._workspace(displacement.shape[0])[2])[:3])[0]

    def nodal_von_mises(self, element_output: np.ndarray) -> np.ndarray:
        """Von Mises stress per node ``(..., N)`` from per-triangle ``(..., T, 6)`` outputs:
        sigma = S +- 6 M / t^2 at the two surfaces, the larger of the two per triangle,
        averaged to the nodes with the triangles' areas as weights."""
        out = np.asarray(element_output, dtype=float)
        s, m = out[..., :3], out[..., 3:] * (6.0 / self.thickness**2)
        worst = np.maximum(_von_mises(s + m), _von_mises(s - m))
        return worst @ self._node_average.T

    # ------------------------------------------------------------- internals

    def _workspace(self, batch: int) -> tuple[np.ndarray, list, list]:
        """Per batch size: the force slots (3, slots, B), and the membrane coefficients and
        reference edges broadcast to B trajectories (a (T, 1) operand makes numpy loop over
        B-long rows, 3 x slower); large one-off batches (finite differences) skip the copy."""
        if batch not in self._buffers:
            if len(self._buffers) > 4:
                self._buffers.clear()
            coef, ref = [self._gram_to_c, self._s_to_q], [*self._ref_edges, self._ref_gram]
            if batch <= 256:
                coef, ref = (
                    [np.ascontiguousarray(np.broadcast_to(a, (*a.shape[:-1], batch))) for a in x] for x in (coef, ref)
                )
            self._buffers[batch] = (np.empty((3, self._n_slots, batch)), coef, ref)
        return self._buffers[batch]

    def _edges(self, displacement: np.ndarray, ref: list) -> tuple[np.ndarray, np.ndarray, tuple, tuple]:
        """Edges e1 = x1 - x0, e2 = x2 - x0 of every triangle (3, T, B), their Gram matrix
        (|e1|^2, |e2|^2, e1 . e2), which fixes the triangle's shape, and its change from the
        reference. Built from displacement differences, so that the change (the strain)
        carries no round-off of the coordinates: relative, not absolute, precision."""
        u = np.ascontiguousarray(displacement.transpose(2, 1, 0))  # (3, N, B)
        u0 = np.take(u, self.cells[:, 0], axis=1)
        du1, du2 = np.take(u, self.cells[:, 1], axis=1) - u0, np.take(u, self.cells[:, 2], axis=1) - u0
        r1, r2, g0 = ref
        e1, e2 = r1 + du1, r2 + du2
        # |e|^2 - |r|^2 = (e + r) . du;  e1 . e2 - r1 . r2 = du1 . e2 + r1 . du2.
        change = (_dot(du1, e1 + r1), _dot(du2, e2 + r2), _dot(du1, e2) + _dot(r1, du2))
        return e1, e2, tuple(g0[i] + change[i] for i in range(3)), change

    def _membrane(self, e1, e2, change, coef, out) -> tuple[np.ndarray, np.ndarray]:
        """CST forces on the three vertices into ``out`` (3, 3, T, B); stress (3, T, B) and
        energy (B,). Works from the Gram matrix, so most arithmetic is on scalars."""
        c = _mix(coef[0], change)  # 2 x Green-Lagrange strain C - I = d^T (G - G_ref) d
        g11, g22, g12 = 0.5 * c[0], 0.5 * c[1], 0.5 * c[2]
        trace = self.lam * (g11 + g22)
        stress = np.stack([trace + self.two_mu * g11, trace + self.two_mu * g22, self.two_mu * g12])
        q11, q22, q12 = _mix(coef[1], stress)
        # Forces -dU/de1 = -(q11 e1 + q12 e2), -dU/de2 = -(q12 e1 + q22 e2); vertex 0 balances.
        np.multiply(e1, -q11, out=out[:, 1])
        out[:, 1] -= e2 * q12
        np.multiply(e2, -q22, out=out[:, 2])
        out[:, 2] -= e1 * q12
        np.add(out[:, 1], out[:, 2], out=out[:, 0])
        np.negative(out[:, 0], out=out[:, 0])
        density = 0.5 * (stress[0] * g11 + stress[1] * g22) + stress[2] * g12
        return stress, (self.thickness * self.area) @ density

    def _hinges(self, e1: np.ndarray, e2: np.ndarray, gram: tuple) -> tuple[np.ndarray, tuple, tuple]:
        """Hinge angles ``(hinges, B)`` and the pieces of their gradients: per side the
        normal N (length 2 x area), l / |N|^2 (so that N l / |N|^2 = n / h, the unit normal
        over the opposite vertex's height) and that vertex's abscissa along the edge (0 at
        a, 1 at b). Lengths and abscissae follow from the Gram matrix."""
        g11, g22, g12 = gram
        inv2 = 1.0 / (g11 * g22 - g12 * g12)  # 1 / |e1 x e2|^2 (Lagrange's identity)
        normal = _cross(e1, e2)
        # Per local edge k (index k T + t): a -> b, squared length, abscissa of the opposite vertex.
        edges = np.concatenate([e2 - e1, -e2, e1], axis=1)
        lsq = np.concatenate([g11 + g22 - 2 * g12, g22, g11])
        ratio = np.concatenate([g11 - g12, g22 - g12, g12]) / lsq
        length = np.sqrt(lsq)
        theta = np.empty((self.n_hinges, e1.shape[2]))
        nh = self.h_a.size
        # Interior: rotation from t1's normal to t2's about the axis b -> a, positive when the
        # surface turns up (a valley, positive curvature) on crossing the edge out of t1; the
        # normals' lengths cancel in the arctangent, which stays exact at any rotation.
        n1, n2 = np.take(normal, self.h_t1, axis=1), np.take(normal, self.h_t2, axis=1)
        edge, l1 = np.take(edges, self.h_side1, axis=1), length[self.h_side1]
        np.arctan2(_triple(n2, n1, edge) / l1, _dot(n1, n2), out=theta[:nh])
        # Seen from t2 the edge runs b -> a, so its abscissa of d counts from b.
        interior = (n1, l1 * inv2[self.h_t1], ratio[self.h_side1], n2, l1 * inv2[self.h_t2], 1.0 - ratio[self.h_side2])
        # Clamped: against the ghost's fixed normal e_z, (n1 x e_z) . (a - b) = n1_x e_y - n1_y e_x.
        n1, edge, l1 = np.take(normal, self.c_t, axis=1), np.take(edges, self.c_side, axis=1), length[self.c_side]
        np.arctan2((n1[0] * edge[1] - n1[1] * edge[0]) / l1, n1[2], out=theta[nh:])
        return theta, interior, (n1, l1 * inv2[self.c_t], ratio[self.c_side])


def _hinge_forces(moment, n1, s1, r1, n2=None, s2=None, r2=None, out=None) -> None:
    """Forces -m grad(theta) into ``out``: slots (c, d, b, a), or (c, b, a) for a clamped hinge.

    grad_c = n_c / h_c and grad_d = n_d / h_d (moving an outer vertex along its triangle's
    normal tilts that triangle about the edge); the edge vertices b and a take the
    shares r and 1 - r of each with the opposite sign, which keeps the total force and
    moment zero."""
    mc = moment * s1
    np.multiply(n1, -mc, out=out[:, 0])
    if n2 is None:
        np.multiply(n1, mc * r1, out=out[:, 1])
        np.add(out[:, 0], out[:, 1], out=out[:, 2])
    else:
        md = moment * s2
        np.multiply(n2, -md, out=out[:, 1])
        np.multiply(n1, mc * r1, out=out[:, 2])
        out[:, 2] += n2 * (md * r2)
        np.add(out[:, 0], out[:, 1], out=out[:, 3])
        out[:, 3] += out[:, 2]
    np.negative(out[:, -1], out=out[:, -1])


def _mix(coef: np.ndarray, v) -> list[np.ndarray]:
    """Per-item 3 x 3 linear maps ``coef`` (T, 3, 3, 1) applied to three (T, B) arrays."""
    return [coef[:, i, 0] * v[0] + coef[:, i, 1] * v[1] + coef[:, i, 2] * v[2] for i in range(3)]


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("i...,i...->...", a, b)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _triple(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(a x b) . c, without forming the cross product."""
    return (a[1] * b[2] - a[2] * b[1]) * c[0] + (a[2] * b[0] - a[0] * b[2]) * c[1] + (a[0] * b[1] - a[1] * b[0]) * c[2]


def _von_mises(s: np.ndarray) -> np.ndarray:
    """Plane-stress von Mises of tensor components (..., 3) = (s11, s22, s12)."""
    s11, s22, s12 = s[..., 0], s[..., 1], s[..., 2]
    return np.sqrt(np.maximum(s11 * s11 + s22 * s22 - s11 * s22 + 3 * s12 * s12, 0.0))
