# @package _global_
# Seconds per run, for the tests.
data:
  steps: 120
  splits:
    train: {trajectories: 4}
    valid: {trajectories: 2}
    test: {trajectories: 2}
    sine: {trajectories: 2}
train:
  max_steps: 6
  stride: 10
  val_every: 3
  val_horizon: 20
  gradient_clip: 1.0
  lr_start: 1.0e-3
  lr_end: 1.0e-5
  piers: {window: 10, batch_size: 4, message_passing: 1, noise_std: 0.0}
  baseline1: {batch_size: 8, message_passing: 2, noise_std: 0.1}
eval:
  horizons: [10, 20, 40]
  starts: [2, 50]
  divergence_factor: 10.0
