"""Each study (``python -m src.run sweeps=<study>``, runs under results/runs/sweeps/) as
one table and one plot: every setting's one-step and rollout RMSE at the report
horizons (mean over seeds) and what it cost, beside the zero-acceleration reference on
the same test windows. Written to results/studies/<study>/<scene>_<scale>.{md,csv,png}.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from src.common.atomic import write_text
from src.reports.index import provenance_notes
from src.reports.plotting import plt, save_png
from src.reports.tables import (
    DISPLACEMENT,
    ORACLE,
    REFERENCE,
    ROWS,
    error_cells,
    flat_columns,
    horizon_columns,
    run_time,
    spread,
    summary_table,
)

SHOWN_HORIZONS = 3  # horizons drawn against the swept value: the first, middle and last


def swept_key(row: pd.Series) -> str | None:
    """The study's x-axis key, if it has one (pandas turns a missing one into NaN)."""
    x = row["sweep_x"]
    return str(x) if isinstance(x, str) and x else None


def setting_name(label: str, values: dict[str, str], x: str | None) -> str:
    """A setting's name in its study: the swept value on the x axis, or the model and the
    other values set."""
    if label in (REFERENCE, ORACLE):
        return label
    if x:
        return str(values.get(x) or "default")
    return ", ".join([label, *(f"{k}={v}" for k, v in sorted(values.items()) if v)])


def setting(row: pd.Series) -> str:
    """A run's setting name, from its saved command-line values."""
    return setting_name(row["label"], row["overrides"], swept_key(row))


