# @package _global_
# Paper Sec. 4.1, Table A1: 660 / 33 / 33 trajectories of 2002 steps, 1000-step
# windows (conf/model/piers.yaml), 230,000 iterations, learning rate 1e-3 -> 1e-5. Not
# given in the paper and chosen here: window stride 1.
scale:
  sizes_of: elastic_beam           # these sizes are this scene's (src/harness/config.py refuses them with another)
data:
  steps: 2002
  splits:
    train: {trajectories: 660}
    valid: {trajectories: 33}
    test: {trajectories: 33}
    sine: {trajectories: 33}
train:
  max_steps: 230000
  stride: 1
  val_every: ${training_steps:10000}
  log_every: 100            # training losses logged every this many steps
  val_horizon: 700
  checkpoint_by: val/rollout_rmse   # the validation metric whose lowest value picks the checkpoint
  gradient_clip: 1.0
  lr_start: 1.0e-3
  lr_end: 1.0e-5
  lr_hold: 0.0                   # the paper's decay from the first step
eval:
  horizons: [100, 200, 300, 400, 500, 600, 700]
  starts: [2, 602, 1202]
  divergence_factor: 10.0
