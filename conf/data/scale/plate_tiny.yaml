# @package _global_
# Seconds per split, for the tests: a coarse 6 x 3 grid (36 triangles) and short trajectories.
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
  val_every: 3
  val_horizon: 10
  gradient_clip: 1.0
  lr_start: 1.0e-4
  lr_end: 1.0e-6
  piers: {window: 5, batch_size: 4, message_passing: 2, noise_std: 0.1}
  baseline1: {batch_size: 8, message_passing: 2, noise_std: 0.1}
eval:
  horizons: [10, 20, 30]
  starts: [2]
  divergence_factor: 10.0
