"""Vibration-pattern errors beside the RMSE tables (paper Sec. 5.3 judges frequency,
amplitude and phase by eye): per model, the errors of ``src.metrics.vibration_errors``
over its saved test rollouts, mean over seeds, written to
results/<scene>/vibration[_<scale>].{md,csv} next to the scene's table."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from src.common.atomic import write_text
from src.harness.run_folder import open_rollouts, read_metrics
from src.metrics import vibration_errors, vibration_keys
from src.reports.index import provenance_notes
from src.reports.tables import DISPLACEMENT, REFERENCE, ROWS, table_command

# Shown as percentages, except the phase (degrees).
HEADINGS = {"frequency": "frequency (%)", "amplitude": "RMS amplitude (%)", "phase": "phase (deg)"}


def run_errors(run_dir: str, active: float, bands: int) -> dict[str, float]:
    dt = float(read_metrics(Path(run_dir) / "metrics.json")["config"]["data"]["dt"])
    with open_rollouts(run_dir) as f:
        return vibration_errors(f["prediction"][()], f["ground_truth"][()], dt, active, bands)


def write_vibration(df: pd.DataFrame, out: Path, active: float, bands: int) -> list[Path]:
    written = []
    tables = df[df["paper"] & (df["quantity"] == DISPLACEMENT) & (df["label"] != REFERENCE)]
    for (scene, scale), runs in tables.groupby(["scene", "scale"]):
        # A diverged rollout's spectrum means nothing: only the seeds that stayed finite are read and averaged.
        rows = [
            {"label": r["label"], "diverged_at": r["diverged_at"],
             **(run_errors(r["run_dir"], active, bands) if pd.isna(r["diverged_at"]) else {})}
            for _, r in runs.iterrows()
        ]
        frame = pd.DataFrame(rows).reindex(columns=["label", "diverged_at", *vibration_keys(bands)])
        grouped = frame.groupby("label")
        order = [r for r in ROWS if r in grouped.groups]
        finite = frame["diverged_at"].isna()
        summary = frame[finite].groupby("label")[vibration_keys(bands)].mean().reindex(order)
        summary["diverged_at"] = grouped["diverged_at"].min()
        summary["seeds"] = grouped.size()
        summary["finite"] = finite.groupby(frame["label"]).sum()
        base = out / str(scene) / ("vibration" if scale == "default" else f"vibration_{scale}")
        write_text(base.with_suffix(".csv"), summary.to_csv(index_label="model"))
        shown = pd.DataFrame(index=summary.index)
        for key in vibration_keys(bands):
            heading = HEADINGS.get(key, f"PSD {key.removeprefix('psd_')} band (%)")
            factor = math.degrees(1.0) if key == "phase" else 100.0
            shown[heading] = [_cell(row, key, factor) for _, row in summary.iterrows()]
        shown.index.name = "Model"
        horizon = _horizon(runs["run_dir"].iloc[0])
        text = [
            f"# Vibration-pattern errors: {scene} ({scale} scale)",
            "",
            f"Over the {horizon}-step test rollouts of the table's runs (mean over the seeds whose rollouts stayed "
            "finite, their share in brackets where some diverged), per node and degree "
            f"of freedom moving with at least {active:g} x the largest RMS of its rollout: relative error of the "
            "dominant frequency and of the RMS amplitude, phase lag at the true dominant frequency (cross-spectrum), "
            f"and relative error of the spectral power in {bands} equal bands up to the Nyquist frequency.",
            "",
            shown.to_markdown(),
            "",
            *provenance_notes(table_command(runs, scale), runs),
        ]
        write_text(base.with_suffix(".md"), "\n".join(text) + "\n")
        written.append(base.with_suffix(".md"))
    return written


def _cell(row: pd.Series, key: str, factor: float) -> str:
    finite, seeds = int(row["finite"]), int(row["seeds"])
    if not finite:
        return f"diverged at step {int(row['diverged_at'])}"
    return f"{row[key] * factor:.1f}" + (f" ({finite} of {seeds} seeds)" if finite < seeds else "")


def _horizon(run_dir: str) -> int:
    with open_rollouts(run_dir) as f:
        return int(f["prediction"].shape[1])
