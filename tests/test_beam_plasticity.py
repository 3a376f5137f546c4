"""Bilinear elastoplastic fibres: one element under cyclic strain, and a whole beam's
permanent set after a strong load."""

from __future__ import annotations

import numpy as np
import pytest

from src.physics.explicit import simulate
from src.scenes.beam import build_model, setup

E, H, SY, A = 2.6e9, 1.0e9, 2.5e7, 0.06
EP = E * H / (E + H)


def axial_cycle(model, strains: np.ndarray) -> np.ndarray:
    """Axial stress of a one-element bar driven through ``strains`` (uniform strain,
    no bending), read back from the element's end force."""
    state = model.initial_state(1)
    stress = []
    length = model.rest_length[0]
    for eps in strains:
        q = np.zeros((1, 2, 3))
        q[0, 1, 0] = eps * length
        end_forces, state = model.element_forces(q, state)
        stress.append(-end_forces[0, 0, 3] / A)  # tension pulls the receiver back
    return np.array(stress)


def one_element(tiny_beam, hardening: str):
    return build_model(
        tiny_beam("data.geometry.elements=1", f"data.material.hardening={hardening}", scene="elastoplastic_beam").data
    )


def legs(*turns: float, per_leg: int = 400) -> np.ndarray:
    pts = [np.linspace(a, b, per_leg, endpoint=False) for a, b in zip(turns[:-1], turns[1:])]
    return np.concatenate([*pts, [turns[-1]]])


def test_kinematic_hysteresis_loop_has_yield_hardening_unloading_and_residual_strain(tiny_beam):
    model = one_element(tiny_beam, "kinematic")
    ey = SY / E
    strain = legs(0.0, 4 * ey, -4 * ey, 4 * ey, -4 * ey, 4 * ey)
    stress = axial_cycle(model, strain)
    slope = np.diff(stress) / np.diff(strain)

    first = strain[1:] <= 4 * ey + 1e-15  # the virgin loading leg
    first[400:] = False
    elastic = np.abs(strain[1:]) < ey * 0.999
    np.testing.assert_allclose(slope[first & elastic], E, rtol=1e-9)
    yielded = np.flatnonzero(first & (slope < 0.999 * E))[0]
    assert stress[yielded] == pytest.approx(SY, abs=E * (strain[1] - strain[0]))  # within one increment
    plastic = first & (strain[1:] > 1.01 * ey)
    np.testing.assert_allclose(slope[plastic], EP, rtol=1e-9)

    peak = stress[400]
    assert peak == pytest.approx(SY + EP * (4 * ey - ey), rel=1e-9)
    # Unloading is elastic until the reversed yield at peak - 2 sigma_Y (kinematic).
    unload = slice(400, 800)
    down = slope[unload]
    assert down[:100] == pytest.approx(np.full(100, E), rel=1e-9)
    # Residual plastic strain where the unloading line crosses zero stress.
    s, e = stress[unload], strain[unload]
    crossing = np.flatnonzero((s[:-1] > 0) & (s[1:] <= 0))[0]
    residual = np.interp(0.0, s[crossing : crossing + 2][::-1], e[crossing : crossing + 2][::-1])
    assert residual == pytest.approx(4 * ey - peak / E, rel=1e-6)
    # The loop closes: the second cycle retraces the first.
    np.testing.assert_allclose(stress[1200:2001], stress[400:1201], rtol=1e-9, atol=1e-6 * SY)


def test_isotropic_hardening_widens_the_elastic_range(tiny_beam):
    model = one_element(tiny_beam, "isotropic")
    ey = SY / E
    strain = legs(0.0, 4 * ey, -4 * ey)
    stress = axial_cycle(model, strain)
    peak = stress[400]
    slope = np.diff(stress[400:]) / np.diff(strain[400:])
    reverse = np.flatnonzero(slope < 0.999 * E)[0]
    # After loading to `peak` the yield stress is `peak` in both directions.
    assert stress[400 + reverse] == pytest.approx(-peak, abs=E * (strain[1] - strain[0]))


def test_elastoplastic_beam_keeps_a_permanent_set_and_elastic_beam_does_not(tiny_beam):
    steps = 6000
    sets = {}
    for scene in ("elastic_beam", "elastoplastic_beam"):
        beam = setup(tiny_beam("data.damping.ratio=1.0", "data.damping.kind=mass", scene=scene).data)
        load = np.zeros((1, steps, 11, 3))
        t = np.arange(steps) * beam.dt
        load[0, :, 5, 1] = -6e5 * np.sin(np.pi * t / 1.5) * (t < 1.5)  # a 1.5 s half-sine push down
        record = simulate(
            beam.stepper, beam.equilibrium, beam.equilibrium_state, load, beam.gravity_force, beam.substeps
        )
        sets[scene] = record.displacement[0, -1, 5, 1] - beam.equilibrium[0, 5, 1]
        assert np.abs(record.velocity[0, -1]).max() < 1e-3  # it has come to rest
    assert abs(sets["elastic_beam"]) < 1e-4
    assert sets["elastoplastic_beam"] < -0.05  # a permanent sag of centimetres to metres
