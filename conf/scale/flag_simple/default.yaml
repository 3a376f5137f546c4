# @package _global_
# Minutes per model on a 2-core CPU: the first 16 / 4 / 4 records (of 1000 / 100 / 100), whole
# 401-frame trajectories, 1000 iterations.
scale:
  sizes_of: flag_simple           # these sizes are this scene's (src/harness/config.py refuses them with another)
data:
  steps: null               # all 401 frames: the 350-step horizon from step 2 fits
  splits:
    train: {trajectories: 16}
    valid: {trajectories: 4}
    test: {trajectories: 4}
train:
  max_steps: 1000
  stride: 10
  val_every: ${training_steps:50}   # x the model's budget: 20 validations a run, readable learning curves, a finer choice of the best checkpoint
  log_every: 10            # training losses logged every this many steps
  val_horizon: 100
  checkpoint_by: val/rollout_rmse   # the validation metric whose lowest value picks the checkpoint
  gradient_clip: 1.0
  lr_start: 1.0e-3
  lr_end: 1.0e-5
  lr_hold: 0.7                   # lr_start for 70 % of the run, then the decay: docs/learning_study.md
eval:
  horizons: [50, 100, 150, 200, 250, 300, 350, 398]   # Table 6's; 398, not 400: 401 frames, rollouts start at 2
  starts: [2]
  divergence_factor: 10.0
