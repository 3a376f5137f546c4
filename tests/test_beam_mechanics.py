"""The VFIFE beam against closed-form mechanics, each with its tolerance stated."""

from __future__ import annotations

import math

import numpy as np
import pytest

from src.physics.explicit import simulate
from src.scenes.beam import build_model, setup

L, E, RHO, A, I, G = 70.0, 2.6e9, 5000.0, 0.06, 0.625, 9.806


def rayleigh_frequency(n: int) -> float:
    """Simply supported Rayleigh beam (Euler-Bernoulli plus rotary inertia), Hz."""
    k = n * math.pi / L
    return k * k * math.sqrt(E * I / (RHO * A)) / math.sqrt(1 + (I / A) * k * k) / (2 * math.pi)


def euler_bernoulli_frequency(n: int) -> float:
    k = n * math.pi / L
    return k * k * math.sqrt(E * I / (RHO * A)) / (2 * math.pi)


def spectral_peaks(signal: np.ndarray, dt: float, count: int) -> np.ndarray:
    """Frequencies of the ``count`` strongest spectral peaks, refined by a parabola
    through the log-magnitudes around each (Hann window)."""
    spec = np.abs(np.fft.rfft((signal - signal.mean()) * np.hanning(signal.size)))
    df = 1.0 / (signal.size * dt)
    peaks = [i for i in range(1, spec.size - 1) if spec[i - 1] < spec[i] > spec[i + 1]]
    peaks = sorted(sorted(peaks, key=lambda i: -spec[i])[:count])
    out = []
    for i in peaks:
        a, b, c = np.log(spec[i - 1 : i + 2])
        out.append((i + 0.5 * (a - c) / (a - 2 * b + c)) * df)
    return np.array(out)


def free_vibration(beam, q0: np.ndarray, steps: int, track_energy: bool = False, impulse=None):
    """Free motion from rest at the deformed shape ``q0`` (1, N, 3), or from an impulse."""
    model = beam.model
    state0 = model.element_forces(q0, model.initial_state(1))[1]
    load = np.zeros((1, steps, model.n_nodes, 3))
    if impulse is not None:
        node, dof, force = impulse
        load[0, 0, node, dof] = force
    return simulate(beam.stepper, q0, state0, load, beam.gravity_force, beam.substeps, track_energy=track_energy)


def sine_shape(model, amplitude: float, mode: int = 1) -> np.ndarray:
    """Transverse mode shape of the simply supported beam, with consistent rotations."""
    x = model.reference[:, 0]
    k = mode * math.pi / L
    q = np.zeros((1, model.n_nodes, 3))
    q[0, :, 1] = amplitude * np.sin(k * x)
    q[0, :, 2] = amplitude * k * np.cos(k * x)
    return q


def test_first_three_bending_frequencies_match_rayleigh_beam(tiny_beam):
    # With I/A = 10.4 m^2 rotary inertia lowers mode 3 by 8 % below Euler-Bernoulli, and
    # the solver carries it (rho I L/2 per node), so Rayleigh theory is the reference.
    beam = setup(tiny_beam("data.gravity=0", "data.damping.ratio=0").data)
    steps = 20000  # 20 s: 0.05 Hz bins, refined well below 0.5 % by the parabola
    record = free_vibration(beam, np.zeros((1, 11, 3)), steps, impulse=(2, 1, 1e6))
    # Node 2 sits at 0.2 L, where modes 1-3 all move; the axial mode does not show in y.
    found = spectral_peaks(record.displacement[0, :, 2, 1], beam.dt, 3)
    expected = np.array([rayleigh_frequency(n) for n in (1, 2, 3)])
    np.testing.assert_allclose(found, expected, rtol=0.005)
    # The same comparison against Euler-Bernoulli fails for mode 3: the theory matters.
    assert abs(found[2] / euler_bernoulli_frequency(3) - 1) > 0.05


