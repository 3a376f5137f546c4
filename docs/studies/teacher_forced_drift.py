"""Does a recurrent model's hidden state drift when it is fed the recorded states?
(docs/learning_study.md, the beam.)

Runs a trained run's checkpoint teacher-forced along the whole test split (the hidden state
carried from step 2 on, every input recorded) and prints its one-step RMSE against zero
acceleration's in tenths of the trajectory. A ratio that grows along the trajectory is a
hidden state that leaves what training showed it (training windows are 50 steps long);
a flat one puts a diverging rollout on the closed loop through the model's own predictions.
``--edges`` gives parts of its own (trajectory steps, e.g. the plate's quiet start), and
``--rollout`` prints the closed loop's error at those rollout steps beside zero
acceleration's (from step 2, the test's start):

    python docs/studies/teacher_forced_drift.py results/runs/elastic_beam/default/piers-none-<hash>/seed0
    python docs/studies/teacher_forced_drift.py results/runs/plate/default/piers-none-<hash>/seed1 \
        --edges 3,5,8,13,23,53,103,203,399 --rollout 1,2,5,10,20,50,100,200,350
"""

from __future__ import annotations

import argparse
from pathlib import Path

from omegaconf import OmegaConf

from src.data.datamodule import TrajectoryDataModule
from src.data.trajectories import FIRST_START
from src.harness.run_folder import load_trained
from src.metrics import zero_acceleration_one_step, zero_acceleration_rollout
from src.models.rollout import one_step, rollout

PARTS = 10


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a run folder with config.yaml and checkpoints/")
    parser.add_argument("--data", type=Path, default=Path("data"), help="the data folder of the run")
    parser.add_argument("--edges", type=steps, default=None, help="trajectory steps that bound the parts")
    parser.add_argument("--rollout", type=steps, default=None, help="rollout steps to print the error at")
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
    zero = ((zero_acceleration_one_step(d) - truth) ** 2).mean((0, 2, 3)).sqrt()
    size = len(model) // PARTS
    edges = args.edges or [3 + k * size for k in range(PARTS + 1)]  # trajectory steps; model[0] is step 3
    print(f"{checkpoint.name}: teacher-forced one-step RMSE / zero acceleration's, by part of the trajectory")
    for first, end in zip(edges, edges[1:]):
        part = slice(first - 3, end - 3)
        print(f"steps {first:5d}-{end - 1:5d}: {float(model[part].mean() / zero[part].mean()):.2f}")
    if args.rollout:
        horizon = max(args.rollout)
        windows = data.windows([FIRST_START], horizon)
        truth = windows.displacement[:, FIRST_START + 1 : FIRST_START + 1 + horizon]
        pred = rollout(module, windows, start=FIRST_START, steps=horizon)[0]
        errors = {name: ((p - truth) ** 2).mean((0, 2, 3)).sqrt() for name, p in
                  (("model", pred), ("zero acceleration", zero_acceleration_rollout(windows.displacement,
                                                                                    FIRST_START, horizon)))}
        print("rollout RMSE (m) at each step: " + " / ".join(errors))
        for step in args.rollout:
            print(f"step {step:5d}: " + "  ".join(f"{float(e[step - 1]):.3e}" for e in errors.values()))


def steps(text: str) -> list[int]:
    return [int(v) for v in text.split(",")]


if __name__ == "__main__":
    main()
