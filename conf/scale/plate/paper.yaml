# @package _global_
# The paper's 400-triangle plate. Its trajectory counts are not given for the plate: the
# beams' 660 / 33 / 33 are used (Sec. 4.1).
scale:
  sizes_of: plate           # these sizes are this scene's (src/harness/config.py refuses them with another)
data:
  steps: 400
  splits:
    train: {trajectories: 660}
    valid: {trajectories: 33}
    test: {trajectories: 33}
train:                           # Sec. 4.3, Table A2
  max_steps: 800000
  stride: 1
  val_every: ${training_steps:10000}
  log_every: 100            # training losses logged every this many steps
  val_horizon: 350
  checkpoint_by: val/rollout_rmse   # the validation metric whose lowest value picks the checkpoint
  gradient_clip: 1.0
  lr_start: 1.0e-4
  lr_end: 1.0e-6
  lr_hold: 0.0                   # the paper's decay from the first step
eval:
  horizons: [50, 100, 150, 200, 250, 300, 350]
  starts: [2]
  divergence_factor: 10.0
