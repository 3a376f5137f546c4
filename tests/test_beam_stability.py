"""The explicit solver under stiff and extreme cases: it picks a stable step itself
and refuses an unstable one given by the user."""

from __future__ import annotations

import math

import numpy as np
import pytest

from src.common.errors import SolverError
from src.physics.explicit import CentralDifference, energy_balance_error, simulate
from src.physics.modal import stable_step
from src.scenes.beam import energy_error, sample_loads, setup
from src.scenes.structure import response


def run_white_noise(cfg, steps: int, count: int = 4):
    beam = setup(cfg.data)
    load, *_ = sample_loads(cfg.data, "white_noise", 7, 0, count, steps, beam.model)
    return beam, response(beam, load, track_energy=True)


def test_stiff_material_gets_substeps_and_stays_stable(tiny_beam):
    default = setup(tiny_beam().data)
    beam, record = run_white_noise(tiny_beam("data.material.youngs_modulus=2.6e12"), steps=400)
    # 1000 x stiffer: frequencies sqrt(1000) x higher, and the step shrinks with them
    # (Rayleigh damping scales too, so the stable omega h stays the same) from one
    # step per 1 ms to 16, at 0.8 of the damped scheme's limit.
    np.testing.assert_allclose(beam.frequencies / default.frequencies, math.sqrt(1000), rtol=1e-4)
    limit = stable_step(beam.frequencies, beam.stepper.alpha, beam.stepper.beta)
    assert default.substeps == 1 and beam.substeps == math.ceil(1e-3 / (0.8 * limit)) == 16
    assert beam.stepper.h <= 0.8 * limit
    assert np.isfinite(record.displacement).all()
    assert energy_balance_error(record.energy).max() < 0.01


def test_extreme_load_with_large_rotations_stays_stable(tiny_beam):
    # 100 x the typical (geometric-mean) amplitude of the default white-noise range.
    cfg = tiny_beam()
    force = 100 * math.sqrt(np.prod(cfg.data.loads.white_noise.force_std))
    moment = 100 * math.sqrt(np.prod(cfg.data.loads.white_noise.moment_std))
    cfg = tiny_beam(
        f"data.loads.white_noise.force_std=[{force},{force}]",
        f"data.loads.white_noise.moment_std=[{moment},{moment}]",
        "data.loads.white_noise.dofs=[y,rotation]",
    )
    beam, record = run_white_noise(cfg, steps=2000)
    rotation = np.abs(record.displacement[..., 2] - beam.equilibrium[..., 2]).max()
    assert rotation > 1.0  # radians: far beyond small deformation
    assert np.isfinite(record.displacement).all()
    # Rough white-noise forcing at the data step: about 1 % energy error, not a blow-up.
    assert energy_balance_error(record.energy).max() < 0.05


def test_user_step_above_the_stable_limit_is_refused(tiny_beam):
    with pytest.raises(SolverError, match=r"data.solver.substep=0.01 s is above the stable limit"):
        setup(tiny_beam("data.solver.substep=0.01").data)


def test_user_step_must_divide_the_data_step(tiny_beam):
    with pytest.raises(SolverError, match="must divide"):
        setup(tiny_beam("data.solver.substep=0.0003").data)


def test_user_step_below_the_limit_is_used(tiny_beam):
    beam = setup(tiny_beam("data.solver.substep=0.00025").data)
    assert beam.substeps == 4 and beam.stepper.h == pytest.approx(2.5e-4)


@pytest.mark.parametrize("factor, stays_bounded", [(0.95, True), (1.05, False)])
def test_the_computed_stable_step_is_the_real_limit(tiny_beam, factor, stays_bounded):
    beam = setup(tiny_beam("data.gravity=0").data)
    s = beam.stepper
    limit = stable_step(beam.frequencies, s.alpha, s.beta)
    stepper = CentralDifference(beam.model, factor * limit, s.alpha, s.beta)
    q0 = np.random.default_rng(0).normal(size=(1, 11, 3)) * 1e-6 * ~beam.model.fixed
    state = beam.model.element_forces(q0, beam.model.initial_state(1))[1]
    load = np.zeros((1, 3000, 11, 3))
    try:
        with np.errstate(all="ignore"):  # the unstable run overflows on purpose
            record = simulate(stepper, q0, state, load, beam.gravity_force, 1)
        grown = np.abs(record.displacement[0, -1]).max() / np.abs(q0).max()
    except SolverError:
        grown = np.inf
    assert (grown < 10) == stays_bounded


def test_the_energy_balance_is_reported_for_elastic_beams_only(tiny_beam):
    elastic, plastic = tiny_beam(), tiny_beam(scene="elastoplastic_beam")
    load, *_ = sample_loads(elastic.data, "white_noise", 7, 0, 2, 200, setup(elastic.data).model)
    assert 0 < energy_error(elastic.data, load) < 1e-2
    assert energy_error(plastic.data, load) is None  # its plastic dissipation is not booked
