# `python -m src.run`: train one model on one scene, evaluate it, write metrics.json.
# The groups a user chooses: data, scale, model, ablation, experiment, sweeps (the top-level
# sweeps/ folder), trainer, logger, launcher (`python -m src.run --help` lists their options).
defaults:
  - paths                           # conf/paths.yaml
  - data: elastic_beam
  - scale: default
  - scale/${data}/${scale}          # the scene's sizes, training budget and report horizons at this
                                    # scale: read with the scale, not a choice of its own
  - model: piers
  - ablation: none
  - trainer: default
  - logger: tensorboard
  - _self_
  - experiment: null
  - sweeps: null                    # a study or the seeds of a table (sweeps/<name>.yaml): a multirun
  - launcher: local                 # local, joblib (parallel on this machine) or slurm

seed: 0
threads: null            # torch intra-op threads; null keeps torch's default (all cores)
ckpt_path: null          # start from this checkpoint (must match data and model); a killed run
                         # resumes from its own run folder's last.ckpt without being told
overwrite: false         # true: retrain even if the run folder holds a finished or partial run
optimized_horizon: 100   # the rollout RMSE a sweeper minimises

train:                   # merged with the scene's budget in scale/<scene>/<scale>.yaml
  nonfinite: stop        # a NaN/Inf loss or gradient: stop (naming step and batch) or skip the batch
  val_starts: ${eval.starts}   # where the validation rollouts (train.val_horizon steps) start: the
                         # test's starts, on the validation split, so the best checkpoint is
                         # chosen on the states the test scores (docs/learning_study.md)
  val_steps: 4096        # the validation loss averages this many steps of windows evenly spaced
                         # over the split (all, if it has fewer): the same sample for every model
                         # (all 16,000 one-step windows of the beam took a third of Baseline I's run)

eval:                    # merged with the scene's horizons in scale/<scene>/<scale>.yaml
  split: test            # the split rollouts are scored on (the beams also have `sine`, Sec. 5.2)

callbacks:               # Lightning callbacks, instantiated in this order
  model_checkpoint:
    _target_: lightning.pytorch.callbacks.ModelCheckpoint
    dirpath: ${paths.output_dir}/checkpoints
    filename: "step_{step:06d}"
    monitor: ${train.checkpoint_by}      # the scale's choice: by default the one that rolls out best
    mode: min
    auto_insert_metric_name: false
  latest_checkpoint:                     # last.ckpt at every validation: what a killed run resumes from
                                         # (Lightning 2.6's save_last rewrites it only with a new best)
    _target_: lightning.pytorch.callbacks.ModelCheckpoint
    dirpath: ${paths.output_dir}/checkpoints
    filename: last
    monitor: null                        # the latest, kept whatever its score
    save_top_k: 1
    enable_version_counter: false        # overwritten in place, never last-v1.ckpt
  lr_monitor:
    _target_: lightning.pytorch.callbacks.LearningRateMonitor
    logging_interval: step

sweep:                   # set by sweeps/*.yaml: how a sweep's runs are kept and reported (not
                         # part of any run's identity, src/harness/run_folder.py)
  study: false           # true: the runs go to results/runs/sweeps/<sweep>/, reported as a study
  x: null                # the swept key on the study plot's x axis; null: one row per setting
  label: null

paths:
  output_dir: ${hydra:runtime.output_dir}

hydra:
  run:
    dir: ${run_dir:}     # results/runs/<scene>/<scale>/<model>-<ablation>[,<overrides>]-<hash>/seed<seed>
  sweep:
    # A multirun's own record: multirun.yaml and one file per job (src/harness/run_folder.py SweepRecord).
    dir: ${paths.results_dir}/runs/multirun/${now:%Y-%m-%d_%H-%M-%S_%f}
    # Each job in its run folder, named by its whole config. The path is absolute, so
    # Hydra's join with sweep.dir gives it unchanged: runs are found again by any sweep.
    subdir: ${run_dir:}
  job:
    chdir: false
  job_logging:
    handlers:
      file:              # Hydra's: the run folder's run.log, created by the first message (a
        delay: true      # run refused at once leaves its folder as it was)
  callbacks:
    sweep_record:
      _target_: src.harness.run_folder.SweepRecord
  help:
    app_name: python -m src.run
    template: |-
      ${hydra.help.app_name}: train one model on one scene, evaluate it on held-out trajectories and
      write metrics.json, rollouts.h5 and its logs into the run folder (README.md).

        python -m src.run model=piers data=plate
        python -m src.run -m model=piers,baseline1 seed=0,1,2 data=elastic_beam
        python -m src.run sweeps=window_length

      == Config groups (group=option) ==
      ${groups:data,scale,model,ablation,experiment,sweeps,trainer,logger,launcher}

      == Config ==
      Any key can be set: key=value (e.g. train.max_steps=2000, model.window=100).
      Hydra's own options: --hydra-help. The config as composed (--cfg job):

      $CONFIG
