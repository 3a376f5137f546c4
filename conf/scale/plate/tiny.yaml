# @package _global_
# Seconds per split, for the tests: a coarse 6 x 3 grid (36 triangles) and short trajectories.
scale:
  sizes_of: plate           # these sizes are this scene's (src/harness/config.py refuses them with another)
data:
  mesh: {length_divisions: 6, width_divisions: 3}
  steps: 40
  splits:
    train: {trajectories: 3}
    valid: {trajectories: 2}
    test: {trajectories: 2}
train:
  max_steps: 6
  stride: 5
  val_every: ${training_steps:3}
  log_every: 1            # training losses logged every this many steps
  val_horizon: 10
  checkpoint_by: val/stable_one_step_rmse   # as the default scale's
  gradient_clip: 1.0
  lr_start: 1.0e-4
  lr_end: 1.0e-6
  lr_hold: 0.7                   # lr_start for 70 % of the run, then the decay: docs/learning_study.md
eval:
  horizons: [10, 20, 30]
  starts: [2]
  divergence_factor: 10.0
