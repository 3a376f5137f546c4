"""Every table, study and figure from the runs under results/runs/, and results/README.md.

    python -m src.report [--runs results/runs] [--out results] [--data-dir data]

The paper's tables per scene and scale (src/reports/tables.py) with their vibration-
pattern errors (src/reports/vibration.py), each study's table and
plot (src/reports/studies.py), the figures of both from the saved rollouts and logs
(src/reports/figures.py), the benchmark summary and scaling plots from results/bench/*.csv
(src/reports/bench.py), and the index of it all (src/reports/index.py).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from src import provenance
from src.cli import fraction, positive_int, user_errors
from src.errors import DataError
from src.reports.bench import write_bench_summary
from src.reports.figures import write_figures
from src.reports.index import write_index
from src.reports.studies import setting, swept_key, write_studies
from src.reports.tables import DISPLACEMENT, collect, write_tables
from src.reports.vibration import write_vibration


@user_errors
def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m src.report", description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=provenance.ROOT / "results" / "runs")
    parser.add_argument("--out", type=Path, default=provenance.ROOT / "results")
    parser.add_argument("--data-dir", default=None, help="where the runs' data sets are (default: each run's own)")
    parser.add_argument("--vibration-active", type=fraction, default=0.1,
                        help="vibration errors count signals moving with at least this x the largest RMS")
    parser.add_argument("--psd-bands", type=positive_int, default=3, help="frequency bands of the spectral-power error")
    args = parser.parse_args(argv)
    df, incomplete = collect(args.runs)
    if df.empty:
        raise DataError(f"no completed runs (metrics.json) under {args.runs}")
    for path in write_tables(df, incomplete, args.out):
        print(f"wrote {path}")
        print(path.read_text())
    for path in write_vibration(df, args.out, args.vibration_active, args.psd_bands):
        print(f"wrote {path}")
    for path in write_studies(df, incomplete, args.out):
        print(f"wrote {path}")
    runs = df[df["quantity"] == DISPLACEMENT]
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
    for job in incomplete:
        state = "unreadable" if (Path(job) / "metrics.json").exists() else "no"
        print(f"incomplete ({state} metrics.json): {job}")


if __name__ == "__main__":
    main()
