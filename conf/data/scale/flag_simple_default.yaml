# @package _global_
# Minutes per model on a 2-core CPU: the first 16 / 4 / 4 records (of 1000 / 100 / 100), whole
# 401-frame trajectories, the paper's windows and message passing, 1000 iterations.
data:
  steps: null               # all 401 frames: the 350-step horizon from step 2 fits
  splits:
    train: {trajectories: 16}
    valid: {trajectories: 4}
    test: {trajectories: 4}
train:
  max_steps: 1000
  stride: 10
  val_every: 250
  val_horizon: 100
  gradient_clip: 1.0
  lr_start: 1.0e-3
  lr_end: 1.0e-5
  piers: {window: 20, batch_size: 4, message_passing: 5, noise_std: 0.1}        # Table A3: 20-step windows, 5 steps
  baseline1: {batch_size: 8, message_passing: 15, noise_std: 0.1}  # Table A3: 15 steps
eval:
  horizons: [50, 100, 150, 200, 250, 300, 350, 398]   # Table 6's; 398, not 400: 401 frames, rollouts start at 2
  starts: [2]
  divergence_factor: 10.0
