"""Does a recurrent model's hidden state drift when it is fed the recorded states?
(docs/learning_study.md, the beam.)

Runs a trained run's checkpoint teacher-forced along the whole test split (the hidden state
carried from step 2 on, every input recorded) and prints its one-step RMSE against zero
acceleration's in tenths of the trajectory. A ratio that grows along the trajectory is a
hidden state that leaves what training showed it (training windows are 50 steps long);
a flat one puts a diverging rollout on the closed loop through the model's own predictions:

    python docs/studies/teacher_forced_drift.py results/runs/elastic_beam/default/piers-none-<hash>/seed0
"""

from __future__ import annotations

import argparse
from pathlib import Path

from omegaconf import OmegaConf

from src.data.datamodule import TrajectoryDataModule
from src.harness.run_folder import load_trained
from src.models.rollout import one_step

PARTS = 10


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a run folder with config.yaml and checkpoints/")
    parser.add_argument("--data", type=Path, default=Path("data"), help="the data folder of the run")
    args = parser.parse_args()
    cfg = OmegaConf.load(args.run / "config.yaml")
    checkpoint = max((args.run / "checkpoints").glob("step_*.ckpt"))
    module = load_trained(checkpoint)
    dm = TrajectoryDataModule(cfg.data, str(args.data), 1, 1, 1, eval_splits=["test"])
    dm.prepare_data()
    dm.setup()
    data = dm.trajectories("test")
    d = data.displacement
    truth = d[:, 3:]
    model = ((one_step(module, data)[0] - truth) ** 2).mean((0, 2, 3)).sqrt()
    zero = ((2 * d[:, 2:-1] - d[:, 1:-2] - truth) ** 2).mean((0, 2, 3)).sqrt()
    size = len(model) // PARTS
    print(f"{checkpoint.name}: teacher-forced one-step RMSE / zero acceleration's, by tenth of the trajectory")
    for first in range(0, size * PARTS, size):
        part = slice(first, first + size)
        print(f"steps {first + 3:5d}-{first + size + 2:5d}: {float(model[part].mean() / zero[part].mean()):.2f}")


if __name__ == "__main__":
    main()
