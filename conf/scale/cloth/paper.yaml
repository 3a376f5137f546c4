# @package _global_
# FLAGSIMPLE's sizes (paper Sec. 4.4): 1000 / 100 / 100 trajectories of 401 states on a
# mesh of about its size (FLAGSIMPLE: 1,579 nodes, 3,028 triangles). 179 substeps per data
# step, ~0.17 CPU s per trajectory-step (one core): ~23 h for all splits in one process.
scale:
  sizes_of: cloth           # these sizes are this scene's (src/harness/config.py refuses them with another)
data:
  geometry:
    cells: [54, 28]         # 1,595 nodes, 3,024 triangles
  steps: 401
  splits:
    train: {trajectories: 1000}
    valid: {trajectories: 100}
    test: {trajectories: 100}
train:
  max_steps: 340000
  stride: 1
  val_every: ${training_steps:10000}
  log_every: 100            # training losses logged every this many steps
  val_horizon: 398
  checkpoint_by: val/rollout_rmse   # the validation metric whose lowest value picks the checkpoint
  gradient_clip: 1.0
  lr_start: 1.0e-3
  lr_end: 1.0e-5
  lr_hold: 0.0                   # the paper's decay from the first step
eval:
  horizons: [50, 100, 150, 200, 250, 300, 350, 398]   # Table 6's; 398, not 400: 401 frames, rollouts start at 2
  starts: [2]
  divergence_factor: 10.0
