# @package _global_
# Paper Sec. 4.4, Table A3: all 1000 / 100 / 100 trajectories of 401 frames, 340,000
# iterations, learning rate 1e-3 -> 1e-5. Not given in the paper and chosen here: window
# stride 1, validation cadence.
scale:
  sizes_of: flag_simple           # these sizes are this scene's (src/harness/config.py refuses them with another)
data:
  steps: null               # all 401 frames
  splits:
    train: {trajectories: null}   # every record
    valid: {trajectories: null}
    test: {trajectories: null}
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
