"""The cloth model against closed form: energy gradients, rigid-body and patch tests,
bending calibration, wind forces and the static shape of a hanging strip."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from src.physics.cloth import Air, ClothModel, grid_mesh, simulate
from src.scenes.cloth import build_model, setup
from tests.conftest import compose_config

Y, RHO, B = 5000.0, 0.2, 5.0e-4  # stretching stiffness N/m, areal density kg/m^2, bending modulus N m


def model(cells=(6, 3), poisson=0.3, bending=B, width=2.0, height=1.0) -> ClothModel:
    mesh_pos, tri = grid_mesh(width, height, *cells)
    reference = np.stack([mesh_pos[:, 0], np.zeros(len(mesh_pos)), mesh_pos[:, 1]], axis=1)
    return ClothModel(mesh_pos, tri, reference, mesh_pos[:, 0] == 0, RHO, Y, poisson, bending)


def cloth_cfg(*overrides: str):
    return compose_config("generate", ["data=cloth", "scale=tiny", *overrides])


def test_mesh_and_handles_follow_the_config():
    m = build_model(cloth_cfg().data)
    assert m.n_nodes == 45 and m.cells.shape == (64, 3) and len(m.hinges) == 3 * 8 * 4 - 8 - 4
    np.testing.assert_array_equal(m.node_type == 3, m.mesh_pos[:, 0] == 0)  # the pole at u = 0
    assert m.node_type[m.mesh_pos[:, 0] > 0].tolist() == [0] * 40
    np.testing.assert_allclose(m.mass[:, 0].sum(), RHO * 2.0 * 1.0, rtol=1e-12)


@pytest.mark.parametrize("part", [0, 1], ids=["membrane", "bending"])
def test_forces_are_minus_the_energy_gradient(part):
    m = model()
    q = 0.1 * np.random.default_rng(0).standard_normal((1, m.n_nodes, 3))  # strains ~10 %, folds
    x = m._components(q)
    slots = np.zeros((3, m._assemble.shape[1], 1))
    n_tri = 3 * len(m.cells)
    if part == 0:
        m._membrane(x, slots[:, :n_tri].reshape(3, 3, -1, 1))
    else:
        m._bending(x, slots[:, n_tri:].reshape(3, 4, -1, 1))
    force = m._gather(m._assemble, slots)[0]
    eps, grad = 1e-6, np.zeros((m.n_nodes, 3))
    for i in range(m.n_nodes):
        for d in range(3):
            plus, minus = q.copy(), q.copy()
            plus[0, i, d] += eps
            minus[0, i, d] -= eps
            grad[i, d] = (m.energies(plus)[part, 0] - m.energies(minus)[part, 0]) / (2 * eps)
    assert np.abs(grad).max() > 0
    np.testing.assert_allclose(force, -grad, atol=1e-6 * np.abs(grad).max())


def test_rigid_motion_of_the_sheet_has_no_elastic_force_or_energy():
    m = model()
    rotation = Rotation.from_rotvec([0.7, -1.2, 2.1]).as_matrix()
    moved = m.reference @ rotation.T + np.array([3.0, -1.0, 2.0])
    q = (moved - m.reference)[None]
    force, _, _ = m.internal_forces(q, q)
    # Scale: the nodal force of a 1 % stretch is ~ Y * 1e-2 * edge = 0.17 N.
    assert np.abs(force).max() < 1e-9
    assert np.abs(m.energies(q)).max() < 1e-12


def test_patch_test_uniform_in_plane_strain_loads_only_the_boundary():
    m = model(cells=(8, 4))
    strain = np.array([[1.05, 0.03], [0.0, 0.98]])  # stretch, shear and contraction in (u, v)
    rotation = Rotation.from_rotvec([0.3, 0.2, -0.4]).as_matrix()
    in_plane = m.mesh_pos @ strain.T
    moved = np.stack([in_plane[:, 0], np.zeros(m.n_nodes), in_plane[:, 1]], axis=1) @ rotation.T
    q = (moved - m.reference)[None]
    force, _, _ = m.internal_forces(q, q)
    u, v = m.mesh_pos.T
    interior = (u > 0) & (u < 2.0) & (v > 0) & (v < 1.0)
    assert np.abs(force[0, interior]).max() < 1e-9 * np.abs(force).max()
    np.testing.assert_allclose(force[0].sum(axis=0), 0.0, atol=1e-9)  # self-equilibrated
    # Energy: area x W(S) for the polar stretch S of the strain, in closed form.
    sigma = np.linalg.svd(strain, compute_uv=False)
    mu, lam = Y / 2.6, Y * 0.3 / (1 - 0.09)
    w = mu * ((sigma - 1) ** 2).sum() + 0.5 * lam * (sigma.sum() - 2) ** 2
    membrane, bending = m.energies(q)[:, 0]
    assert membrane == pytest.approx(2.0 * w, rel=1e-12) and abs(bending) < 1e-20


@pytest.mark.parametrize("axis", [0, 1], ids=["along_u", "along_v"])
def test_cylinder_stores_the_continuum_bending_energy(axis):
    # Bent isometrically to curvature kappa about a grid line: the hinges store B/2 kappa^2
    # per unit area except in the outermost strip of cells (it has no hinge across), so the
    # total is (n - 1) / n of the continuum value for n cells across the bend.
    cells, kappa = (16, 8), 1.5
    m = model(cells=cells)
    s = m.mesh_pos[:, axis]
    x = m.reference.copy()
    x[:, 1] = (1 - np.cos(kappa * s)) / kappa
    x[:, 0 if axis == 0 else 2] = np.sin(kappa * s) / kappa
    bending = m.energies((x - m.reference)[None])[1, 0]
    n = cells[axis]
    assert bending == pytest.approx(0.5 * B * kappa**2 * 2.0 * (n - 1) / n, rel=1e-9)


def test_wind_force_on_a_plate_facing_and_along_the_flow():
    m = model()
    air = Air(density=1.2, normal_drag=1.0, tangential_drag=0.02)
    q = np.zeros((1, m.n_nodes, 3))
    still = np.zeros_like(q)
    facing = m.aero_forces(q, still, np.array([[0.0, 8.0, 0.0]]), air)[0]  # along the normal y
    np.testing.assert_allclose(facing.sum(0), [0.0, 0.5 * 1.2 * 1.0 * 2.0 * 64.0, 0.0], rtol=1e-12, atol=1e-12)
    along = m.aero_forces(q, still, np.array([[8.0, 0.0, 0.0]]), air)[0]  # in the plane: skin friction only
    np.testing.assert_allclose(along.sum(0), [0.5 * 1.2 * 0.02 * 2.0 * 64.0, 0.0, 0.0], rtol=1e-12, atol=1e-12)
    # The cloth moving with the wind feels nothing.
    wind = np.array([[3.0, -2.0, 1.0]])
    moving = np.broadcast_to(wind[:, None], q.shape)
    assert np.abs(m.aero_forces(q, moving, wind, air)).max() < 1e-15


def test_hanging_strip_comes_to_rest_at_the_closed_form_extension():
    # Gravity along +x pulls the flag away from its pole: a strip hanging from a horizontal
    # support. Without lateral contraction (nu = 0) the membrane is a bar whose Biot strain
    # is linear in the tension rho g (L - X), so the free edge hangs down rho g L^2 / (2 Y),
    # at any strain (here 8 % at the support). Lumped masses reproduce it exactly in 1D.
    soft = 50.0
    cfg = cloth_cfg(
        "data.gravity=[9.81,0,0]",
        "data.material.poisson=0",
        f"data.material.stretch_stiffness={soft}",
        "data.damping.mass=25",  # about critical for the first axial mode (12 rad/s)
    )
    cloth = setup(cfg.data)
    steps = 200  # 4 s
    record = simulate(cloth.stepper, np.zeros((1, steps, 3)), cloth.gravity_force, cloth.air, cloth.substeps)
    final = record.displacement[0, -1]
    free_edge = cloth.model.mesh_pos[:, 0] == 2.0
    expected = RHO * 9.81 * 2.0**2 / (2 * soft)
    # The criss-cross diagonals shear the strip slightly: 0.2 % along the edge, 0.02 % mean.
    np.testing.assert_allclose(final[free_edge, 0].mean(), expected, rtol=5e-4)
    np.testing.assert_allclose(final[free_edge, 0], expected, rtol=3e-3)
    assert np.abs(final[:, 1]).max() == 0.0  # in-plane loading stays exactly in plane
    # At rest: no residual velocity, and the elastic forces balance the weight.
    assert np.abs(record.velocity[0, -1]).max() < 1e-9  # m/s
    force, _, _ = cloth.model.internal_forces(final[None], None)
    residual = (force[0] + cloth.gravity_force)[~cloth.model.fixed]
    assert np.abs(residual).max() < 1e-9 * np.abs(cloth.gravity_force).max()
