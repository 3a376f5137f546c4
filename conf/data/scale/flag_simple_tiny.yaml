# @package _global_
# Seconds per run, for the tests: the first records of each split, whole trajectories.
data:
  steps: null               # all frames (FLAGSIMPLE: 401); the test files have a few
  splits:
    train: {trajectories: 2}
    valid: {trajectories: 1}
    test: {trajectories: 1}
train:
  max_steps: 6
  stride: 10
  val_every: 3
  val_horizon: 20
  gradient_clip: 1.0
  lr_start: 1.0e-3
  lr_end: 1.0e-5
  piers: {window: 10, batch_size: 4, message_passing: 1, noise_std: 0.1}
  baseline1: {batch_size: 8, message_passing: 2, noise_std: 0.1}
eval:
  horizons: [10, 20, 40]
  starts: [2, 50]
  divergence_factor: 10.0
