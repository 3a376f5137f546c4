"""Every table, study and figure from the runs under results/runs/, and results/README.md;
or one table of the runs of one sweep or folder.

    python -m src.report [--runs results/runs] [--out results] [--data-dir data]
    python -m src.report results/runs/multirun/<time>     # a sweep's runs: summary.{md,csv} there
    python -m src.report <folder of runs> [--out <folder>]

The paper's tables per scene and scale (src/reports/tables.py), ours beside the paper's
(src/reports/paper.py), with their vibration-
pattern errors (src/reports/vibration.py), each study's table and
plot (src/reports/studies.py), the figures of both from the saved rollouts and logs
(src/reports/figures.py), the benchmark summary and scaling plots from results/bench/*.csv
(src/reports/bench.py), and the index of it all (src/reports/index.py).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from src.common import provenance
from src.common.errors import DataError
from src.harness.cli import fraction, positive_int, user_errors
from src.harness.run_folder import sweep_runs
from src.reports.bench import write_bench_summary
from src.reports.figures import write_figures
from src.reports.index import write_index
from src.reports.paper import write_paper_comparison
from src.reports.studies import setting, swept_key, write_studies, write_summary
from src.reports.tables import DISPLACEMENT, collect, write_tables
from src.reports.vibration import write_vibration


@user_errors
def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m src.report", description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, nargs="?", help="one sweep's folder (results/runs/multirun/<time>, "
                        "its multirun.yaml beside) or any folder of runs: one table of them, summary.{md,csv}")
    parser.add_argument("--runs", type=Path, default=provenance.ROOT / "results" / "runs")
    parser.add_argument("--out", type=Path, default=None, help="where to write (default: results/, or the folder)")
    parser.add_argument("--data-dir", default=None, help="where the runs' data sets are (default: each run's own)")
    parser.add_argument("--vibration-active", type=fraction, default=0.1,
                        help="vibration errors count signals moving with at least this x the largest RMS")
    parser.add_argument("--psd-bands", type=positive_int, default=3, help="frequency bands of the spectral-power error")
    args = parser.parse_args(argv)
    if args.folder is not None:
        summarise_folder(args.folder, args.out or args.folder)
        return
    args.out = args.out or provenance.ROOT / "results"
    df, incomplete = collect(args.runs)
    if df.empty:
        raise DataError(f"no completed runs (metrics.json) under {args.runs}")
    for path in write_tables(df, incomplete, args.out):
        print(f"wrote {path}")
        print(path.read_text())
    paper = write_paper_comparison(df, args.out)
    if paper is not None:
        print(f"wrote {paper}")
    for path in write_vibration(df, args.out, args.vibration_active, args.psd_bands):
        print(f"wrote {path}")
    for path in write_studies(df, incomplete, args.out):
        print(f"wrote {path}")
    runs = df[(df["quantity"] == DISPLACEMENT) & (df["paper"] | df["study"].notna())]
    for (study, scene, scale), group in runs.groupby([runs["study"].fillna(""), "scene", "scale"]):
        folder = args.out / "studies" / study if study else args.out / scene
        suffix = f"_{scene}_{scale}" if study else ("" if scale == "default" else f"_{scale}")
        title = f"{study}, {scene}" if study else f"{scene} ({scale})"
        names = group.apply(setting, axis=1) if study else group["label"]
        if study and swept_key(group.iloc[0]):
            names = f"{group['sweep_label'].iloc[0]} " + names
        group = group.assign(name=names)
        for path in write_figures(group, title, folder, suffix, args.data_dir):
            print(f"wrote {path}")
    if any((args.out / "bench").glob("*.csv")):
        print(f"wrote {write_bench_summary(args.out / 'bench')}")
    print(f"wrote {write_index(args.out)}")
    replaced = df.dropna(subset="superseded_by")
    replaced = replaced.assign(folder=replaced["run_dir"].map(lambda p: str(Path(p).parent)))
    for folder, newer in replaced.drop_duplicates("folder")[["folder", "superseded_by"]].itertuples(index=False):
        print(f"left out of the paper's tables: {folder}, an older config than {newer}")
    others = df.loc[~df["paper"] & df["study"].isna() & df["superseded_by"].isna(), "run_dir"].unique()
    if len(others):
        print(f"left out of the paper's tables: {len(others)} runs given values of their own on the command line "
              "(one table of them: python -m src.report <their sweep's folder, results/runs/multirun/...>)")
    report_incomplete(incomplete)


def summarise_folder(folder: Path, out: Path) -> None:
    """One table of a sweep's runs (listed in its record) or of every run in ``folder``."""
    if not folder.is_dir():
        raise DataError(f"{folder}: no such folder")
    runs = sweep_runs(folder) if (folder / "multirun.yaml").exists() else folder
    df, incomplete = collect(runs)
    if df.empty:
        raise DataError(f"no completed runs (metrics.json) in {folder}")
    for path in write_summary(df, incomplete, out / "summary", f"`python -m src.report {folder}`"):
        print(f"wrote {path}")
    print((out / "summary.md").read_text())
    report_incomplete(incomplete)


def report_incomplete(incomplete: list[str]) -> None:
    for job in incomplete:
        state = "unreadable" if (Path(job) / "metrics.json").exists() else "no"
        print(f"incomplete ({state} metrics.json): {job}")


if __name__ == "__main__":
    main()
