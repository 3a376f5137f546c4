# @package _global_
# A few minutes per model on a 2-core CPU: the same 1000 iterations for every model
# (as the paper trains all models for the same number), with the paper's learning-rate
# decay compressed into them (docs/models.md).
scale:
  sizes_of: elastic_beam           # these sizes are this scene's (src/harness/config.py refuses them with another)
data:
  steps: 2002               # as in the paper: 1000-step windows and 700-step rollouts fit
  splits:
    train: {trajectories: 64}
    valid: {trajectories: 8}
    test: {trajectories: 8}
    sine: {trajectories: 8}
train:
  max_steps: 1000
  stride: 25
  val_every: ${training_steps:50}   # x the model's budget: 20 validations a run, readable learning curves, a finer choice of the best checkpoint
  log_every: 10            # training losses logged every this many steps
  val_horizon: 200
  checkpoint_by: val/rollout_rmse   # the validation metric whose lowest value picks the checkpoint
  gradient_clip: 1.0
  lr_start: 1.0e-3
  lr_end: 1.0e-5
  lr_hold: 0.7                   # lr_start for 70 % of the run, then the decay: docs/learning_study.md
eval:
  horizons: [100, 200, 300, 400, 500, 600, 700]
  starts: [2, 602, 1202]
  divergence_factor: 10.0
