# @package _global_
# The paper's 400-triangle plate, trajectories long enough for 350-step rollouts behind
# the paper's 20-step window; all splits generate in about 3 minutes on one CPU core.
scale:
  sizes_of: plate           # these sizes are this scene's (src/harness/config.py refuses them with another)
data:
  steps: 400
  splits:
    train: {trajectories: 32}
    valid: {trajectories: 4}
    test: {trajectories: 4}
train:
  max_steps: 600                # a few minutes per model on 2 cores (the paper: 800k)
  stride: 1                     # a window at every step: at 10 Baseline I (1-step windows) trained on a tenth of
                                # the steps (100-step 0.87 -> 0.68 x, rollouts finite; docs/learning_study.md)
  val_every: ${training_steps:30}   # x the model's budget: 20 validations a run, readable learning curves, a finer choice of the best checkpoint
  log_every: 10            # training losses logged every this many steps
  val_horizon: 350             # the test's: checkpoints whose long rollouts diverge are not chosen
  checkpoint_by: val/stable_one_step_rmse   # the lowest one-step error among validations whose
                                # rollouts stay finite and below zero acceleration's (docs/learning_study.md)
  gradient_clip: 1.0
  lr_start: 1.0e-3               # Sec. 4.3: 1e-4 -> 1e-6; at 600 steps 1e-3 (docs/learning_study.md)
  lr_end: 1.0e-6
  lr_hold: 0.7                   # lr_start for 70 % of the run, then the decay: docs/learning_study.md
eval:
  horizons: [50, 100, 150, 200, 250, 300, 350]   # Table 5's
  starts: [2]
  divergence_factor: 10.0
