"""Tables in the paper's shape from the runs' ``metrics.json``.

One table per scene and scale: rows Piers and Baselines I-III, columns the one-step
and rollout RMSE at each horizon (mean over seeds, +- their spread when there are
several), the relative decrease from Piers to each baseline in brackets, then what
each cost: training time, rollout time per step and the reference solver's time per
step. Written as Markdown, CSV and LaTeX to results/<scene>/<table>[_<scale>].*.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from src.common.atomic import write_text
from src.common.errors import ConfigError, DataError
from src.harness.run_folder import STUDIES, read_metrics
from src.reports.index import provenance_notes

ORACLE = "Linear oracle"  # conf/model/linear_oracle.yaml: the floor a learned model must clear
ROWS = ["Piers", "Baseline I", "Baseline II", "Baseline III", ORACLE]
DISPLACEMENT = "displacement"
REFERENCE = "Zero acceleration"  # d(n+1) = 2 d(n) - d(n-1): what a model must beat


def table_runs(results_dir: str | Path, scene: str, scale: str) -> list[dict[str, Any]]:
    """The metrics of every finished run of a scene's table (one with a best checkpoint and
    no command-line values of its own), in the table's row order, each with its folder
    (``dir``) and row label (``row``)."""
    folder = Path(results_dir) / "runs" / str(scene) / str(scale)
    runs = [read_metrics(p) | {"dir": p.parent} for p in sorted(folder.glob("*/seed*/metrics.json"))]
    replaced = superseded(runs)
    runs = [r for r in runs if r.get("best_checkpoint") and not r.get("overrides") and r["dir"].parent not in replaced]
    if not runs:
        raise ConfigError(f"no finished runs under {folder}: run `python -m src.run experiment=...` first")
    runs.sort(key=lambda r: (ROWS.index(r["label"]) if r["label"] in ROWS else len(ROWS), r["seed"]))
    for r in runs:
        r["row"] = r["label"] if r["seed"] == 0 else f"{r['label']} (seed {r['seed']})"
    return runs


def superseded(runs: list[dict[str, Any]]) -> dict[Path, Path]:
    """The config folders of a paper table's runs (``metrics.json`` with their ``dir``) that
    another folder of the same model replaces, each with the one that does: the folder
    whose latest run is the newest. A table rerun after a default changed writes the new
    config's folder (another hash) beside the old one, whose runs must not be averaged
    with the new ones."""
    tables = [r for r in runs if not r.get("overrides") and not (r.get("sweep") or {}).get("study")]
    folders = {Path(r["dir"]).parent: (r["scene"], r["scale"], r["label"]) for r in tables}
    newest: dict[tuple[str, str, str], tuple[str, Path]] = {}
    for r in tables:
        key = folders[Path(r["dir"]).parent]
        if key not in newest or r["date"] > newest[key][0]:
            newest[key] = (r["date"], Path(r["dir"]).parent)
    return {folder: newest[key][1] for folder, key in folders.items() if newest[key][1] != folder}


def run_folders(runs: Path) -> list[Path]:
    """Every run folder under ``runs``, finished or not."""
    jobs = {p.parent for p in runs.rglob("metrics.json")} | {p.parent.parent for p in runs.rglob(".hydra/config.yaml")}
    return sorted(jobs)


def collect(runs: Path | list[Path]) -> tuple[pd.DataFrame, list[str]]:
    """One row per completed run (and per extra target and reference) of the folder
    ``runs`` or of the run folders listed; the folders of runs that did not finish. A
    paper table's run whose config another replaces (``superseded``) is no paper run:
    its rows name the folder that replaces it (``superseded_by``)."""
    finished, incomplete = [], []
    for job in run_folders(runs) if isinstance(runs, Path) else runs:
        path = job / "metrics.json"
        if (job / "skipped.txt").exists() and not path.exists():  # an undefined model/ablation pair in a grid
            continue
        try:
            finished.append(read_metrics(path) | {"dir": job})
        except DataError:
            incomplete.append(str(job))
    replaced = superseded(finished)
    records = []
    for m in finished:
        job = m["dir"]
        row = {
            k: m[k]
            for k in (
                "scene",
                "scale",
                "label",
                "seed",
                "one_step_rmse",
                "diverged_at",
                "train_seconds",
                "rollout_seconds_per_step",
                "solver_seconds_per_step",
                "commit",
                "machine",
                "date",
            )
        }
        report = m["config"]["data"]["report"]
        row.update(table=report["table"], title=report["title"], unit=float(report["unit"]), quantity=DISPLACEMENT)
        # Study runs (python -m src.run sweeps=<study>) live under runs/sweeps/ and are
        # aggregated by src/reports/studies.py, not mixed into the paper's tables.
        sweep = m.get("sweep") or {}
        study = sweep.get("name") if sweep.get("study") else None
        overrides = {k: str(v) for k, v in (m.get("overrides") or {}).items()}
        row.update(study=study, overrides=overrides, sweep_x=sweep.get("x"), run_dir=str(job))
        newer = replaced.get(job.parent)
        # A run of the paper's table: no values of its own, and its config the model's newest.
        row.update(paper=study is None and not overrides and newer is None, superseded_by=newer and str(newer))
        row.update(sweep_label=sweep.get("label"), split=m.get("split", "test"))
        row.update({int(h): v for h, v in m["rollout_rmse"].items()})
        records.append(row)
        for name, errors in m.get("targets", {}).items():  # extra node targets, e.g. the plate's stress
            spec = report["targets"][name]
            extra = {**row, "quantity": name, "unit": float(spec["unit"]), "si": spec["si"]}
            extra["one_step_rmse"] = errors["one_step_rmse"]
            extra.update({int(h): v for h, v in errors["rollout_rmse"].items()})
            records.append(extra)
        if "reference" in m:  # the zero-acceleration integrator on the same test windows
            ref = {**row, "label": REFERENCE, "one_step_rmse": m["reference"]["one_step_rmse"], "diverged_at": None}
            ref.update({int(h): v for h, v in m["reference"]["rollout_rmse"].items()})
            ref.update(train_seconds=0.0, rollout_seconds_per_step=float("nan"), solver_seconds_per_step=float("nan"))
            records.append(ref)
    return pd.DataFrame(records), incomplete


def horizon_columns(df: pd.DataFrame) -> list[int]:
    return sorted(c for c in df.columns if isinstance(c, int) and df[c].notna().any())


def seed_summary(df: pd.DataFrame, by: list[str], unit: float = 1.0) -> pd.DataFrame:
    """One row per value of the columns ``by`` (a model, and a sweep's setting), in the
    order first met: each error's mean and spread over the seeds (in ``unit``) and how
    many seeds reached it (no mean where some seed diverged before), the earliest
    divergence, the mean run times and the number of seeds; columns ``(quantity, statistic)``."""
    key = by if len(by) > 1 else by[0]
    grouped = df.groupby(key)  # sorted: the sums' order, and so every digit, of the tables before
    first_met = list(dict.fromkeys(zip(*(df[c] for c in by)) if len(by) > 1 else df[key]))
    index = pd.MultiIndex.from_tuples(first_met, names=by) if len(by) > 1 else pd.Index(first_met, name=key)
    out = pd.DataFrame(index=index)
    for col in ["one_step_rmse", *horizon_columns(df)]:
        out[(col, "mean")] = grouped[col].mean() / unit
        out[(col, "std")] = grouped[col].std(ddof=0) / unit
        out[(col, "reached")] = reached = grouped[col].count()
        # A horizon some seed did not reach before diverging has no mean.
        out[(col, "mean")] = out[(col, "mean")].where(reached == grouped.size())
    out[("diverged_at", "min")] = grouped["diverged_at"].min()
    for col in ("train_seconds", "rollout_seconds_per_step", "solver_seconds_per_step"):
        out[(col, "mean")] = grouped[col].mean()
    out[("seeds", "n")] = grouped.size()
    out.columns = pd.MultiIndex.from_tuples(out.columns)
    return out


def summary_table(df: pd.DataFrame, order: list[str] | None = None, unit: float = 1.0) -> pd.DataFrame:
    """Every table's rows from its runs (one quantity): one per model (``label``) and
    setting, a setting being the values of the keys some run set on the command line (the
    runs' saved overrides: a sweep's swept keys) and, where the runs span several, the
    scene and scale; ``seed_summary`` statistics over the seeds. The reference integrator
    gets one row where it is the same for every setting, else one per setting."""
    keys = sorted({k for o in df["overrides"] for k in o}) if "overrides" in df else []
    keys = [c for c in ("scene", "scale") if c in df and df[c].nunique() > 1] + keys
    runs = df.assign(**{k: df["overrides"].map(lambda o, k=k: o.get(k, "")) for k in keys if k not in df})
    models = runs[runs["label"] != REFERENCE]
    # The reference does not depend on the model or the seed: one copy per setting.
    reference = runs[runs["label"] == REFERENCE].drop_duplicates(keys or "label")
    if reference["one_step_rmse"].nunique() <= 1:
        reference = reference.iloc[:1].assign(**{k: "" for k in keys})
    runs = pd.concat([models, reference])
    if order is not None:  # the labels' order, each label's settings as first met
        rank = {label: i for i, label in enumerate([*order, REFERENCE])}
        runs = runs.sort_values("label", key=lambda s: s.map(lambda v: rank.get(v, len(rank))), kind="stable")
    return seed_summary(runs, ["label", *keys], unit=unit)


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    """A paper's table: mean and spread over seeds per model, in the table's units and row
    order (``summary_table`` of runs with no command-line values of their own)."""
    return summary_table(df, ROWS, df["unit"].iloc[0])


def diverged_cell(row: pd.Series, col: Any) -> str:
    """A ``seed_summary`` cell without a mean: the earliest divergence and, where some
    seeds did reach ``col``, how many of them did not."""
    step, seeds, reached = row[("diverged_at", "min")], int(row[("seeds", "n")]), int(row[(col, "reached")])
    # Which share of the seeds diverged says whether a model or one seed's rounding fails.
    share = f" ({seeds - reached} of {seeds} seeds)" if reached else ""
    return f"diverged at step {int(step)}{share}" if pd.notna(step) else "-"


def flat_columns(summary: pd.DataFrame) -> pd.DataFrame:
    """``seed_summary``'s two-level columns as ``<quantity>_<statistic>``, for CSV."""
    flat = summary.copy()
    flat.columns = [f"{a}_{b}" for a, b in flat.columns]
    return flat


def error_cells(summary: pd.DataFrame, horizons: list[int], text: Callable[[str, pd.Series, Any], str]) -> pd.DataFrame:
    """The "1-step" and "<h>-step" columns of a ``seed_summary``: ``text(label, row, col)``
    where the column has a mean, else ``diverged_cell``."""
    table = pd.DataFrame(index=summary.index)
    for col, name in [("one_step_rmse", "1-step"), *((h, f"{h}-step") for h in horizons)]:
        table[name] = [
            diverged_cell(row, col) if pd.isna(row[(col, "mean")]) else text(label, row, col)
            for label, row in summary.iterrows()
        ]
    return table


def spread(label: str, row: pd.Series, col: Any, fmt: str) -> str:
    """" +- std" over the seeds, where there are several; the reference integrator does
    not depend on the seed, so it has none to show."""
    return f" ± {row[(col, 'std')]:{fmt}}" if row[("seeds", "n")] > 1 and label != REFERENCE else ""


def run_time(summary: pd.DataFrame, col: str, fmt: Callable[[float], str]) -> pd.Series:
    """A ``seed_summary`` run-time column as text, "-" for the reference and where unknown."""
    return summary[(col, "mean")].map(lambda v: "-" if pd.isna(v) else fmt(v)).where(summary.index != REFERENCE, "-")


def format_table(summary: pd.DataFrame, horizons: list[int]) -> pd.DataFrame:
    """Display strings: "mean +- std (decrease %)" and the run-time columns."""
    piers = summary.loc["Piers"] if "Piers" in summary.index else None

    def cell(label: str, row: pd.Series, col: Any) -> str:
        mean = row[(col, "mean")]
        text = f"{mean:.2f}" + spread(label, row, col, ".2f")
        if piers is not None and label not in ("Piers", REFERENCE) and pd.notna(piers[(col, "mean")]):
            text += f" ({(mean - piers[(col, 'mean')]) / mean * 100:.2f}%)"
        return text

    table = error_cells(summary, horizons, cell)
    table["train (s)"] = run_time(summary, "train_seconds", lambda v: f"{v:.0f}")
    table["rollout (ms/step)"] = run_time(summary, "rollout_seconds_per_step", lambda v: f"{v * 1e3:.3f}")
    table["solver (ms/step)"] = run_time(summary, "solver_seconds_per_step", lambda v: f"{v * 1e3:.3f}")
    table["seeds"] = summary[("seeds", "n")].astype(int).astype(str).where(summary.index != REFERENCE, "-")
    table.index.name = "Model"
    return table


def write_tables(df: pd.DataFrame, incomplete: list[str], out: Path) -> list[Path]:
    """The paper's tables from every run outside a study that was given no values of its
    own on the command line, one per scene and scale."""
    written = []
    for (scene, scale), runs in df[df["paper"]].groupby(["scene", "scale"]):
        main = runs[runs["quantity"] == DISPLACEMENT]
        models = main[main["label"] != REFERENCE]
        first = main.iloc[0]
        stem = first["table"] if scale == "default" else f"{first['table']}_{scale}"
        base = out / str(scene) / stem
        note = [
            f"# {first['table'].replace('table', 'Table ')}: {first['title']} ({scale} scale)",
            "",
            f"RMSE of displacements (Eq. 13, x {unit_text(first['unit'])} m); numbers in brackets are the relative "
            "decrease of RMSE from Piers to the baseline. Run times: training wall time, rollout time per simulated "
            "step and trajectory (batched over the test set), and the reference solver's time per step for the "
            f"same test trajectories. {REFERENCE}: the integrator with a(n) = 0 on the same test windows, which "
            "a model must beat to have learned anything of the dynamics.",
            "",
            _write_quantity(main, base, with_times=True).to_markdown(),
        ]
        for quantity, extra in runs[runs["quantity"] != DISPLACEMENT].groupby("quantity"):
            note += [
                "",
                f"RMSE of the predicted {quantity} (x {unit_text(extra.iloc[0]['unit'])} {extra.iloc[0]['si']}), "
                "same runs and horizons:",
                "",
                _write_quantity(extra, base.with_name(f"{stem}_{quantity}"), with_times=False).to_markdown(),
            ]
        command = table_command(models, scale)
        left_out = [p for p in incomplete if f"/{scene}/{scale}/" in p and f"/{STUDIES}/" not in p]
        note += ["", *provenance_notes(command, models, left_out)]
        write_text(base.with_suffix(".md"), "\n".join(note) + "\n")
        written.append(base.with_suffix(".md"))
    return written


def table_command(runs: pd.DataFrame, scale: str) -> str:
    """The command that makes a table's runs (with the seeds sweep when they have several seeds)."""
    seeds = "sweeps=seeds " if runs["seed"].nunique() > 1 else ""
    return f"`python -m src.run {seeds}experiment={runs['table'].iloc[0]} scale={scale}` then `python -m src.report`"


def _write_quantity(runs: pd.DataFrame, base: Path, with_times: bool) -> pd.DataFrame:
    """Summarise one quantity's runs, write its CSV and LaTeX, return the display table."""
    summary = summarise(runs)
    table = format_table(summary, horizon_columns(runs))
    if not with_times:
        table = table.drop(columns=["train (s)", "rollout (ms/step)", "solver (ms/step)"])
    write_text(base.with_suffix(".csv"), flat_columns(summary).to_csv(index_label="model"))
    write_text(base.with_suffix(".tex"), table.to_latex(escape=True))
    return table


def unit_text(value: float) -> str:
    return f"{value:.0e}".replace("e-0", "e-").replace("e+0", "e")