def summarise_study(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per setting (``summary_table``: mean and spread over seeds, no mean at a
    horizon some seed diverged before), by the swept value where it is a number, else
    in the tables' model order; the reference row last."""
    x = swept_key(runs.iloc[0])
    table = summary_table(runs, None if x else ROWS)
    keys = table.index.names[1:]
    rows = [row if isinstance(row, tuple) else (row,) for row in table.index]
    names = [setting_name(row[0], dict(zip(keys, row[1:])), x) for row in rows]
    table.index = pd.Index(names, name=runs["sweep_label"].iloc[0] or "setting")
    numeric = pd.to_numeric(pd.Series(names), errors="coerce")
    if x and numeric[[n not in (REFERENCE, ORACLE) for n in names]].notna().all():
        table = table.iloc[numeric.fillna(float("inf")).argsort(kind="stable")]
    return table


def plot_study(table: pd.DataFrame, horizons: list[int], x: str | None, title: str, path: Path) -> Path:
    """Rollout RMSE (mean over seeds) against the horizon for every setting; with a
    numeric swept value, also RMSE against that value at a few horizons."""
    settings = table.drop(index=REFERENCE, errors="ignore")
    numeric = pd.to_numeric(pd.Series(settings.index), errors="coerce")
    against_x = bool(x) and numeric.notna().all() and len(settings) > 1
    fig, axes = plt.subplots(1, 2 if against_x else 1, figsize=(11 if against_x else 6, 4), squeeze=False)
    ax = axes[0, 0]
    for name, row in table.iterrows():
        style = {"color": "k", "linestyle": "--"} if name == REFERENCE else {"marker": "o"}
        diverged = row[("diverged_at", "min")]
        label = str(name) + (f" (first divergence: step {int(diverged)})" if pd.notna(diverged) else "")
        ax.plot(horizons, [row[(h, "mean")] for h in horizons], label=label, **style)
    ax.set(xlabel="rollout horizon N (steps)", ylabel="rollout RMSE, Eq. 13 (m)", yscale="log", title=title)
    ax.legend(title=table.index.name)
    if against_x:
        ax = axes[0, 1]
        picks = sorted({horizons[0], horizons[len(horizons) // 2], horizons[-1]})[:SHOWN_HORIZONS]
        for h in picks:
            ax.plot(numeric, settings[(h, "mean")].to_numpy(), marker="o", label=f"N = {h}")
        ax.set(xlabel=table.index.name, ylabel="rollout RMSE (m)", yscale="log", title="error against the swept value")
        ax.legend()
    return save_png(fig, path)


def format_study(table: pd.DataFrame, horizons: list[int]) -> pd.DataFrame:
    """Display strings: "mean +- spread" over seeds, or where and in how many seeds the
    rollouts diverged, and the run-time columns."""
    def cell(label: str, row: pd.Series, col) -> str:
        return f"{row[(col, 'mean')]:.3e}" + spread(label, row, col, ".1e")

    shown = error_cells(table, horizons, cell)
    shown["train (s)"] = run_time(table, "train_seconds", lambda v: f"{v:.0f}")
    shown["rollout (ms/step)"] = run_time(table, "rollout_seconds_per_step", lambda v: f"{v * 1e3:.3f}")
    shown["seeds"] = table[("seeds", "n")].map(str).where(table.index != REFERENCE, "-")
    return shown


def with_oracle(runs: pd.DataFrame, df: pd.DataFrame) -> pd.DataFrame:
    """A study's runs with the linear oracle beside them: the study's own, or else the
    table's of the same scene, scale and split (it learns nothing a study varies)."""
    if (runs["label"] == ORACLE).any():
        return runs
    first = runs.iloc[0]
    same = (df["label"] == ORACLE) & df["paper"] & (df["quantity"] == DISPLACEMENT)
    same &= (df["scene"] == first["scene"]) & (df["scale"] == first["scale"]) & (df["split"] == first["split"])
    oracle = df[same].assign(study=first["study"], sweep_x=first["sweep_x"], sweep_label=first["sweep_label"])
    return pd.concat([runs, oracle])


def write_studies(df: pd.DataFrame, incomplete: list[str], out: Path) -> list[Path]:
    written = []
    studies = df[df["study"].notna() & (df["quantity"] == DISPLACEMENT)]
    for (study, scene, scale), runs in studies.groupby(["study", "scene", "scale"]):
        runs = with_oracle(runs, df)
        base = out / "studies" / str(study) / f"{scene}_{scale}"
        horizons = horizon_columns(runs)
        table = summarise_study(runs)
        write_text(base.with_suffix(".csv"), flat_columns(table).to_csv())
        models = runs[runs["label"] != REFERENCE]
        split = models["split"].iloc[0]
        shown = format_study(table, horizons)
        title = f"{study}: {scene}, {split} split"
        png = plot_study(table, horizons, swept_key(runs.iloc[0]), title, base.with_suffix(".png"))
        lines = [
            f"# Study `{study}`: {scene}, {scale} scale, rollouts on the `{split}` split",
            "",
            "RMSE of displacements (Eq. 13, m), mean ± spread (standard deviation) over seeds; where some seed's "
            "rollout left the divergence bound before a horizon, the earliest such step and how many of the seeds "
            f"did. {REFERENCE}: a(n) = 0 on the same windows.",
            "",
            shown.to_markdown(disable_numparse=True),
            "",
            f"![{study}]({png.name})",
            "",
            *provenance_notes(
                f"`python -m src.run sweeps={study} data={scene} scale={scale}` then `python -m src.report`",
                models,
                [p for p in incomplete if f"/{study}/{scene}/{scale}/" in p],
            ),
        ]
        write_text(base.with_suffix(".md"), "\n".join(lines) + "\n")
        written += [base.with_suffix(".md"), png]
    return written


def write_summary(df: pd.DataFrame, incomplete: list[str], base: Path, command: str) -> list[Path]:
    """One table of any runs (a sweep's, a folder's): a row per model and setting
    (``summary_table``: a column per key the runs set on the command line, then the errors
    and times as mean ± spread over seeds), written to ``base``.{md,csv}."""
    runs = df[df["quantity"] == DISPLACEMENT]
    table = summary_table(runs, ROWS)
    write_text(base.with_suffix(".csv"), flat_columns(table).to_csv())
    rows = [row if isinstance(row, tuple) else (row,) for row in table.index]
    shown = format_study(table.set_axis([row[0] for row in rows], axis=0), horizon_columns(runs))
    for i, key in reversed(list(enumerate(table.index.names[1:], start=1))):
        shown.insert(0, key, [row[i] for row in rows])
    shown.index.name = "model"
    models = runs[runs["label"] != REFERENCE]
    lines = [
        f"# Runs of {base.parent}",
        "",
        "RMSE of displacements (Eq. 13, m) on each run's evaluation split, mean ± spread (standard deviation) "
        "over seeds, one row per model and setting (the values its runs were given on the command line); where "
        "some seed's rollout left the divergence bound before a horizon, the earliest such step and how many "
        f"seeds did. {REFERENCE}: a(n) = 0 on the same windows.",
        "",
        shown.to_markdown(disable_numparse=True),
        "",
        *provenance_notes(command, models, incomplete),
    ]
    write_text(base.with_suffix(".md"), "\n".join(lines) + "\n")
    return [base.with_suffix(".md"), base.with_suffix(".csv")]