def test_static_midspan_deflection_under_self_weight(tiny_beam):
    beam = setup(tiny_beam().data)
    midspan = beam.equilibrium[0, 5, 1]
    q = RHO * A * G
    closed_form = 5 * q * L**4 / (384 * E * I)
    # Gravity acts as nodal weights; ten point loads qL/10 give 0.8 % less than the
    # uniform load. Against that point-load solution the solver agrees to 0.1 %.
    assert midspan == pytest.approx(-closed_form, rel=0.01)
    a = np.linspace(0, L, 11)[1:-1]
    x = L / 2
    point = (
        np.where(
            x >= a,
            a * (L - x) * (2 * L * x - x**2 - a**2),
            (L - a) * x * (L**2 - (L - a) ** 2 - x**2),
        )
        * (q * L / 10)
        / (6 * E * I * L)
    )
    assert midspan == pytest.approx(-point.sum(), rel=0.001)
    # Supports hold and the structure is at rest in equilibrium.
    assert beam.equilibrium[0, 0, :2].tolist() == [0.0, 0.0] and beam.equilibrium[0, -1, 1] == 0.0


@pytest.mark.parametrize("scene", ["elastic_beam", "elastoplastic_beam"])
@pytest.mark.parametrize("angle", [0.0, 0.4, 1.5, 3.0])
def test_rigid_body_motion_gives_zero_internal_forces(tiny_beam, scene, angle):
    model = build_model(tiny_beam(scene=scene).data)
    X = model.reference
    pivot = np.array([12.0, -3.0])
    c, s = math.cos(angle), math.sin(angle)
    moved = (X - pivot) @ np.array([[c, s], [-s, c]]) + pivot + np.array([5.0, -2.5])
    q = np.zeros((1, model.n_nodes, 3))
    q[0, :, :2] = moved - X
    q[0, :, 2] = angle
    forces, _, state = model.internal_forces(q, model.initial_state(1))
    # Round-off of 70 m coordinates times EA/L bounds what "zero" means here.
    assert np.abs(forces).max() < 1e-9 * E * A
    assert np.abs(state.deformation).max() < 1e-12 * L


def test_energy_is_conserved_in_undamped_free_vibration(tiny_beam):
    beam = setup(tiny_beam("data.gravity=0", "data.damping.ratio=0").data)
    # Start from a 4 m sag in mode shapes 1 + 3: large deflection, several frequencies.
    q0 = sine_shape(beam.model, 4.0) + sine_shape(beam.model, 0.5, mode=3)
    record = free_vibration(beam, q0, 10000, track_energy=True)
    e = record.energy
    total = e["kinetic"] + e["strain"]
    # Kinetic energy from step-averaged velocities lags by O(h^2): 1e-3 of the total.
    assert np.abs(total / total[0, 0] - 1).max() < 1e-3
    assert e["kinetic"].max() > 0.5 * total[0, 0]  # energy really changes form


def test_displacement_converges_at_second_order_as_the_step_halves(tiny_beam):
    runs = []
    for substep in (1e-3, 5e-4, 2.5e-4, 1.25e-4):
        beam = setup(tiny_beam("data.gravity=0", f"data.solver.substep={substep}").data)
        q0 = sine_shape(beam.model, 3.0) + sine_shape(beam.model, 0.3, mode=2)
        runs.append(free_vibration(beam, q0, 1000).displacement[0])
    errors = [np.sqrt(np.mean((r - runs[-1]) ** 2)) for r in runs[:-1]]
    # Second order, e(h) = C (h^2 - h_ref^2) with h_ref = h/8: successive ratios are
    # (1 - 1/64) / (1/4 - 1/64) = 4.2 and (1/4 - 1/64) / (1/16 - 1/64) = 5.
    assert errors[0] / errors[1] == pytest.approx(4.2, rel=0.1)
    assert errors[1] / errors[2] == pytest.approx(5.0, rel=0.1)
    assert errors[0] < 1e-3 * np.abs(runs[-1]).max()


def test_unstressed_beam_stays_at_rest_in_equilibrium(tiny_beam):
    beam = setup(tiny_beam().data)
    load = np.zeros((1, 500, 11, 3))
    record = simulate(beam.stepper, beam.equilibrium, beam.equilibrium_state, load, beam.gravity_force, beam.substeps)
    # The relaxation tolerance (1e-7 of the weight) bounds the drift well below 1e-6 m.
    assert np.abs(record.displacement - beam.equilibrium[:, None]).max() < 1e-6
