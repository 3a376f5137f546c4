"""Where does a recurrent model's rollout error come from: its own states, or its own
hidden state? (docs/learning_study.md, the beam.)

Rolls a trained run's checkpoint out from the start of every test trajectory twice:
closed loop (its own states and its own hidden state, as the tables do), and with the
hidden state taken from a teacher-forced pass along the recorded states (its own states,
the recorded history's hidden state). Prints the RMSE at each horizon for both. If the
second stays near a one-step model's error while the first grows, the error grows through
the hidden state's loop:

    python docs/studies/hidden_feedback.py results/runs/elastic_beam/default/piers-none-<hash>/seed1
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch
from omegaconf import OmegaConf

from src.data.datamodule import TrajectoryDataModule
from src.data.trajectories import FIRST_START
from src.harness.run_folder import load_trained
from src.kinematics import integrate
from src.metrics import rmse
from src.models.module import SimulatorModule
from src.models.rollout import loads_at, rollout, start_hidden

HORIZONS = (50, 100, 200, 400)


@torch.inference_mode()
def recorded_hidden_rollout(module: SimulatorModule, data, steps: int) -> torch.Tensor:
    """Own states, hidden state from the recorded history: ``(R, steps, N, D)``."""
    g, rec = module.graph, data.displacement
    d = rec[:, FIRST_START - 2 : FIRST_START + 1].clone()
    hidden = start_hidden(module, data, FIRST_START)
    out = []
    for k in range(steps):
        n = FIRST_START + k
        loads = loads_at(data, n)
        own, amplitude = module.step_inputs(d, loads)
        raw, _ = module.net.step(own, hidden)
        recorded, _ = module.step_inputs(rec[:, n - 2 : n + 1], loads)
        _, hidden = module.net.step(recorded, hidden)
        accel, _ = module.split_outputs(raw, loads, amplitude)
        nxt = torch.where(g.fixed, rec[:, n + 1], integrate(d[:, 1], d[:, 2], accel, g.dt))
        out.append(nxt)
        d = torch.stack([d[:, 1], d[:, 2], nxt], dim=1)
    return torch.stack(out, dim=1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a run folder with config.yaml and checkpoints/")
    parser.add_argument("--data", type=Path, default=Path("data"), help="the data folder of the run")
    parser.add_argument("--checkpoint", default="step_*.ckpt", help="glob in checkpoints/: the latest match is used")
    args = parser.parse_args()
    cfg = OmegaConf.load(args.run / "config.yaml")
    checkpoint = max((args.run / "checkpoints").glob(args.checkpoint))
    module = load_trained(checkpoint)
    dm = TrajectoryDataModule(cfg.data, str(args.data), 1, 1, 1, eval_splits=["test"])
    dm.prepare_data()
    dm.setup()
    data = dm.trajectories("test")
    steps = max(HORIZONS)
    truth = data.displacement[:, FIRST_START + 1 : FIRST_START + 1 + steps]
    closed, _ = rollout(module, data, start=FIRST_START, steps=steps)
    recorded = recorded_hidden_rollout(module, data, steps)
    print(f"{checkpoint.name}: rollout RMSE (m) from step {FIRST_START}, own hidden state against the "
          "recorded history's")
    for h in HORIZONS:
        errors = [rmse(p[:, :h], truth[:, :h]) for p in (closed, recorded)]
        print(f"{h:4d} steps: closed loop {errors[0]:.4g}, recorded hidden {errors[1]:.4g}")


if __name__ == "__main__":
    main()
