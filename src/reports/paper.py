"""results/paper.md: our default-scale tables beside the paper's (conf/paper_tables.yaml),
each cell "paper / ours", and which of the paper's orderings ours reproduce: at each
horizon, whether Piers has a lower error than each baseline, in the paper and here."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from omegaconf import OmegaConf

from src.common import provenance
from src.common.atomic import write_text
from src.common.errors import DataError
from src.reports.index import provenance_notes
from src.reports.tables import DISPLACEMENT, ORACLE, REFERENCE, horizon_columns, summarise, unit_text

PAPER_TABLES = provenance.ROOT / "conf" / "paper_tables.yaml"
SCALE = "default"  # the scale whose tables are set beside the paper's
SECTION = "## "  # a table's section heading starts with it


def paper_tables(path: Path = PAPER_TABLES) -> dict:
    if not path.exists():
        raise DataError(f"{path}: the paper's tables are missing")
    return OmegaConf.to_container(OmegaConf.load(path), resolve=True)


def _ours(summary: pd.DataFrame, label: str, col) -> float:
    return summary.loc[label, (col, "mean")] if label in summary.index else float("nan")


def _error(summary: pd.DataFrame, label: str, col) -> float:
    """``_ours`` for an ordering: a model that ran and has no mean there (some seed's
    rollout diverged before) is the least accurate, not incomparable (NaN)."""
    value = _ours(summary, label, col)
    return float("inf") if pd.isna(value) else value


def _cell(paper: float | None, ours: float, ran: bool) -> str:
    mine = "not run" if not ran else "diverged" if pd.isna(ours) else f"{ours:.3g}"
    return f"{paper:.3g} / {mine}" if paper is not None else f"- / {mine}"


def compare(table: dict, summary: pd.DataFrame, horizons: list[int]) -> tuple[pd.DataFrame, list[str]]:
    """The side-by-side cells and the orderings: per baseline, at how many of the shared
    horizons ours agree with the paper on whether Piers is the more accurate."""
    paper_cols = ["one_step_rmse", *table["horizons"]]
    shared = [c for c in paper_cols if c == "one_step_rmse" or c in horizons]
    names = {"one_step_rmse": "1-step", **{h: f"{h}-step" for h in horizons}}
    rows = {}
    for label in [*table["rows"], *(extra for extra in (ORACLE, REFERENCE) if extra in summary.index)]:
        values = dict(zip(paper_cols, table["rows"].get(label, [None] * len(paper_cols))))
        rows[label] = {names[c]: _cell(values[c], _ours(summary, label, c), label in summary.index) for c in shared}
    cells = pd.DataFrame.from_dict(rows, orient="index")
    cells.index.name = "Model (paper / ours)"
    orderings = []
    paper_piers = dict(zip(paper_cols, table["rows"]["Piers"]))
    for label, values in table["rows"].items():
        if label == "Piers" or label not in summary.index:
            continue
        paper_row = dict(zip(paper_cols, values))
        agree = [c for c in shared if (paper_piers[c] < paper_row[c])
                 == (_error(summary, "Piers", c) < _error(summary, label, c))]
        paper_wins = sum(paper_piers[c] < paper_row[c] for c in shared)
        ours_wins = sum(_error(summary, "Piers", c) < _error(summary, label, c) for c in shared)
        orderings.append(f"- Piers vs {label}: Piers is the more accurate at {paper_wins} of {len(shared)} horizons "
                         f"in the paper, at {ours_wins} here (a diverged rollout counts as less accurate); "
                         f"the two agree at {len(agree)} of {len(shared)}.")
    for label in table["rows"]:
        if label in summary.index:
            beaten = sum(_error(summary, label, c) < _error(summary, REFERENCE, c) for c in shared)
            orderings.append(f"- {label} beats zero acceleration here at {beaten} of {len(shared)} horizons.")
    return cells, orderings


def write_paper_comparison(df: pd.DataFrame, out: Path, path: Path = PAPER_TABLES) -> Path | None:
    """results/paper.md from the default-scale runs of the paper's tables; None when there
    are none. A table none of whose runs are here keeps its section from the file as it was
    (as the report leaves that table's own files), so that a report over one table's runs
    (``make run``) does not drop the others' comparisons."""
    tables = paper_tables(path)
    runs = df[df["paper"] & (df["scale"] == SCALE) & (df["quantity"] == DISPLACEMENT)]
    sections = {}
    for (scene, name), group in runs.groupby(["scene", "table"]):
        if name not in tables:
            continue
        table = tables[name]
        unit = float(group["unit"].iloc[0])
        if unit != float(table["unit"]):
            raise DataError(f"{path}: {name} is in units of {table['unit']} m, our table in {unit} m")
        cells, orderings = compare(table, summarise(group), horizon_columns(group))
        models = group[group["label"] != REFERENCE]
        sections[scene] = "\n".join([
            f"{SECTION}{name.replace('table', 'Table ')}: {scene} (RMSE x {unit_text(unit)} m)", "",
            cells.to_markdown(), "", *orderings, "", f"Why they differ, as far as known: {table['differences']}", "",
            *provenance_notes("`python -m src.report`", models)])
    if not sections:
        return None
    target = out / "paper.md"
    sections = _earlier_sections(target) | sections
    intro = ["# Our tables beside the paper's", "",
             "Each cell is the paper's RMSE / ours (mean over seeds, default scale), in the table's unit. The paper "
             "trained for 230,000 to 800,000 iterations on a GPU; our default scale trains for 600 to 1000 iterations "
             "on two CPU cores, on fewer trajectories, so the magnitudes are not expected to match: the orderings are "
             "what can be compared. The paper has no zero-acceleration or linear-oracle rows.", ""]
    write_text(target, "\n".join(intro + [f"{sections[scene]}\n" for scene in sorted(sections)]))
    return target


def _earlier_sections(target: Path) -> dict[str, str]:
    """The sections of an existing paper.md by scene, from their headings
    (``## Table N: <scene> (RMSE ...)``)."""
    if not target.exists():
        return {}
    parts = target.read_text().split(f"\n{SECTION}")[1:]
    return {part.split(": ", 1)[1].split(" (", 1)[0]: f"{SECTION}{part.rstrip()}" for part in parts}
