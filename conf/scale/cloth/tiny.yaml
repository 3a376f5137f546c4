# @package _global_
# Seconds-scale sizes for the test suite: a coarse flag, a few short trajectories.
scale:
  sizes_of: cloth           # these sizes are this scene's (src/harness/config.py refuses them with another)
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
  val_every: ${training_steps:3}
  log_every: 1            # training losses logged every this many steps
  val_horizon: 10
  checkpoint_by: val/rollout_rmse   # the validation metric whose lowest value picks the checkpoint
  gradient_clip: 1.0
  lr_start: 1.0e-3
  lr_end: 1.0e-5
  lr_hold: 0.7                   # lr_start for 70 % of the run, then the decay: docs/learning_study.md
eval:
  horizons: [10, 20, 30]
  starts: [2]
  divergence_factor: 10.0
