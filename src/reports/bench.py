"""results/bench/README.md: every benchmark's figures in one page, beside the targets in
conf/bench.yaml, and the scaling plots, rebuilt from the CSV files after each
``python -m src.bench`` run and by ``python -m src.report``."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from omegaconf import OmegaConf

from src.common import provenance
from src.common.atomic import write_text
from src.reports.plotting import plt, save_png

TARGETS = provenance.ROOT / "conf" / "bench.yaml"
ALONE = ["products_alone_fraction", "products_share_of_time"]  # train: where the time goes
SLACK = 0.05  # a fitted exponent this far above its target still meets it (timing noise)


def read_bench_csv(path: Path) -> pd.DataFrame:
    """One benchmark's rows; those without a device (data generation, and rows from before
    the benchmarks had a device option) ran on the CPU, and those without an allocator
    (from before the column) on the C library's malloc."""
    table = pd.read_csv(path)
    for column, before in (("device", "cpu"), ("allocator", "system")):
        table[column] = table[column].astype(object).fillna(before) if column in table.columns else before
    return table


def _meets(ok: bool) -> str:
    return "meets" if ok else "misses"


def _section(title: str, table: pd.DataFrame, cols: list[str], notes: list[str]) -> list[str]:
    """``cols`` of ``table``, with the device after the model (or method) where there is one."""
    model = next((c for c in ("model", "method") if c in cols), None)
    if model and "device" in table.columns and "device" not in cols:
        at = cols.index(model) + 1
        cols = [*cols[:at], "device", *cols[at:]]
    return [f"## {title}", "", table[cols].to_markdown(index=False), "", *notes, ""]


def scaling_figure(table: pd.DataFrame, path: Path) -> Path:
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    columns = {"rollout_seconds_per_step": ("exponent", "rollout (solver: all substeps)"),
               "train_seconds_per_window_step": ("train_exponent", "training")}
    colour = {m: f"C{i}" for i, m in enumerate(table.method.unique())}  # one colour per method in both panels
    for ax, (column, (slope, title)) in zip(axes, columns.items()):
        for method, group in table.groupby("method", sort=False):
            if group[column].notna().any():
                ax.plot(group.nodes, group[column], "o-", color=colour[method],
                        label=f"{method} (nodes^{group[slope].iloc[0]:.2f})")
        ax.set(xscale="log", yscale="log", xlabel="mesh nodes", ylabel="seconds per trajectory-step",
               title=f"{table.scene.iloc[0]}: {title}")
        ax.legend()
    return save_png(fig, path)


