"""Figures from saved runs, one set per group of runs (a table's or a study's):

- learning curves from the TensorBoard logs (paper Fig. 4b, 6b, 8b, 10);
- deformation snapshots of each model's rollout against the ground truth at several
  steps (Fig. 5, 7, 9 with the von Mises stress in colour, 11);
- an animation (GIF) of every model against the ground truth over a test rollout;
- node-wise time histories of every model at the most active node (Fig. 14-15).

The geometry (rest positions and edges) comes from the test data set each run used, so
figures need the data under ``paths.data_dir``; a group without it gets no snapshots.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.collections import LineCollection
from mpl_toolkits.mplot3d.art3d import Line3DCollection
from omegaconf import OmegaConf
from PIL import Image
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from src.common.atomic import atomic_path
from src.data.store import load_split, split_path
from src.graphs import graph_from_split
from src.harness.run_folder import open_rollouts, read_metrics
from src.reports.plotting import plt, save_png
from src.reports.tables import REFERENCE, ROWS

SNAPSHOTS = 4  # rollout steps shown per model, evenly spaced up to the longest horizon
GIF_FRAMES, GIF_FRAME_MS = 40, 150  # frames per animation, evenly spaced over the rollout; display time
CURVES = {
    "train/loss": "training loss (standardised)",
    "val/loss": "validation loss (standardised, teacher-forced)",
    "val/rollout_rmse": "validation rollout RMSE (m)",
}


@dataclass
class Geometry:
    reference: np.ndarray  # (N, 2) or (N, 3) rest positions
    edges: np.ndarray  # (U, 2) undirected edges
    dims: int


def order(runs: pd.DataFrame) -> pd.DataFrame:
    """One run per ``name`` (a table's model, a study's setting; the lowest seed), models
    in the tables' row order."""
    models = runs[runs["label"] != REFERENCE].sort_values("seed").drop_duplicates("name")
    rank = {label: i for i, label in enumerate(ROWS)}
    return models.sort_values("label", key=lambda s: s.map(lambda v: rank.get(v, len(rank))), kind="stable")


def load_geometry(run_dir: str, data_dir: str | None) -> Geometry | None:
    cfg = OmegaConf.create(read_metrics(Path(run_dir) / "metrics.json")["config"])
    folder = data_dir or cfg.paths.data_dir
    split = str(cfg.get("eval", {}).get("split", "test"))
    if not split_path(cfg.data, split, folder).exists():
        print(f"no snapshots or animation for {run_dir}: its {split} data are not under {folder} (--data-dir)")
        return None
    graph = graph_from_split(str(cfg.data.scene), load_split(cfg.data, split, folder))
    senders, receivers = graph.senders.numpy(), graph.receivers.numpy()
    keep = senders < receivers
    reference = graph.reference.numpy()
    return Geometry(reference, np.stack([senders[keep], receivers[keep]], 1), reference.shape[1])


def learning_curves(runs: pd.DataFrame, title: str, path: Path) -> Path | None:
    """Training and validation curves of every run, one line per seed in its model's (or
    setting's) colour, on log scales."""
    fig, axes = plt.subplots(1, len(CURVES), figsize=(5.5 * len(CURVES), 4), squeeze=False)
    colours = {name: f"C{i}" for i, name in enumerate(order(runs)["name"])}
    drawn = False
    for _, run in runs[runs["name"].isin(colours)].sort_values("seed").iterrows():
        logs = sorted((Path(run["run_dir"]) / "tensorboard").glob("events.out.tfevents.*"))
        if not logs:
            continue
        events = EventAccumulator(str(logs[0].parent), size_guidance={"scalars": 0})
        events.Reload()
        first = run["seed"] == runs.loc[runs["name"] == run["name"], "seed"].min()
        for ax, tag in zip(axes[0], CURVES):
            if tag in events.Tags()["scalars"]:
                points = events.Scalars(tag)
                ax.plot([p.step for p in points], [p.value for p in points], color=colours[run["name"]],
                        alpha=0.8, lw=1.2, label=run["name"] if first else None)
                drawn = True
    if not drawn:
        plt.close(fig)
        return None
    for ax, (tag, label) in zip(axes[0], CURVES.items()):
        ax.set(xlabel="training iteration", ylabel=label, yscale="log", title=f"{title}: {tag}")
        if ax.lines:
            ax.legend(title="one line per seed", fontsize="small")
    return save_png(fig, path)


def most_active_window(run_dir: str) -> int:
    """The test rollout whose ground truth moves most: the one worth drawing."""
    with open_rollouts(run_dir) as f:
        truth = f["ground_truth"][()]
    return int(np.argmax(truth.std(axis=1).reshape(truth.shape[0], -1).max(axis=1)))


