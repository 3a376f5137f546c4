"""results/paper.md: our table beside the paper's, and which orderings agree."""

from __future__ import annotations

import pandas as pd
import pytest
import yaml

from src.common.errors import DataError
from src.reports.paper import write_paper_comparison
from src.reports.tables import REFERENCE

PAPER = {"table2": {"unit": 1.0e-4, "horizons": [100, 200], "differences": "budget",
                    "rows": {"Piers": [0.5, 10.0, 20.0], "Baseline I": [1.0, 20.0, 10.0]}}}


def runs(errors: dict[str, tuple[float, float | None, float | None]], unit: float = 1e-4) -> pd.DataFrame:
    """Two seeds per model of a default-scale Table 2, errors in metres."""
    rows = []
    for label, (one, h100, h200) in errors.items():
        for seed in range(2):
            rows.append({"label": label, "seed": seed, "scene": "elastic_beam", "scale": "default", "paper": True,
                         "quantity": "displacement", "table": "table2", "unit": unit, "one_step_rmse": one,
                         100: h100, 200: h200, "diverged_at": None if h200 is not None else 150,
                         "train_seconds": 1.0, "rollout_seconds_per_step": 1e-3, "solver_seconds_per_step": 1e-3,
                         "commit": "abc", "machine": "here", "date": "2026-12-20"})
    return pd.DataFrame(rows)


@pytest.fixture
def paper_file(tmp_path):
    path = tmp_path / "paper_tables.yaml"
    path.write_text(yaml.safe_dump(PAPER, sort_keys=False))
    return path


def test_cells_set_the_papers_value_beside_ours_and_count_agreeing_orderings(tmp_path, paper_file):
    # Ours: Piers worse than Baseline I at 1 and 100 steps, diverged by 200; the paper:
    # Piers better at 1 and 100 steps, worse at 200. They agree only at 200 steps.
    df = runs({"Piers": (2e-4, 3e-3, None), "Baseline I": (1e-4, 2e-3, 4e-3), REFERENCE: (3e-4, 4e-3, 8e-3)})
    text = write_paper_comparison(df, tmp_path, paper_file).read_text()
    assert "| Piers                  | 0.5 / 2  | 10 / 30    | 20 / diverged |" in text
    assert "| Baseline I             | 1 / 1    | 20 / 20    | 10 / 40       |" in text
    assert "Piers is the more accurate at 2 of 3 horizons in the paper, at 0 here" in text
    assert "the two agree at 1 of 3" in text
    assert "- Piers beats zero acceleration here at 2 of 3 horizons." in text
    assert "- Baseline I beats zero acceleration here at 3 of 3 horizons." in text
    assert "Why they differ, as far as known: budget" in text


def test_a_baseline_that_diverged_counts_as_less_accurate_than_piers(tmp_path, paper_file):
    # Ours: Piers worse than Baseline I at 1 and 100 steps; Baseline I diverged by 200, so
    # Piers is the more accurate there. The paper: Piers better at 1 and 100, worse at 200.
    df = runs({"Piers": (2e-4, 3e-3, 5e-3), "Baseline I": (1e-4, 2e-3, None), REFERENCE: (3e-4, 4e-3, 8e-3)})
    text = write_paper_comparison(df, tmp_path, paper_file).read_text()
    assert "Piers is the more accurate at 2 of 3 horizons in the paper, at 1 here" in text
    assert "the two agree at 0 of 3" in text
    assert "- Baseline I beats zero acceleration here at 2 of 3 horizons." in text


def test_a_model_not_run_is_said_so_and_not_counted(tmp_path, paper_file):
    df = runs({"Piers": (2e-4, 3e-3, 5e-3), REFERENCE: (3e-4, 4e-3, 8e-3)})
    text = write_paper_comparison(df, tmp_path, paper_file).read_text()
    assert "| Baseline I             | 1 / not run" in text
    assert "Piers vs Baseline I" not in text


def test_a_unit_that_differs_from_the_papers_is_refused(tmp_path, paper_file):
    df = runs({"Piers": (2e-4, 3e-3, 5e-3)}, unit=1e-3)
    with pytest.raises(DataError, match="table2 is in units of 0.0001 m, our table in 0.001 m"):
        write_paper_comparison(df, tmp_path, paper_file)


def test_no_default_scale_table_writes_nothing(tmp_path, paper_file):
    df = runs({"Piers": (2e-4, 3e-3, 5e-3)}).assign(scale="tiny")
    assert write_paper_comparison(df, tmp_path, paper_file) is None
    assert not (tmp_path / "paper.md").exists()


def test_a_report_over_one_tables_runs_keeps_the_others_sections(tmp_path, paper_file):
    """``make run`` reports Table 2's runs alone: the sections of tables whose runs are not
    here stay as they were; the table whose runs are here is rewritten."""
    tables = {**PAPER, "table3": {**PAPER["table2"], "differences": "plasticity"}}
    paper_file.write_text(yaml.safe_dump(tables, sort_keys=False))
    errors = {"Piers": (2e-4, 3e-3, 5e-3), REFERENCE: (3e-4, 4e-3, 8e-3)}
    elastoplastic = runs(errors).assign(scene="elastoplastic_beam", table="table3")
    write_paper_comparison(pd.concat([runs(errors), elastoplastic]), tmp_path, paper_file)
    both = (tmp_path / "paper.md").read_text()
    text = write_paper_comparison(runs({**errors, "Piers": (1e-4, 3e-3, 5e-3)}), tmp_path, paper_file).read_text()
    kept = both[both.index("## Table 3: elastoplastic_beam"):]
    assert text.endswith(kept) and "plasticity" in kept and "| Piers                  | 0.5 / 2 " in kept
    assert "| Piers                  | 0.5 / 1 " in text.split("## Table 3")[0]  # Table 2 rewritten
    assert text.index("## Table 2: elastic_beam") < text.index("## Table 3")  # in the scenes' order
