"""Property-based: random valid small beams and loads pass through generation, a few
training steps and a rollout that keeps the supports and whose reported errors are those
of its saved predictions; random invalid values are refused by the validator."""
from __future__ import annotations

import math
import tempfile

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from src.common.errors import ConfigError
from src.run import train_and_evaluate
from tests.conftest import compose_config

PHYSICS = {
    "data.geometry.length": st.floats(10.0, 100.0),
    "data.geometry.elements": st.integers(2, 6),
    "data.geometry.area": st.floats(0.01, 0.2),
    "data.geometry.inertia": st.floats(0.01, 1.0),
    "data.material.youngs_modulus": st.floats(1e8, 1e11),
    "data.material.density": st.floats(1000.0, 8000.0),
    "data.damping.ratio": st.floats(0.0, 0.2),
}
SIZES = [
    "data.steps=40", "data.splits.train.trajectories=2", "data.splits.valid.trajectories=1",
    "data.splits.test.trajectories=1", "data.splits.sine.trajectories=1", "train.max_steps=2", "train.val_every=1",
    "train.val_horizon=5", "model.window=5", "model.batch_size=2", "eval.horizons=[5,10]",
    "eval.starts=[2]",
]
FAST = settings(max_examples=6, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))


def overrides(values: dict) -> list[str]:
    return [f"{k}={v!r}" if isinstance(v, float) else f"{k}={v}" for k, v in values.items()]


@FAST
@given(physics=st.fixed_dictionaries(PHYSICS), force=st.floats(1e2, 1e6), model=st.sampled_from(["piers", "baseline1"]))
def test_random_valid_beams_generate_train_and_roll_out(physics, force, model):
    with tempfile.TemporaryDirectory() as tmp:
        load = f"data.loads.white_noise.force_std=[{force},{2 * force}]"
        cfg = compose_config("run", ["scale=tiny", f"model={model}", f"paths.data_dir={tmp}/data",
                                     f"paths.output_dir={tmp}/run", load, *SIZES, *overrides(physics)])
        metrics = train_and_evaluate(cfg)
        with h5py.File(f"{tmp}/run/rollouts.h5") as f:
            pred, truth = f["prediction"][()], f["ground_truth"][()]
    assert math.isfinite(metrics["one_step_rmse"]) and set(metrics["rollout_rmse"]) == {"5", "10"}
    # The supports (a pin at the first node, a roller at the last) keep their recorded values.
    assert np.array_equal(pred[:, :, 0, :2], truth[:, :, 0, :2])
    assert np.array_equal(pred[:, :, -1, 1], truth[:, :, -1, 1])
    for h, value in metrics["rollout_rmse"].items():
        if value is not None:
            assert value == pytest.approx(np.sqrt(np.mean((pred[:, : int(h)] - truth[:, : int(h)]) ** 2)))
    assert metrics["reference"]["one_step_rmse"] > 0 and np.abs(truth).max() > 0  # the beam moves


@FAST
@given(key=st.sampled_from(sorted(PHYSICS)), value=st.sampled_from([0, -1.5, -1000]))
def test_random_invalid_values_are_refused_naming_the_key(key, value):
    if key == "data.damping.ratio" and value == 0:
        value = -0.1  # zero damping is valid
    with tempfile.TemporaryDirectory() as tmp:
        cfg = compose_config("run", ["scale=tiny", f"paths.data_dir={tmp}/data", f"paths.output_dir={tmp}/run",
                                     *SIZES, f"{key}={value}"])
        with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
            train_and_evaluate(cfg)
