# @package _global_
# Minutes on a 2-core CPU (all splits ~2 min): a coarse flag, FLAGSIMPLE-length trajectories.
scale:
  sizes_of: cloth           # these sizes are this scene's (src/harness/config.py refuses them with another)
data:
  geometry:
    cells: [16, 8]          # 153 nodes, 256 triangles
  steps: 401                # FLAGSIMPLE's trajectory length: 400-step rollouts fit
  splits:
    train: {trajectories: 32}
    valid: {trajectories: 8}
    test: {trajectories: 8}
train:
  max_steps: 600                # a few minutes per model on 2 cores (the paper: 340k)
  stride: 10
  val_every: ${training_steps:30}   # x the model's budget: 20 validations a run, readable learning curves, a finer choice of the best checkpoint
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
