# Lightning Trainer on the CPU; budgets come from the scene's scale file (train.*).
_target_: lightning.pytorch.Trainer
accelerator: cpu
devices: 1
max_steps: ${training_steps:${train.max_steps}}   # the model's budget x the scale's
# An epoch is train.val_every steps (src/data/datamodule.py EpochSampler): validation and
# last.ckpt at each epoch end, so a killed run resumes exactly from there.
check_val_every_n_epoch: 1
num_sanity_val_steps: 0
gradient_clip_val: ${train.gradient_clip}
gradient_clip_algorithm: norm
deterministic: true
log_every_n_steps: ${train.log_every}
enable_progress_bar: ${interactive:}   # on at a terminal, off in CI and when output goes to a file
enable_model_summary: false
default_root_dir: ${paths.output_dir}
