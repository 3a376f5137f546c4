"""The error-against-run-time table and plot of one scene (``python -m src.cost``)."""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.ticker import NullFormatter
from omegaconf import DictConfig

from src.common import provenance
from src.common.atomic import write_text
from src.reports.index import provenance_notes
from src.reports.plotting import plt, save_png


def rmse_cell(row: dict[str, Any], horizon: int, unit: float) -> str:
    value = row["rollout_rmse"].get(str(horizon))
    if value is not None:
        return f"{value / unit:.3g}"
    if row.get("note"):
        return "failed (see below)"
    return f"diverged at step {row['diverged_at']}"


def cost_table(rows: list[dict[str, Any]], horizons: list[int], unit: float) -> pd.DataFrame:
    def seconds(v: float | None) -> str:
        return "-" if v is None else f"{v:.3g}"

    table = pd.DataFrame(
        {
            "Method": r["method"],
            "Nodes": r["nodes"] or "-",
            "Substep (s)": seconds(r["substep_s"]),
            "Training (s)": seconds(r.get("train_seconds")),
            "s per trajectory-step": seconds(r.get("seconds_per_step")),
            **{f"RMSE @{h}": rmse_cell(r, h, unit) for h in horizons},
        }
        for r in rows
    )
    return table.set_index("Method")


def cost_csv(rows: list[dict[str, Any]], horizons: list[int]) -> pd.DataFrame:
    keys = ("method", "nodes", "substep_s", "train_seconds", "seconds_per_step", "diverged_at", "note")
    return pd.DataFrame(
        {k: r.get(k) for k in keys} | {f"rmse_{h}": r["rollout_rmse"].get(str(h)) for h in horizons} for r in rows
    )


def front_lines(rows: list[dict[str, Any]], horizons: list[int]) -> list[str]:
    """Where each learned model (mean over its seeds) stands against the solver variants at
    each horizon: the variants both no slower per step and no less accurate ("dominated by"),
    or on the front where there is none; a model with a diverged seed is dominated by every
    variant that stays finite, and where none is as fast it is "diverged": never on the front."""
    solvers = [r for r in rows if r.get("train_seconds") is None and r.get("seconds_per_step")]
    lines = []
    for model in dict.fromkeys(r["model"] for r in rows if "model" in r):
        seeds = [r for r in rows if r.get("model") == model]
        cost = float(np.mean([r["seconds_per_step"] for r in seeds]))
        verdicts = []
        for h in horizons:
            errors = [r["rollout_rmse"].get(str(h)) for r in seeds]
            error = None if None in errors else float(np.mean(errors))
            better = [s["method"].removeprefix("Solver: ") for s in solvers
                      if s["rollout_rmse"].get(str(h)) is not None and s["seconds_per_step"] <= cost
                      and (error is None or s["rollout_rmse"][str(h)] <= error)]
            unbeaten = "on the front" if error is not None else "diverged"
            verdicts.append(f"{h}: " + (f"dominated by {', '.join(better)}" if better else unbeaten))
        lines.append(f"- {model} ({cost:.3g} s per trajectory-step): " + "; ".join(verdicts))
    return lines


def cost_figure(rows: list[dict[str, Any]], horizons: list[int], panels: int, unit: float, si: str, path: Path) -> Path:
    """Rollout RMSE against seconds per trajectory and step, one panel per horizon;
    solver variants as circles, learned models as squares, a model's seeds in one colour
    (mean training time in the legend)."""
    chosen = sorted({horizons[round(i)] for i in np.linspace(0, len(horizons) - 1, min(panels, len(horizons)))})
    fig, axes = plt.subplots(1, len(chosen), figsize=(4.2 * len(chosen), 3.8), squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    names = list(dict.fromkeys(r.get("model", r["method"]) for r in rows))
    seeds = Counter(r["model"] for r in rows if "model" in r)
    trained = {m: np.mean([r["train_seconds"] for r in rows if r.get("model") == m]) for m in seeds}
    for ax, horizon in zip(axes[0], chosen):
        for r in rows:
            value = r["rollout_rmse"].get(str(horizon))
            name = r.get("model", r["method"])
            colour = colours[names.index(name) % len(colours)]
            if value is None or not r.get("seconds_per_step"):
                continue  # diverged or refused: in the table, not on a log axis
            if value == 0.0:  # the reference itself: its cost as a line
                ax.axvline(r["seconds_per_step"], color=colour, ls="--", lw=1, label=f"{r['method']} (reference)")
                continue
            learned = name in seeds
            label = name
            if learned:
                label += f" (trained {trained[name]:.0f} s" + (f", {seeds[name]} seeds)" if seeds[name] > 1 else ")")
            ax.scatter(r["seconds_per_step"], value / unit, marker="s" if learned else "o", s=40, color=colour,
                       label=label)
        ax.set(xscale="log", yscale="log", title=f"{horizon}-step rollout", xlabel="seconds per trajectory and step",
               ylabel=f"RMSE (x {unit:g} {si})")
        ax.xaxis.set_minor_formatter(NullFormatter())
    legend = {}  # every method once, whichever panels show it
    for ax in axes[0]:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            legend.setdefault(label, handle)
    fig.legend(list(legend.values()), list(legend), loc="lower center", ncol=3, fontsize=7, bbox_to_anchor=(0.5, -0.02))
    fig.tight_layout(rect=(0, 0.18, 1, 1))
    return save_png(fig, path, layout=False)


def write_cost_report(
    base: Path, rows: list[dict[str, Any]], cfg: DictConfig, horizons: list[int], command: str
) -> None:
    unit = float(cfg.data.report.unit)
    write_text(base.with_suffix(".csv"), cost_csv(rows, horizons).to_csv(index=False))
    cost_figure(rows, horizons, int(cfg.plot_horizons), unit, "m", base.with_suffix(".png"))
    models = pd.DataFrame([r for r in rows if r.get("train_seconds") is not None])
    variants = "; ".join(
        f"{n}: courant {v.courant or 'as the data'}, mesh x {v.mesh:g}" for n, v in cfg.variants.items()
    )
    starts = ", ".join(map(str, cfg.eval.starts))
    lines = [
        f"# Error against run time: {cfg.data.name} ({cfg.scale.name} scale)",
        "",
        f"Rollout RMSE (x {unit:g} m) over the `{cfg.split}` trajectories from step {starts} "
        f"at the report horizons, against the cost of one trajectory-step. Solver rows: the reference solver "
        f"replaying the split's forcing at each variant ({variants}), scored against its `{cfg.reference}` variant "
        "(a coarser mesh's displacements are interpolated linearly to the test mesh's nodes; its loads are lumped "
        "onto its nodes the same way); `data` is how the test data were made. Model rows: the table runs, scored "
        "against the test data, with their training time. Seconds per trajectory-step: solver batches as in "
        "generation, model rollouts batched over the test trajectories, both on the machine below.",
        "",
        cost_table(rows, horizons, unit).to_markdown(),
        "",
        "Against the solver's error-against-cost front, per horizon (a model is dominated by the solver variants "
        "that are no slower per step and no less accurate; a diverged seed counts as the least accurate):",
        "",
        *front_lines(rows, horizons),
        "",
        *(f"- {r['method']} failed: {r['note']}" for r in rows if r.get("note")),
        *provenance_notes(command, models),
        f"- solver variants run on: {provenance.machine()} at {provenance.now()}",
    ]
    write_text(base.with_suffix(".md"), "\n".join(lines) + "\n")
    print("\n".join(lines))