def rollouts(models: pd.DataFrame) -> dict[str, dict[str, np.ndarray]]:
    """Each model's prediction and ground truth (and the plate's stress) for the same
    test rollout, the most active one."""
    window = most_active_window(models["run_dir"].iloc[0])
    data = {}
    for name, run_dir in zip(models["name"], models["run_dir"]):
        with open_rollouts(run_dir) as f:
            data[name] = {k: f[k][window] for k in ("prediction", "ground_truth")}
            if "stress_prediction" in f:
                data[name].update(stress=f["stress_prediction"][window, ..., 0],
                                  stress_truth=f["stress_ground_truth"][window, ..., 0])
    return data


@dataclass
class View:
    """How states are drawn: the displacement scale, the axes' bounds, the stress colours."""

    scale: float
    bounds: np.ndarray  # (2, dims): lower and upper corner
    colour: dict | None

    def height(self, width: float, most: float) -> float:
        """Inches a panel ``width`` inches wide needs: ``most`` for a mesh in 3D; for a beam
        the height of its bounds at equal axes, plus an inch for the title and labels."""
        if self.bounds.shape[1] == 3:
            return most
        extent = self.bounds[1] - self.bounds[0]
        return min(most, width * extent[1] / extent[0] + 1.0)


def view(geometry: Geometry, first: dict[str, np.ndarray]) -> View:
    """Beams are drawn in their plane with the displacements scaled up to a tenth of the
    span (a 70 m beam deflects by centimetres to metres); meshes at true scale in 3D."""
    truth = first["ground_truth"][..., : geometry.dims]
    scale = 1.0
    if geometry.dims == 2:
        scale = max(1.0, 0.1 * np.ptp(geometry.reference, axis=0).max() / max(np.abs(truth).max(), 1e-12))
    pos = geometry.reference + scale * truth
    low, high = pos.min(axis=(0, 1)), pos.max(axis=(0, 1))
    margin = 0.1 * (high - low).max()
    colour = None
    if "stress_truth" in first:
        colour = {"cmap": "viridis", "norm": plt.Normalize(0.0, float(np.percentile(first["stress_truth"], 99)))}
    return View(scale, np.stack([low - margin, high + margin]), colour)


def frame(ax, geometry: Geometry, shown: View) -> None:
    """What every state drawn in ``ax`` shares: the fixed bounds, ticks and labels."""
    ax.tick_params(labelsize=6)
    for name, low, high in zip("xyz", *shown.bounds):
        getattr(ax, f"set_{name}lim")(low, high)
    if geometry.dims == 2:
        ax.set_aspect("equal", adjustable="box")  # the box takes the aspect, so the bounds stay as set
        ax.set_xlabel("x (m)", fontsize=7)


def draw(ax, geometry: Geometry, shown: View, rollout: dict[str, np.ndarray], step: int, label: str) -> list:
    """One state in a framed ``ax``: the ground truth in grey behind the prediction in
    blue, whose nodes carry the predicted stress in colour where the scene has one.
    Returns the artists it added."""
    ax.set_title(f"{label}, step {step + 1}", fontsize=8)
    added = []
    for key, style in (("ground_truth", {"colors": "0.6", "linewidths": 2.5}), ("prediction", {"colors": "C0"})):
        pos = geometry.reference + shown.scale * rollout[key][step, :, : geometry.dims]
        if not np.isfinite(pos).all():
            ax.set_title(f"{label}, step {step + 1}: diverged", fontsize=8)
            continue
        lines = Line3DCollection if geometry.dims == 3 else LineCollection
        added.append(ax.add_collection(lines(pos[geometry.edges], linewidths=style.pop("linewidths", 1.0), **style)))
        if key == "prediction" and shown.colour:
            added.append(ax.scatter(*pos.T, c=rollout["stress"][step], s=4, **shown.colour))
    return added


def _note(shown: View) -> str:
    return f"displacements x {shown.scale:.0f}" if shown.scale > 1 else "true scale"


def _colourbar(fig, shown: View) -> None:
    if shown.colour:
        mappable = plt.cm.ScalarMappable(**shown.colour)
        fig.colorbar(mappable, ax=fig.axes, shrink=0.6, label="predicted von Mises stress (Pa)")


