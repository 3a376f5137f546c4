"""The cloth solver under stiff and extreme cases: energy decay without wind, strong
gusts, pinned handles, and the stable substep it picks and the one it refuses."""

from __future__ import annotations

import numpy as np
import pytest

from src.common.errors import SolverError
from src.physics.cloth import simulate
from src.physics.explicit import CentralDifference
from src.physics.modal import stable_step
from src.scenes.cloth import check_drag, energy_error, sample_wind, setup
from tests.conftest import compose_config


def cloth_cfg(*overrides: str):
    return compose_config("generate", ["data=cloth", "scale=tiny", *overrides])


def test_total_energy_decays_monotonically_with_damping_and_no_wind():
    # Still air (no wind, no drag) and gravity tilted out of the flag's plane, so that it
    # swings, folds and bends about its pole: only the Rayleigh damping takes energy out.
    cloth = setup(cloth_cfg("data.air.density=0", "data.gravity=[0,5,-8.5]").data)
    record = simulate(cloth.stepper, np.zeros((1, 150, 3)), cloth.gravity_force, cloth.air, cloth.substeps, True)
    e = record.energy
    total = e["kinetic"] + e["membrane"] + e["bending"] + e["gravity"]
    scale = np.abs(total).max()
    assert e["kinetic"].max() > 0.5 * scale and e["bending"].max() > 1e-3 * scale  # it really moves
    assert np.diff(total[0]).max() < 1e-9 * scale  # never rises from one data step to the next
    # Energy balance with the damping's own work: the explicit scheme's error at the auto step.
    assert np.abs(total + e["dissipated"]).max() < 0.02 * scale


def test_strong_gusts_stay_finite_and_the_handles_stay_pinned():
    cfg = cloth_cfg("data.wind.speed=[30,100]")  # 10 x the default mean wind
    cloth = setup(cfg.data)
    wind = sample_wind(cfg.data, 5, 0, 4, 150)
    check_drag(cloth, wind)  # the explicit drag is still accurate at this substep
    record = simulate(cloth.stepper, wind, cloth.gravity_force, cloth.air, cloth.substeps)
    assert np.isfinite(record.displacement).all() and np.isfinite(record.acceleration).all()
    pinned = cloth.model.fixed[:, 0]
    assert (record.displacement[:, :, pinned] == 0).all() and (record.velocity[:, :, pinned] == 0).all()
    assert np.abs(record.displacement).max() > 0.5  # it does stream and flap
    # The membrane stays a membrane: edges stretch by tens of percent at most.
    x = cloth.model.reference + record.displacement
    edges = cloth.model.cells[:, [0, 1]]
    rest = np.linalg.norm(np.diff(cloth.model.reference[edges], axis=1), axis=-1)[:, 0]
    length = np.linalg.norm(x[:, :, edges[:, 1]] - x[:, :, edges[:, 0]], axis=-1)
    assert (length / rest).max() < 1.5


def test_wind_too_strong_for_the_explicit_drag_is_refused():
    cfg = cloth_cfg("data.wind.speed=[3000,3000]")
    with pytest.raises(SolverError, match=r"data.wind: gusts up to .* m/s .* data.solver.substep"):
        check_drag(setup(cfg.data), sample_wind(cfg.data, 0, 0, 1, 20))


def test_user_step_above_the_stable_limit_is_refused():
    with pytest.raises(SolverError, match=r"data.solver.substep=0.002 s is above the stable limit"):
        setup(cloth_cfg("data.solver.substep=0.002").data)


def test_user_step_must_divide_the_data_step():
    with pytest.raises(SolverError, match="must divide"):
        setup(cloth_cfg("data.solver.substep=0.0003").data)


def test_user_step_below_the_limit_is_used_and_stiffer_cloth_gets_more_substeps():
    cloth = setup(cloth_cfg("data.solver.substep=0.0005").data)
    assert cloth.substeps == 40 and cloth.stepper.h == pytest.approx(5e-4)
    auto = setup(cloth_cfg().data)
    stiff = setup(cloth_cfg("data.material.stretch_stiffness=500000").data)
    # 100 x stiffer: the highest frequency is 10 x higher and the step shrinks with it.
    assert stiff.omega_max / auto.omega_max == pytest.approx(10.0, rel=1e-3)
    assert auto.stepper.h <= 0.8 * auto.limit and stiff.stepper.h <= 0.8 * stiff.limit
    assert stiff.substeps > 8 * auto.substeps


@pytest.mark.parametrize("factor, stays_bounded", [(0.95, True), (1.05, False)])
def test_the_computed_stable_step_is_the_real_limit(factor, stays_bounded):
    # Undamped, no load, from a tiny random shake (linear regime): the highest mode rings at
    # 0.95 of the computed limit and grows without bound at 1.05.
    cloth = setup(cloth_cfg("data.damping.mass=0", "data.damping.stiffness=0").data)
    model = cloth.model
    h = factor * stable_step(np.array([cloth.omega_max]), 0.0, 0.0)
    stepper = CentralDifference(model, h, 0.0)
    q = 1e-6 * np.random.default_rng(3).standard_normal((1, model.n_nodes, 3)) * ~model.fixed
    start = (q, np.zeros_like(q))
    zero = np.zeros((1, 400, 3))
    if stays_bounded:
        record = simulate(stepper, zero, np.zeros_like(model.mass), cloth.air, 1, start=start)
        assert np.abs(record.displacement).max() < 10 * np.abs(q).max()
    else:
        with np.errstate(all="ignore"), pytest.raises(SolverError, match="diverged"):
            simulate(stepper, zero, np.zeros_like(model.mass), cloth.air, 1, start=start)


def test_refining_the_substep_converges_at_second_order():
    # The same gusty start (0.5 s) at 1, 1/2 and 1/4 of the auto substep: the differences
    # between successive refinements shrink 4-fold, as for central differences, so the
    # explicit drag and the wind interpolated across substeps keep the scheme second order.
    runs = []
    for k in (1, 2, 4):
        cfg = cloth_cfg(f"data.solver.substep={0.02 / (22 * k)!r}")
        cloth = setup(cfg.data)
        wind = sample_wind(cfg.data, 0, 0, 2, 25)
        runs.append(simulate(cloth.stepper, wind, cloth.gravity_force, cloth.air, cloth.substeps).displacement)
    assert setup(cloth_cfg().data).substeps == 22  # k = 1 is the auto step
    coarse, fine = np.abs(runs[0] - runs[1]).max(), np.abs(runs[1] - runs[2]).max()
    assert 3.5 < coarse / fine < 4.5 and fine < 2e-4  # m


def test_the_energy_balance_in_gusty_wind_closes_to_the_scheme_error():
    cfg = cloth_cfg()
    error = energy_error(cfg.data, sample_wind(cfg.data, 3, 0, 2, 120))
    assert 0 < error < 0.02  # wind work, drag and damping all booked: only the explicit scheme's error is left
