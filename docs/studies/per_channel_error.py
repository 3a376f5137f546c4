"""Where a beam model's one-step error lies: its RMSE per degree of freedom (axial x,
transverse y, rotation) and per node, teacher-forced over the test split, for every
finished run of one seed in a runs folder (docs/learning_study.md, "the elements' forces
in the nodes' frame"), beside zero acceleration's.

    python docs/studies/per_channel_error.py [--runs results/runs/elastic_beam/default] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from omegaconf import OmegaConf  # noqa: E402

from src.data.datamodule import TrajectoryDataModule  # noqa: E402
from src.metrics import zero_acceleration_one_step  # noqa: E402
from src.models.module import SimulatorModule  # noqa: E402
from src.models.rollout import one_step  # noqa: E402

DOFS = ("x", "y", "rotation")


def show(label: str, dofs: np.ndarray, nodes: np.ndarray) -> None:
    per_dof = " ".join(f"{v:.2e}" for v in dofs)
    print(f"{label:<20} {per_dof}   nodes (x 1e-5): {' '.join(f'{v * 1e5:.1f}' for v in nodes)}")


def per_channel(error: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """RMSE of ``(R, T, N, D)`` errors per degree of freedom and per node."""
    return np.sqrt((error**2).mean(axis=(0, 1, 2))), np.sqrt((error**2).mean(axis=(0, 1, 3)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=ROOT / "results" / "runs" / "elastic_beam" / "default")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--data-dir", type=Path, default=ROOT / "data")
    options = parser.parse_args()
    torch.set_num_threads(2)
    runs = sorted(p for p in options.runs.glob(f"*/seed{options.seed}") if (p / "metrics.json").exists())
    if not runs:
        sys.exit(f"no finished run of seed {options.seed} in {options.runs}")
    test = None
    print(f"one-step RMSE per degree of freedom ({', '.join(DOFS)}) and per node, test split")
    for run in runs:
        metrics = json.loads((run / "metrics.json").read_text())
        if test is None:
            cfg = OmegaConf.create(metrics["config"])
            dm = TrajectoryDataModule(cfg.data, str(options.data_dir), 1, 1, 1, ["test"])
            dm.setup()
            test = dm.trajectories("test")
            truth = test.displacement[:, 3:]
            show("zero acceleration", *per_channel((zero_acceleration_one_step(test.displacement) - truth).numpy()))
        best = run / "checkpoints" / metrics["best_checkpoint"]
        module = SimulatorModule.load_from_checkpoint(best, map_location="cpu")
        module.attach(dm.graph, dm.statistics)
        show(metrics["label"], *per_channel((one_step(module, test)[0] - truth).numpy()))


if __name__ == "__main__":
    main()
