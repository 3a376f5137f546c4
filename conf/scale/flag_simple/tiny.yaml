# @package _global_
# Seconds per run, for the tests: the first records of each split, whole trajectories.
scale:
  sizes_of: flag_simple           # these sizes are this scene's (src/harness/config.py refuses them with another)
data:
  steps: null               # all frames (FLAGSIMPLE: 401); the test files have a few
  splits:
    train: {trajectories: 2}
    valid: {trajectories: 1}
    test: {trajectories: 1}
train:
  max_steps: 6
  stride: 10
  val_every: ${training_steps:3}
  log_every: 1            # training losses logged every this many steps
  val_horizon: 20
  checkpoint_by: val/rollout_rmse   # the validation metric whose lowest value picks the checkpoint
  gradient_clip: 1.0
  lr_start: 1.0e-3
  lr_end: 1.0e-5
  lr_hold: 0.7                   # lr_start for 70 % of the run, then the decay: docs/learning_study.md
eval:
  horizons: [10, 20, 40]
  starts: [2, 50]
  divergence_factor: 10.0