def snapshots(runs: pd.DataFrame, geometry: Geometry, title: str, path: Path) -> Path:
    """Rows: models; columns: steps of the most active test rollout."""
    data = rollouts(order(runs))
    first = next(iter(data.values()))
    shown = view(geometry, first)
    horizon = first["ground_truth"].shape[0]
    steps = np.linspace(horizon / SNAPSHOTS, horizon, SNAPSHOTS).astype(int) - 1
    projection = "3d" if geometry.dims == 3 else None
    fig = plt.figure(figsize=(3.2 * SNAPSHOTS, shown.height(3.2, 2.6) * len(data)))
    for row, (label, rollout) in enumerate(data.items()):
        for col, step in enumerate(steps):
            ax = fig.add_subplot(len(data), SNAPSHOTS, row * SNAPSHOTS + col + 1, projection=projection)
            frame(ax, geometry, shown)
            draw(ax, geometry, shown, rollout, step, label)
    _colourbar(fig, shown)
    fig.suptitle(f"{title}: prediction (blue) against ground truth (grey), {_note(shown)}")
    return save_png(fig, path, layout=not shown.colour)


def animation(runs: pd.DataFrame, geometry: Geometry, title: str, path: Path) -> Path:
    """A GIF of every model (side by side) against the ground truth over the most active
    test rollout, so a reader sees where each drifts."""
    data = rollouts(order(runs))
    first = next(iter(data.values()))
    shown = view(geometry, first)
    horizon = first["ground_truth"].shape[0]
    projection = "3d" if geometry.dims == 3 else None
    fig = plt.figure(figsize=(3.4 * len(data), shown.height(3.4, 3.2)))
    axes = [fig.add_subplot(1, len(data), col + 1, projection=projection) for col in range(len(data))]
    for ax in axes:
        frame(ax, geometry, shown)
    fig.suptitle(f"{title}: prediction (blue), ground truth (grey), {_note(shown)}", fontsize=9)
    fig.tight_layout()
    # The axes, ticks and labels are drawn once and every frame paints its states over a
    # copy of them: drawing the ticks' text took most of a frame.
    fig.canvas.draw()
    still = fig.canvas.copy_from_bbox(fig.bbox)
    frames = []
    for step in np.unique(np.linspace(0, horizon - 1, GIF_FRAMES).astype(int)):
        fig.canvas.restore_region(still)
        for ax, (label, rollout) in zip(axes, data.items()):
            added = draw(ax, geometry, shown, rollout, step, label)
            for artist in [*added, ax.title]:
                if hasattr(artist, "do_3d_projection"):  # 3D artists project with the axes' fixed view
                    artist.do_3d_projection()
                ax.draw_artist(artist)
            for artist in added:
                artist.remove()
        frames.append(Image.fromarray(np.asarray(fig.canvas.buffer_rgba())).convert("P", palette=Image.ADAPTIVE))
    plt.close(fig)
    with atomic_path(path) as tmp:
        frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:], duration=GIF_FRAME_MS, loop=0)
    return path


def time_histories(runs: pd.DataFrame, geometry: Geometry | None, title: str, path: Path) -> Path:
    """Every model's rollout at the node and degree of freedom that move most in the
    most active test rollout, against the ground truth."""
    data = rollouts(order(runs))
    truth = next(iter(data.values()))["ground_truth"]
    node, dof = np.unravel_index(np.argmax(truth.std(axis=0)), truth.shape[1:])
    names = {2: ("x (m)", "y (m)", "rotation (rad)"), 3: ("x (m)", "y (m)", "z (m)")}
    component = names[geometry.dims][dof] if geometry else f"component {dof}"
    fig, ax = plt.subplots(figsize=(9, 4))
    steps = np.arange(1, truth.shape[0] + 1)
    ax.plot(steps, truth[:, node, dof], color="k", lw=2, label="ground truth")
    for label, rollout in data.items():
        values = rollout["prediction"][:, node, dof].astype(float)
        values[~np.isfinite(values)] = np.nan
        ax.plot(steps, values, lw=1, label=label)
    low, high = truth[:, node, dof].min(), truth[:, node, dof].max()
    ax.set_ylim(low - (high - low), high + (high - low))  # a diverging model leaves the frame
    ax.set(xlabel="rollout step", ylabel=f"node {node} displacement, {component}", title=f"{title}: most active node")
    ax.legend(ncol=3)
    return save_png(fig, path)


def write_figures(runs: pd.DataFrame, title: str, folder: Path, suffix: str, data_dir: str | None) -> list[Path]:
    """The figures of one group of runs: ``folder/<figure><suffix>.png``."""
    geometry = load_geometry(runs["run_dir"].iloc[0], data_dir)
    written = [learning_curves(runs, title, folder / f"learning_curves{suffix}.png")]
    if geometry is not None:
        written.append(snapshots(runs, geometry, title, folder / f"snapshots{suffix}.png"))
        written.append(animation(runs, geometry, title, folder / f"animation{suffix}.gif"))
    written.append(time_histories(runs, geometry, title, folder / f"time_histories{suffix}.png"))
    return [p for p in written if p is not None]
