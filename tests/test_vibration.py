"""The vibration-pattern metrics on signals whose errors are known in closed form."""

from __future__ import annotations

import json
import math

import h5py
import numpy as np
import pandas as pd
import pytest

from src.metrics import vibration_errors, vibration_keys
from src.reports.tables import DISPLACEMENT
from src.reports.vibration import write_vibration

DT, STEPS, HZ = 0.01, 400, 5.0  # 20 periods, the frequency on an FFT bin


def signal(amplitude=1.0, hz=HZ, shift=0.0, nodes=3):
    t = np.arange(STEPS) * DT
    wave = amplitude * np.sin(2 * math.pi * hz * t - shift)
    x = np.stack([wave * (1 + n) for n in range(nodes)], axis=-1)  # (H, N)
    return np.stack([x, 0.5 * x], axis=-1)[None] + 2.0  # (1, H, N, 2), a static offset


def errors(pred, truth):
    return vibration_errors(pred, truth, DT, active=0.1, bands=3)


def test_a_perfect_rollout_has_no_vibration_error():
    assert all(v == pytest.approx(0, abs=1e-9) for v in errors(signal(), signal()).values())


def test_amplitude_phase_and_frequency_errors_are_measured_separately():
    larger = errors(signal(1.5), signal())
    assert larger["amplitude"] == pytest.approx(0.5) and larger["frequency"] == 0
    assert larger["phase"] == pytest.approx(0, abs=1e-9)
    lagging = errors(signal(shift=math.pi / 2), signal())
    assert lagging["phase"] == pytest.approx(math.pi / 2, rel=1e-6)
    assert lagging["amplitude"] == pytest.approx(0, abs=1e-9) and lagging["frequency"] == 0
    doubled = errors(signal(hz=2 * HZ), signal())
    assert doubled["frequency"] == pytest.approx(1.0)


def test_spectral_power_moved_to_high_frequencies_shows_in_the_high_band():
    noisy = signal() + 0.3 * np.sin(2 * math.pi * 40.0 * np.arange(STEPS) * DT)[None, :, None, None]
    found = errors(noisy, signal())
    assert found["psd_low"] < 0.01 and found["psd_high"] > 1.0


def test_a_diverged_rollout_has_no_numbers():
    bad = signal()
    bad[0, -1, 0, 0] = np.inf
    assert all(math.isnan(v) for v in errors(bad, signal()).values())
    assert list(errors(bad, signal())) == vibration_keys(3)


def test_the_report_averages_the_seeds_that_stayed_finite_and_says_how_many(tmp_path):
    amplitudes = {0: 2.0, 1: 3.0, 2: None}  # seed 2 diverged
    runs = []
    for seed, amplitude in amplitudes.items():
        run = tmp_path / f"seed{seed}"
        run.mkdir()
        (run / "metrics.json").write_text(json.dumps({"config": {"data": {"dt": DT}}}))
        pred = signal(amplitude) if amplitude else np.full_like(signal(), np.nan)
        with h5py.File(run / "rollouts.h5", "w") as f:
            f["prediction"], f["ground_truth"] = pred, signal()
        runs.append({"study": None, "paper": True, "quantity": DISPLACEMENT, "label": "Baseline I", "scene": "plate",
                     "scale": "tiny", "table": "table5", "seed": seed, "run_dir": str(run),
                     "diverged_at": None if amplitude else 57, "commit": "c", "machine": "m", "date": "d",
                     "train_seconds": 1.0})
    [written] = write_vibration(pd.DataFrame(runs), tmp_path, active=0.1, bands=3)
    row = next(line for line in written.read_text().splitlines() if line.startswith("| Baseline I"))
    # RMS amplitude 2x and 3x the truth's: 100 % and 200 % too large, 150 % on average.
    assert "| 150.0 (2 of 3 seeds) |" in row
    assert "sweeps=seeds experiment=table5" in written.read_text()
