"""The plate's explicit solver under stiff and extreme cases: it picks a stable substep
itself, stays finite far beyond the training loads, and refuses an unstable step given
by the user with a one-line message."""

from __future__ import annotations

import math

import numpy as np
import pytest
from omegaconf import open_dict

from src.common.errors import SolverError
from src.physics.explicit import CentralDifference, energy_balance_error, simulate
from src.physics.modal import stable_step
from src.scenes.plate import sample_loads, setup
from src.scenes.structure import response
from tests.conftest import compose_config


def tiny(*overrides: str):
    return compose_config("generate", ["data=plate", "scale=tiny", *overrides])


def white_noise_run(cfg, steps: int, count: int = 2):
    plate = setup(cfg.data)
    load, _ = sample_loads(cfg.data, 7, 0, count, steps, plate.model, count)
    return plate, response(plate, load, track_energy=True)


def test_stiff_material_gets_more_substeps_and_stays_stable():
    default = setup(tiny().data)
    plate, record = white_noise_run(tiny("data.material.youngs_modulus=2.1e12"), steps=10)
    # 1000 x stiffer: every frequency sqrt(1000) x higher (mass damping follows mode 1, so
    # the damped limit scales alike), and the substep shrinks with them: 30 -> 928 per
    # data step, each at most 0.8 of the stable limit.
    np.testing.assert_allclose(plate.frequencies / default.frequencies, math.sqrt(1000), rtol=1e-4)
    limit = stable_step(plate.frequencies, plate.stepper.alpha, plate.stepper.beta)
    assert plate.substeps == math.ceil(5e-4 / (0.8 * limit)) and plate.substeps > 30 * default.substeps
    assert plate.stepper.h <= 0.8 * limit
    assert np.isfinite(record.displacement).all()
    assert energy_balance_error(record.energy).max() < 0.01


def test_extreme_loads_with_large_rotations_stay_finite():
    cfg = tiny()
    typical = math.sqrt(np.prod(cfg.data.loads.white_noise.force_std))
    force = 100 * typical  # 100 x the geometric mean of the training range, 3 x its top
    plate, record = white_noise_run(tiny(f"data.loads.white_noise.force_std=[{force},{force}]"), steps=200)
    motion = record.displacement - plate.equilibrium[:, None]
    assert np.abs(motion[..., 2]).max() > 0.3 * cfg.data.geometry.length  # far beyond small deflection
    assert np.isfinite(record.displacement).all() and np.isfinite(record.element_output).all()
    # Rough white-noise forcing at the data rate: a per-cent energy error, not a blow-up.
    assert energy_balance_error(record.energy).max() < 0.05


def test_user_step_above_the_stable_limit_is_refused_in_one_line():
    with pytest.raises(SolverError) as info:
        setup(tiny("data.solver.substep=5e-5").data)
    text = str(info.value)
    assert "data.solver.substep=5e-05 s is above the stable limit" in text and "\n" not in text


def test_user_step_below_the_limit_is_used():
    plate = setup(tiny("data.gravity=0", "data.solver.substep=1e-5").data)
    assert plate.substeps == 50 and plate.stepper.h == pytest.approx(1e-5)


@pytest.mark.parametrize("factor, stays_bounded", [(0.95, True), (1.05, False)])
def test_the_computed_stable_step_is_the_real_limit(factor, stays_bounded):
    plate = setup(tiny("data.gravity=0").data)
    s, model = plate.stepper, plate.model
    limit = stable_step(plate.frequencies, s.alpha, s.beta)
    stepper = CentralDifference(model, factor * limit, s.alpha, s.beta)
    q0 = np.random.default_rng(0).normal(size=(1, model.n_nodes, 3)) * 1e-9 * ~model.fixed
    state = model.internal_forces(q0, model.initial_state(1))[2]
    load = np.zeros((1, 3000, model.n_nodes, 3))
    try:
        with np.errstate(all="ignore"):  # the unstable run overflows on purpose
            record = simulate(stepper, q0, state, load, plate.gravity_force, 1)
        grown = np.abs(record.displacement[0, -1]).max() / np.abs(q0).max()
    except SolverError:
        grown = np.inf
    assert (grown < 10) == stays_bounded


def test_rayleigh_damping_is_reachable_and_costs_substeps():
    # Table 4's ratio of 1 as Rayleigh damping at modes 1 and 3: the beta K term damps the
    # membrane modes far beyond critical, and the damped limit shrinks the step with it.
    mass = setup(tiny("data.gravity=0", "data.damping.ratio=1.0").data)
    cfg = tiny("data.gravity=0", "data.damping.ratio=1.0", "data.damping.kind=rayleigh")
    with open_dict(cfg):
        cfg.data.solver.batch = 1
    rayleigh = setup(cfg.data)
    assert rayleigh.stepper.beta > 0 and mass.stepper.beta == 0
    assert rayleigh.substeps > 20 * mass.substeps
