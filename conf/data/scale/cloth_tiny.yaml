# @package _global_
# Seconds-scale sizes for the test suite: a coarse flag, a few short trajectories.
data:
  geometry:
    cells: [8, 4]           # 45 nodes, 64 triangles
  steps: 40
  splits:
    train: {trajectories: 3}
    valid: {trajectories: 2}
    test: {trajectories: 2}
train:
  max_steps: 6
  stride: 5
  val_every: 3
  val_horizon: 10
  gradient_clip: 1.0
  lr_start: 1.0e-3
  lr_end: 1.0e-5
  piers: {window: 5, batch_size: 4, message_passing: 1, noise_std: 0.1}
  baseline1: {batch_size: 8, message_passing: 2, noise_std: 0.1}
eval:
  horizons: [10, 20, 30]
  starts: [2]
  divergence_factor: 10.0
