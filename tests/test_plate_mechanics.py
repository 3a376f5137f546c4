"""The nonlinear shell of the plate scene against closed-form and independent solutions,
each with its tolerance stated: the curvature fit, exact gradients, rigid motion, stress,
the cantilever's frequencies against a converged Kirchhoff-plate Ritz solution, static
deflection against beam theory, a large deflection against the elastica, and energy."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from numpy.polynomial import legendre
from scipy.integrate import solve_ivp
from scipy.linalg import eigh, solve
from scipy.optimize import brentq

from src.physics.explicit import simulate
from src.physics.modal import tangent_stiffness
from src.physics.shell import ShellModel, rectangle_mesh
from src.scenes.plate import setup
from tests.conftest import compose_config

E, NU, RHO, T = 2.1e9, 0.3, 7850.0, 0.002  # Table 4
L, W = 0.1, 0.05


def plate(nx: int, ny: int, length=L, width=W, nu=NU, clamped=True, jitter=0.0) -> ShellModel:
    pos, cells = rectangle_mesh(length, width, nx, ny)
    if jitter:  # shift interior nodes randomly by up to ``jitter`` cell sizes: an irregular mesh
        inner = (pos[:, 0] > 0) & (pos[:, 0] < length) & (pos[:, 1] > 0) & (pos[:, 1] < width)
        step = np.array([length / nx, width / ny])
        pos = pos + inner[:, None] * np.random.default_rng(3).uniform(-jitter, jitter, pos.shape) * step
    fixed = np.isclose(pos[:, 0], 0.0) if clamped else np.zeros(len(pos), bool)
    return ShellModel(pos, cells, T, E, nu, RHO, fixed)


def rotation(axis, angle: float) -> np.ndarray:
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    cross = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * cross + (1 - math.cos(angle)) * cross @ cross


def moved(model: ShellModel, world: np.ndarray) -> np.ndarray:
    """Displacement ``(1, N, 3)`` that puts the nodes at ``world``."""
    return (world - model.reference)[None]


def static_solution(model: ShellModel, load: np.ndarray, increments: int) -> np.ndarray:
    """Static equilibrium under a dead ``load`` (N, 3) by Newton's method on the finite-
    difference tangent, the load applied in equal increments."""
    free = ~model.fixed.ravel()
    q, state = np.zeros(load.shape), model.initial_state(1)
    for k in range(1, increments + 1):
        for _ in range(25):
            residual = (k / increments * load + model.internal_forces(q[None], state)[0][0]).ravel()[free]
            # Round-off puts a floor near 1e-6 of a small load (stretch forces of the deflection).
            if np.abs(residual).max() < 1e-5 * np.abs(load).max():
                break
            dq = np.zeros(q.size)
            dq[free] = solve(tangent_stiffness(model, q, state, 1e-8), residual, assume_a="sym")
            q = q + dq.reshape(q.shape)
        else:
            raise AssertionError(f"Newton did not converge at increment {k}")
    return q


def tip_load(model: ShellModel, total: float) -> tuple[np.ndarray, np.ndarray]:
    """A uniform line load along the free end in -z, lumped to its nodes."""
    tip = np.flatnonzero(np.isclose(model.mesh_pos[:, 0], model.mesh_pos[:, 0].max()))
    share = np.ones(tip.size)
    share[[0, -1]] = 0.5
    load = np.zeros((model.n_nodes, 3))
    load[tip, 2] = -total * share / share.sum()
    return load, tip


def ritz_cantilever(aspect: float, nu: float, terms: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """A Kirchhoff plate clamped at x = 0 and free elsewhere, on [0, 1] x [0, 1 / aspect]:
    frequency parameters omega a^2 sqrt(rho t / D), and the tip deflection (at x = 1, at
    the two corners and midway) under a uniform load q, in units of q a^4 / D.
    Rayleigh-Ritz with x^2 P_i(x) P_j(y) (Legendre polynomials, exact Gauss quadrature);
    converged to 4 digits at 12 terms."""
    a, b = 1.0, 1.0 / aspect
    nodes, weights = legendre.leggauss(2 * terms + 4)
    s = 0.5 * (nodes + 1)

    def basis(clamp: bool, size: float) -> np.ndarray:  # (terms, derivative 0..2, points)
        rows = []
        for i in range(terms):
            f = legendre.Legendre.basis(i, domain=[0, 1]).convert(kind=np.polynomial.Polynomial)
            if clamp:
                f = f * np.polynomial.Polynomial([0, 0, 1])
            rows.append([f.deriv(k)(s) / size**k for k in range(3)])
        return np.array(rows)

    def gram(u, v, size):
        return (u[:, None] * v[None] * 0.5 * weights * size).sum(-1)

    x, y = basis(True, a), basis(False, b)
    xx = {(i, j): gram(x[:, i], x[:, j], a) for i in range(3) for j in range(3)}
    yy = {(i, j): gram(y[:, i], y[:, j], b) for i in range(3) for j in range(3)}
    k = (
        np.kron(xx[2, 2], yy[0, 0])
        + np.kron(xx[0, 0], yy[2, 2])
        + nu * (np.kron(xx[2, 0], yy[0, 2]) + np.kron(xx[0, 2], yy[2, 0]))
        + 2 * (1 - nu) * np.kron(xx[1, 1], yy[1, 1])
    )
    frequencies = np.sqrt(eigh(k, np.kron(xx[0, 0], yy[0, 0]), eigvals_only=True))
    one = np.ones_like(s)
    load = np.kron(gram(x[:, 0], one, a), gram(y[:, 0], one, b))
    coef = solve(k, load, assume_a="sym")
    tip = np.array([legendre.Legendre.basis(i, domain=[0, 1])(1.0) for i in range(terms)])  # x^2 = 1 there
    across = np.array([[legendre.Legendre.basis(j, domain=[0, 1])(v) for j in range(terms)] for v in (0, 0.5, 1)])
    return frequencies, across @ coef.reshape(terms, terms).T @ tip


@functools.cache
def stiffness(nx: int, ny: int) -> tuple[ShellModel, np.ndarray]:
    """The clamped Table 4 plate and its stiffness at rest (free DOFs)."""
    model = plate(nx, ny)
    return model, tangent_stiffness(model, np.zeros((model.n_nodes, 3)), model.initial_state(1), 1e-8)


def elastica(alpha: float) -> tuple[float, float]:
    """Tip deflection (transverse, axial) / L of a cantilever under a dead transverse tip
    load, alpha = P L^2 / EI: theta'' = -alpha cos(theta), theta(0) = 0, theta'(1) = 0,
    solved by shooting on the root curvature."""

    def shoot(k0: float) -> np.ndarray:
        rhs = lambda s, y: [y[1], -alpha * math.cos(y[0]), math.sin(y[0]), math.cos(y[0])]  # noqa: E731
        return solve_ivp(rhs, (0, 1), [0, k0, 0, 0], rtol=1e-11, atol=1e-12).y[:, -1]

    end = shoot(brentq(lambda k0: shoot(k0)[1], 0, alpha))
    return end[2], 1 - end[3]


def test_curvature_fit_reproduces_every_constant_curvature_on_an_irregular_mesh():
    model = plate(6, 4, clamped=False, jitter=0.25)
    x, y = model.mesh_pos.T
    k11, k22, k12 = 0.03, -0.04, 0.07  # 1/m: slopes below 0.01, angles linear in them to 1e-4
    world = np.stack([x, y, 0.5 * (k11 * x * x + 2 * k12 * x * y + k22 * y * y)], axis=1)
    # A large rigid motion on top must not change the curvature of any triangle.
    world = world @ rotation([1, -2, 0.5], 2.0).T + np.array([0.3, -1.0, 2.0])
    kappa = model.curvature(moved(model, world))[0]
    interior = (model.tri_hinge >= 0).all(axis=1)  # triangles with three neighbours
    assert interior.sum() >= 10
    # Exact for a quadratic surface up to the O(slope^2) of turning slopes into angles.
    np.testing.assert_allclose(kappa[interior], np.tile([k11, k22, k12], (interior.sum(), 1)), atol=1e-4 * k12)
    # A pure twist meets the free-edge condition (no normal moment), so every triangle,
    # corners included, reproduces it: this is the torsional stiffness a hinge energy lacks.
    twist = np.stack([x, y, 0.05 * x * y], axis=1)
    np.testing.assert_allclose(
        model.curvature(moved(model, twist))[0], np.tile([0, 0, 0.05], (model.n_cells, 1)), atol=1e-4 * 0.05
    )


def test_forces_are_the_exact_gradient_of_the_strain_energy():
    model = plate(5, 3)
    rng = np.random.default_rng(0)
    q = rng.normal(size=(1, model.n_nodes, 3)) * np.array([1e-4, 1e-4, 5e-3]) * ~model.fixed  # rotations ~0.3 rad
    force, _, _ = model.internal_forces(q, model.initial_state(1))
    step = 1e-7
    for node, dof in [(n, d) for n in np.flatnonzero(~model.clamped)[::3] for d in range(3)]:
        plus, minus = q.copy(), q.copy()
        plus[0, node, dof] += step
        minus[0, node, dof] -= step
        energy = [model.internal_forces(p, model.initial_state(1))[2].energy[0] for p in (plus, minus)]
        # Central differences of the energy: truncation ~ step^2, round-off ~ 1e-16 U / step.
        assert force[0, node, dof] == pytest.approx(-(energy[0] - energy[1]) / (2 * step), rel=1e-6, abs=1e-6)


def test_rigid_translation_and_large_rotation_leave_no_force_and_no_stress():
    model = plate(6, 3, clamped=False)
    for angle in (0.0, 0.7, 2.5):
        world = model.reference @ rotation([1, 2, 3], angle).T + np.array([1.0, -2.0, 0.5])
        force, out, state = model.internal_forces(moved(model, world), model.initial_state(1))
        # "Zero" at the round-off of metre-sized coordinates: E t L x 1e-12 = 4e-7 N.
        assert np.abs(force).max() < 1e-12 * E * T * L
        assert np.abs(out[..., :3]).max() < 1e-12 * E and np.abs(out[..., 3:]).max() < 1e-12 * E * T**2
        assert abs(state.energy[0]) < 1e-20 * E * T * L**2


def test_uniform_stretch_gives_the_closed_form_von_mises_stress():
    model = plate(6, 3, clamped=False)
    stretch = np.array([1.01, 0.995, 1.0])  # principal stretches along x and y
    world = (model.reference * stretch) @ rotation([0.2, 1, -0.4], 1.2).T
    force, out, _ = model.internal_forces(moved(model, world), model.initial_state(1))
    g11, g22 = 0.5 * (stretch[:2] ** 2 - 1)  # Green-Lagrange strain
    s11, s22 = E / (1 - NU**2) * (g11 + NU * g22), E / (1 - NU**2) * (g22 + NU * g11)
    von_mises = math.sqrt(s11**2 + s22**2 - s11 * s22)
    np.testing.assert_allclose(model.nodal_von_mises(out)[0], von_mises, rtol=1e-9)
    # A uniform stress loads only the nodes on the plate's edge.
    x, y = model.mesh_pos.T
    inner = (x > 0) & (x < L) & (y > 0) & (y < W)
    assert np.abs(force[0, inner]).max() < 1e-9 * von_mises * T * L


def test_pure_bending_surface_stress_is_six_m_over_t_squared():
    # A strip rolled onto a cylinder of radius R with its chords kept at the rest spacing:
    # no membrane strain, hinge angles 2 asin(h / 2R), and (nu = 0) sigma = 6 M / t^2 = E t / (2R).
    model = plate(10, 4, width=0.02, nu=0.0, clamped=False)
    radius, h = 0.2, L / 10
    phi = np.round(model.mesh_pos[:, 0] / h) * 2 * math.asin(h / (2 * radius))
    world = np.stack([radius * np.sin(phi), model.mesh_pos[:, 1], radius * (1 - np.cos(phi))], axis=1)
    _, out, _ = model.internal_forces(moved(model, world), model.initial_state(1))
    full = (model.tri_hinge >= 0).all(axis=1)
    inner = ~np.isin(np.arange(model.n_nodes), model.cells[~full].ravel())  # nodes of complete triangles only
    assert inner.sum() > 0 and np.abs(out[0, :, :3]).max() < 1e-9 * E
    sigma = E * T / (2 * radius) * (2 * radius * math.asin(h / (2 * radius)) / h)
    np.testing.assert_allclose(model.nodal_von_mises(out)[0, inner], sigma, rtol=1e-6)


def test_cantilever_bending_and_torsion_frequencies_match_kirchhoff_plate_theory():
    # The Ritz solution itself against the published square-cantilever parameters
    # (Barton 1951, via Leissa: 3.492, 8.525, an upper bound good to ~0.6 %).
    np.testing.assert_allclose(ritz_cantilever(1.0, NU)[0][:2], [3.492, 8.525], rtol=0.01)
    reference = ritz_cantilever(L / W, NU)[0][:2]  # 3.439 (bending), 14.80 (torsion)
    d = E * T**3 / (12 * (1 - NU**2))
    errors = []
    for nx, ny in ((10, 5), (20, 10)):  # the scene's mesh is 20 x 10
        model, k = stiffness(nx, ny)
        free = ~model.fixed.ravel()
        eig, vec = eigh(k, np.diag(model.mass.ravel()[free]), subset_by_index=[0, 1])
        found = np.sqrt(eig) * L**2 * math.sqrt(RHO * T / d)
        errors.append(found / reference - 1)
        # Mode 1 bends (symmetric about the centre line), mode 2 twists (antisymmetric).
        mirror = np.lexsort((-model.mesh_pos[:, 1], model.mesh_pos[:, 0]))
        for mode, sign in ((0, 1), (1, -1)):
            z = np.zeros(model.n_nodes * 3)
            z[free] = vec[:, mode]
            z = z.reshape(-1, 3)[:, 2]
            order = np.lexsort((model.mesh_pos[:, 1], model.mesh_pos[:, 0]))
            assert sign * np.corrcoef(z[order], z[mirror])[0, 1] > 0.99
    errors = np.abs(errors)
    # On the scene's mesh: bending -0.3 %, torsion -1.5 %; both converge at second order
    # (halving the cells cuts the error 4-5 x; 40 x 20 cells give -0.07 % and -0.4 %).
    assert errors[1, 0] < 0.005 and errors[1, 1] < 0.02
    assert (errors[0] / errors[1] > 3).all()


def test_self_weight_sag_of_the_scene_plate_matches_kirchhoff_plate_theory():
    # The scene's 20 x 10 mesh under its own weight (lumped nodal weights, linear) against
    # the Ritz solution (1.307 mm) at the free end's corners and middle: measured +0.2 % to
    # +0.7 % (the mesh's diagonals make the corners differ). Beam theory (1.375 mm) and the
    # plate strip q L^4 / 8D (1.251 mm) are both 4-5 % off: the plate is neither.
    model, k = stiffness(20, 10)
    free = ~model.fixed.ravel()
    q = np.zeros(model.n_nodes * 3)
    q[free] = solve(k, model.body_force(9.806).ravel()[free], assume_a="sym")
    tip = np.flatnonzero(np.isclose(model.mesh_pos[:, 0], L))
    tip = tip[np.argsort(model.mesh_pos[tip, 1])][[0, 5, 10]]
    d = E * T**3 / (12 * (1 - NU**2))
    reference = -ritz_cantilever(L / W, NU)[1] * RHO * T * 9.806 * L**4 / d
    np.testing.assert_allclose(q.reshape(-1, 3)[tip, 2], reference, rtol=0.01)


@pytest.mark.parametrize("nu, low, high", [(0.0, 1.0, 1.01), (NU, 1 - NU**2, 1.01)])
def test_small_tip_load_deflects_a_narrow_strip_as_beam_theory(nu, low, high):
    # 0.1 x 0.01 m strip, 20 x 4 cells. With nu = 0 the plate strip is exactly a beam
    # (measured +0.45 %, discretisation). With nu = 0.3 its free sides bend anticlastically
    # except near the clamp, so the deflection lies between the beam's P L^3 / 3EI and the
    # wide plate's (1 - nu^2) x that (measured 0.994).
    width = 0.01
    model = plate(20, 4, width=width, nu=nu)
    load, tip = tip_load(model, 1e-3)
    q = static_solution(model, load, 1)
    beam = 1e-3 * L**3 / (3 * E * width * T**3 / 12)
    assert low <= -q[tip, 2].mean() / beam <= high
    assert np.ptp(q[tip, 2]) < 0.01 * beam  # the end stays level: bending, not twist


def test_large_tip_load_follows_the_elastica():
    # P L^2 / EI = 5: the tip drops 0.71 L, moves in by 0.39 L and turns by 70 degrees;
    # linear theory would put it at 1.67 L. Strip 0.1 x 0.01 m, 20 x 4 cells, nu = 0.
    width, alpha = 0.01, 5.0
    model = plate(20, 4, width=width, nu=0.0)
    load, tip = tip_load(model, alpha * E * width * T**3 / 12 / L**2)
    q = static_solution(model, load, 8)
    transverse, axial = elastica(alpha)
    assert transverse == pytest.approx(0.7138, abs=1e-4) and axial == pytest.approx(0.3876, abs=1e-4)
    # Measured +0.27 % and +0.31 %: the mesh, not the large rotation, limits the accuracy.
    assert -q[tip, 2].mean() / L == pytest.approx(transverse, rel=0.01)
    assert -q[tip, 0].mean() / L == pytest.approx(axial, rel=0.01)


def test_energy_is_conserved_in_undamped_large_amplitude_free_vibration():
    errors = []
    for halve in (False, True):
        overrides = ["data=plate", "scale=tiny", "data.gravity=0", "data.damping.ratio=0"]
        if halve:  # the same run at half the automatic substep
            auto = setup(compose_config("generate", overrides).data).stepper.h
            overrides.append(f"data.solver.substep={auto / 2}")
        scene = setup(compose_config("generate", overrides).data)
        model = scene.model
        # Released from the cantilever rolled onto a cylinder (no membrane strain): the
        # tip starts at a 1 rad slope, far outside small deflection.
        x = model.mesh_pos[:, 0]
        q0 = moved(model, np.stack([L * np.sin(x / L), model.mesh_pos[:, 1], L * (1 - np.cos(x / L))], axis=1))
        state0 = model.internal_forces(q0, model.initial_state(1))[2]
        load = np.zeros((1, 150, model.n_nodes, 3))
        record = simulate(scene.stepper, q0, state0, load, scene.gravity_force, scene.substeps, track_energy=True)
        e = record.energy
        total = e["kinetic"] + e["strain"]
        assert e["kinetic"].max() > 0.5 * total[0, 0]  # the energy really changes form
        errors.append(np.abs(total / total[0, 0] - 1).max())
    # The leapfrog's energy error is O((omega h)^2), carried by the fast membrane modes:
    # 1.2e-3 at the automatic step, a quarter of that at half the step.
    assert errors[0] < 2e-3
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.2)