def write_bench_summary(bench_dir: Path) -> Path:
    targets = OmegaConf.load(TARGETS).targets
    lines = [
        "# Benchmarks",
        "",
        f"Rebuilt from the CSV files here at {provenance.now()}; each row carries its command, commit, machine, "
        "device, torch version, threads and malloc (allocator). Targets: conf/bench.yaml.",
        "",
    ]
    read = {p.stem: read_bench_csv(p) for p in sorted(bench_dir.glob("*.csv"))}
    if "train" in read:
        t = read["train"]
        goals = targets.train_fraction_of_peak
        t = t.assign(target=[", ".join(f"{_meets(f >= g)} {g:.0%}" for g in goals.get(s, [])) if m == "piers" else ""
                             for s, m, f in zip(t.scene, t.model, t.fraction_of_peak)])
        cols = ["scene", "scale", "model", "batch", "window", "window_steps_per_s", "gflops_achieved",
                "gflops_matmul_peak", "fraction_of_peak", "target", *ALONE, "date"]
        lines += _section("Training throughput (`train`)", t, cols, ["FLOPs of the dense matrix products "
                          "an iteration runs (forward and backward), from their shapes; peak = fp32 matmul of the "
                          "same run. products_alone_fraction: the same products replayed alone (operands warm in "
                          "cache), an upper bound on the fraction; products_share_of_time: their share of the "
                          "iteration's wall time, the rest being element-wise work, gathers, autograd and Adam."])
    if "rollout" in read:
        r = read["rollout"]
        goals = targets.rollout_speedup
        best = r.groupby(["scene", "scale", "device"]).speedup.transform("max")
        r = r.assign(target=[f"{_meets(b >= goals[n])} {goals[n]:g} x" if s == b and n in goals else ""
                             for n, s, b in zip(r.scene, r.speedup, best)])
        cols = ["scene", "scale", "model", "trajectories", "steps", "model_steps_per_s", "solver_steps_per_s",
                "speedup", "target", "date"]
        lines += _section("Rollout throughput (`rollout`)", r, cols, ["Trajectory-steps per second of the batched "
                          "test rollout; the solver integrates the same trajectories for the same steps."])
    if "scaling" in read:
        s = read["scaling"]
        goal = float(targets.scaling_exponent)
        per = s.groupby(["scene", "method", "device"], sort=False).agg(
            nodes=("nodes", lambda n: f"{n.min()}-{n.max()}"), exponent=("exponent", "first"),
            train_exponent=("train_exponent", "first"), date=("date", "first")).reset_index()
        per["target"] = [  # a model's rollouts and its training alike
            "" if m == "solver" else f"{_meets(max(e, t) <= goal + SLACK)} nodes^{goal:g}"
            for m, e, t in zip(per.method, per.exponent, per.train_exponent)
        ]
        for (scene, device), rows in s.groupby(["scene", "device"]):
            suffix = "" if device == "cpu" else "_" + "".join(c if c.isalnum() else "_" for c in device)
            scaling_figure(rows, bench_dir / f"scaling_{scene}{suffix}.png")
        shown = [c for c in per.columns if c != "device"]  # _section puts it after the method
        lines += _section("Scaling with mesh size (`scaling`)", per.round(2), shown, [
            "Exponent: least-squares slope of log cost per trajectory-step against log nodes (the solver's cost "
            f"includes the substeps its stable limit demands); a model meets the target when its rollout and its "
            f"training exponent are both within {SLACK} of it. "
            "Per-size rows: scaling.csv; plots: scaling_<scene>.png (scaling_<scene>_<GPU>.png on a GPU)."])
    if "peers" in read:
        p = read["peers"]
        # the peers only: our network on its other GRU path is not one
        peers = p[~p.implementation.str.startswith("ours")]
        slowest = peers.groupby(["scene", "model", "task", "device"]).ratio_to_ours.min()
        def goal(model: str) -> float:  # Piers has a target of its own, every model the general one
            return float(targets.peer_ratio.get(model, targets.peer_ratio.any))

        p = p.assign(target=[
            f"{_meets(slowest[(sc, m, t, d)] >= goal(m))} {goal(m):g} x"
            if i == "ours" and (sc, m, t, d) in slowest else ""
            for sc, m, t, d, i in zip(p.scene, p.model, p.task, p.device, p.implementation)
        ])
        cols = ["scene", "scale", "model", "task", "implementation", "seconds", "spread", "unit", "peak_mb",
                "ratio_to_ours", "target", "date"]
        lines += _section("Against the same networks elsewhere (`peers`)", p, cols, [
            "The same weights in plain eager PyTorch and in PyTorch Geometric (src/peers/), timed in turns with "
            "ours and with ours on the other GRU path (ours_unfused: the fused kernel off, model.net.fused_gru); "
            "ratio_to_ours: a peer's time over ours (above 1: ours is faster); target: the fastest peer's "
            "ratio, at least the target."])
    if "quality" in read:
        q = read["quality"]
        reached = [c for c in q.columns if c.startswith(("seconds_to_", "steps_to_"))]
        q[reached] = q[reached].astype(object).where(q[reached].notna(), "not reached")
        cols = ["scene", "scale", "model", "implementation", "train_seconds", *reached,
                "final_ratio", "test_one_step_vs_zero", "date"]
        lines += _section("Time to quality (`quality`)", q, cols, [
            "Wall time from the start of a run until its validation one-step RMSE first reaches each fraction of "
            "zero acceleration's, our network and its plain-PyTorch peer trained by "
            "the same recipe; final_ratio: the last validation's, test_one_step_vs_zero: the test split's."])
    if "generate" in read:
        g = read["generate"]
        limits = {k: float(v) for k, v in targets.generate_seconds.items()}
        g = g.assign(target=[
            f"{_meets(sec <= limits[k])} {limits[k]:g} s" if k in limits else ""
            for k, sec in zip(g.scene + "/" + g.scale, g.seconds)
        ])
        cols = ["scene", "scale", "trajectories", "steps", "seconds", "traj_steps_per_s", "target", "date"]
        lines += _section("Data generation (`generate`)", g, cols, ["Every split of the scene, in a scratch folder."])
    path = bench_dir / "README.md"
    write_text(path, "\n".join(lines))
    return path
